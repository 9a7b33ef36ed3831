"""Linear benchmark plants and reference models of the thesis's numerical examples."""

import numpy as np

from ..systems import qtf

__all__ = ["delay_plant", "delay_reference", "flexible_transmission", "flexible_transmission_nmp",
           "flexible_reference"]


def delay_plant(Ts=1.0):
    """``G = q^-1``, the pure delay of T §3.6.1.

    Parameters
    ----------
    Ts : float, optional
        Sampling time.

    Returns
    -------
    control.TransferFunction
        The plant.

    Notes
    -----
    T §3.6.1 (after [31]): with ``K = rho`` the loop is unstable for ``|rho| > 1``, and for the
    reference model ``M = 1 - a + a q^-1`` with ``0 < a < 0.1`` the optimal controller
    ``rho_0 = (4a - 1)/(6a)`` destabilises it.
    """
    return qtf([0, 1], [1], Ts)


def delay_reference(a=0.05, Ts=1.0, c=1.0):
    """``M = 1 - a + c a q^-1``, the reference model of T §3.6.1.

    Parameters
    ----------
    a : float, optional
        Bandwidth parameter ``alpha``.
    Ts : float, optional
        Sampling time.
    c : float, optional
        ``c = 1`` for ``M``; ``c = 0.95`` gives the altered ``Ms = 1 - a + 0.95 a q^-1`` of the
        stability constraint.

    Returns
    -------
    control.TransferFunction
        The model.

    Notes
    -----
    T §3.6.1 uses ``a = 0.05`` (``M = 0.95 + 0.05 q^-1``, ``rho_0 = -2.67``).  This ``M`` is proper but
    not strictly proper, unlike T §2.1 asks; with ``c = 1``, ``Ms(1) = 1`` and ``Delta(1) = 1`` for every
    ``rho``, which is why T alters ``Ms``.
    """
    return qtf([1 - a, c * a], [1], Ts)


_FT_DEN = [1, -1.418, 1.59, -1.316, 0.886]


def flexible_transmission(Ts=1.0):
    """Minimum-phase flexible transmission of T §3.6.2 (benchmark of Landau et al.).

    ``G = 0.7893 q^-3 / (1 - 1.418 q^-1 + 1.59 q^-2 - 1.316 q^-3 + 0.886 q^-4)``.

    Parameters
    ----------
    Ts : float, optional
        Sampling time.

    Returns
    -------
    control.TransferFunction
        The plant.

    Notes
    -----
    The stable minimum-phase model of T §3.6.2 (Fig. 3.2, Fig. 3.3) and §4.5.
    """
    return qtf([0, 0, 0, 0.7893], _FT_DEN, Ts)


def flexible_transmission_nmp(Ts=1.0):
    """Non-minimum-phase flexible transmission of T §5.2.2.

    ``G = (0.283 q^-3 + 0.507 q^-4) / (1 - 1.418 q^-1 + 1.589 q^-2 - 1.316 q^-3 + 0.886 q^-4)``.

    Parameters
    ----------
    Ts : float, optional
        Sampling time.

    Returns
    -------
    control.TransferFunction
        The plant.

    Notes
    -----
    The plant of the accuracy comparison of T chapter 5 (Tables 5.1-5.3).  Its second coefficient
    of the denominator is 1.589 here, 1.59 in the minimum-phase model of §3.6.2, as printed in T.
    """
    return qtf([0, 0, 0, 0.283, 0.507], [1, -1.418, 1.589, -1.316, 0.886], Ts)


def flexible_reference(a=0.606, Ts=1.0):
    """``M = q^-3 (1 - a)^2 / (1 - a q^-1)^2``, unit static gain.

    Parameters
    ----------
    a : float, optional
        Pole ``alpha`` (0.606 in T).
    Ts : float, optional
        Sampling time.

    Returns
    -------
    control.TransferFunction
        The model.

    Notes
    -----
    The reference model of T §3.6.2 and ``M_2`` of §5.2.2 (Case C2), with ``alpha = 0.606``.  The unit
    static gain gives ``1 - M`` the zero at 1 that an integral controller needs (§3.2).
    """
    return qtf([0, 0, 0, (1 - a) ** 2], np.convolve([1, -a], [1, -a]), Ts)

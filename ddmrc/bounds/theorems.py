"""The formulas of Theorems 3.6 and 3.7 (T §3.5): the error terms and the bounds ``delta_N``."""

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InputError
from .checks import decay_constants, integer_number, real_number

__all__ = ["grid_error", "truncation_error", "noise_factor", "theorem36_delta_N", "theorem37_delta_N",
           "FiniteDataBound", "theorem36_bound", "theorem37_bound", "line_radii"]


def grid_error(A, gamma, Np):
    """Error between the DFT lines, Theorem 3.6 / (A.2): ``A gamma/(1 - gamma)^2 * pi/Np``.

    Parameters
    ----------
    A, gamma : float
        ``|d(k)| <= A gamma^k`` for the impulse response ``d`` of ``Delta`` (``A >= 0``, ``0 <= gamma < 1``).
    Np : int
        Period length (the lines are ``2 pi/Np`` apart).

    Returns
    -------
    float
        The bound ``c1`` of Theorem 3.6.

    Raises
    ------
    InputError
        If ``gamma`` is not in ``[0, 1)``, ``A`` is negative or ``Np`` is not a positive integer.

    Notes
    -----
    T Appendix A.2, "Error due to finite frequency grid": ``A gamma/(1 - gamma)^2 = sum_k k A gamma^k``
    bounds ``||d Delta(e^{jw})/dw||_inf`` and ``pi/Np`` is half the distance between two lines, so
    ``|max_k |Delta(e^{j w_k})| - delta| <= A gamma/(1 - gamma)^2 pi/Np``.

    Examples
    --------
    >>> round(grid_error(0.1, 0.5, 255), 6)
    0.002464
    """
    A, gamma = decay_constants(A, gamma)
    Np = integer_number(Np, "Np")
    return A * gamma / (1.0 - gamma) ** 2 * np.pi / Np


def truncation_error(A, gamma, Np):
    """Aliasing error of the FIR model of length ``Np``, Theorem 3.7 / (A.6): ``2 A gamma^Np/(1 - gamma)``.

    Parameters
    ----------
    A, gamma : float
        ``|d(k)| <= A gamma^k`` for the impulse response ``d`` of ``Delta``.
    Np : int
        Length of the FIR model (the period).

    Returns
    -------
    float
        The bound ``c1`` of Theorem 3.7.

    Raises
    ------
    InputError
        If ``gamma`` is not in ``[0, 1)``, ``A`` is negative or ``Np`` is not a positive integer.

    Notes
    -----
    T (A.5)-(A.6): the FIR model of length ``Np`` estimates the periodic impulse response
    ``d_per(t) = d(t) + sum_{i >= 1} d(t + i Np)``, whose error against ``Delta`` at any frequency is at
    most ``2 sum_{t >= Np} |d(t)| <= 2 A gamma^Np/(1 - gamma)``.

    Examples
    --------
    >>> round(truncation_error(0.1, 0.5, 8), 6)
    0.001563
    """
    A, gamma = decay_constants(A, gamma)
    Np = integer_number(Np, "Np")
    return 2.0 * A * gamma ** Np / (1.0 - gamma)


def noise_factor(p, sigma, Hv_inf, n_p, Phi_r_min):
    """Noise factor ``c2 = sqrt(-ln(1 - p) ||H_v||_inf^2 sigma^2 / (n_p Phi_r,min))`` of (A.3).

    The noise error at a line is below ``||(1 - M)K(rho)||_inf c2`` with probability ``p`` (Rayleigh
    distribution of the error of the ETFE, asymptotically in ``N``).

    Parameters
    ----------
    p : float
        Probability, in (0, 1).
    sigma : float
        Standard deviation of the white noise ``e`` driving ``v = H_v e``.
    Hv_inf : float
        ``||H_v||_inf`` (1 for white output noise).
    n_p : float
        Number of periods.
    Phi_r_min : float
        Smallest excitation spectrum ``Phi_r(w_k) = |R_k|^2/Np`` over the lines used.

    Returns
    -------
    float
        ``c2``.

    Raises
    ------
    InputError
        If an argument is out of range (``p`` outside (0, 1), a non-positive ``n_p`` or ``Phi_r_min``).

    Notes
    -----
    T Appendix A.2: the variance of the ETFE at a line is (A.1), bounded by (A.2); the error modulus
    is Rayleigh distributed, so it is below ``x`` of (A.3) with probability ``p``.  That bound holds per
    line; see the module notes for all lines at once.

    Examples
    --------
    >>> round(noise_factor(0.95, 0.5, 1.0, 4, 1.0), 4)
    0.4327
    """
    p = real_number(p, "p", low=0.0, high=1.0, low_open=True, high_open=True, hint="p is a probability.")
    sigma = real_number(sigma, "sigma", low=0.0)
    Hv_inf = real_number(Hv_inf, "Hv_inf", low=0.0)
    n_p = real_number(n_p, "n_p", low=0.0, low_open=True, hint="n_p is the number of periods.")
    Phi_r_min = real_number(Phi_r_min, "Phi_r_min", low=0.0, low_open=True,
                      hint="Assumption A6: the excitation must have power at every line used.")
    return float(np.sqrt(-np.log1p(-p) * Hv_inf ** 2 * sigma ** 2 / (n_p * Phi_r_min)))


def theorem36_delta_N(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min, KM_inf):
    """``delta_N`` of Theorem 3.6 (spectral estimate at the DFT lines).

    ``delta_N = 1 - A gamma/(1-gamma)^2 pi/Np - KM_inf sqrt(-ln(1-p) Hv_inf^2 sigma^2/(n_p Phi_r_min))``
    with ``KM_inf = ||(1 - M)K(rho)||_inf``.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta`` (:func:`grid_error`).
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length.
    KM_inf : float
        ``||(1 - M)K(rho)||_inf`` of the controller to certify.

    Returns
    -------
    float
        The bound; may be negative, and then no controller can be certified with these data.

    Notes
    -----
    Theorem 3.6: ``K(rho)`` stabilises ``G`` with probability ``p`` if ``|Delta-hat(w_k)| < delta_N`` at
    every line ``k = 0..Np-1`` (proof in T Appendix A.2).

    Examples
    --------
    >>> d = theorem36_delta_N(0.01, 0.9, 0.95, 0.5, 1.0, 4, 255, 1.0, 1.0)
    >>> round(d, 4)
    0.5562
    """
    return theorem36_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min).delta_N(KM_inf)


def theorem37_delta_N(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min, KM_inf):
    """``delta_N`` of Theorem 3.7 (FIR model of length ``Np``, constrained at all frequencies).

    ``delta_N = 1 - 2 A gamma^Np/(1 - gamma) - KM_inf sqrt(-ln(1-p) Hv_inf^2 sigma^2/(n_p Phi_r_min))``.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta`` (:func:`truncation_error`).
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length (the length of the FIR model).
    KM_inf : float
        ``||(1 - M)K(rho)||_inf`` of the controller to certify.

    Returns
    -------
    float
        The bound; may be negative.

    Notes
    -----
    Theorem 3.7: ``K(rho)`` stabilises ``G`` with probability ``p`` if ``||Delta-hat||_inf < delta_N``
    for the FIR model (3.32) (proof in T Appendix A.3).  Tighter than Theorem 3.6, at the price of a
    constraint at all frequencies.

    Examples
    --------
    >>> d = theorem37_delta_N(0.01, 0.9, 0.95, 0.5, 1.0, 4, 255, 1.0, 1.0)
    >>> round(d, 4)
    0.5673
    """
    return theorem37_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min).delta_N(KM_inf)


@dataclass(frozen=True)
class FiniteDataBound:
    """``delta_N(rho) = 1 - c1 - c2 ||(1 - M)K(rho)||_inf`` of Theorem 3.6 or 3.7.

    Attributes
    ----------
    theorem : str
        ``"3.6"`` or ``"3.7"`` (``"(3.32)"`` for the fixed bound of :func:`design_fir_hinf`).
    c1 : float
        Grid error (3.6, (A.2)) or truncation error (3.7, (A.6)).
    c2 : float
        Noise factor (A.3), :func:`noise_factor`.
    params : dict
        The arguments the bound was computed from.

    Notes
    -----
    Both bounds of T §3.5 are affine in ``||(1 - M)K(rho)||_inf``, which T notes "can be implemented
    using an LMI and (3.16) remains convex"; the designs use ``c1`` and ``c2`` that way.
    """

    theorem: str
    c1: float
    c2: float
    params: dict = field(default_factory=dict)

    def delta_N(self, KM_inf):
        """The bound for ``||(1 - M)K(rho)||_inf = KM_inf``.

        Parameters
        ----------
        KM_inf : float
            ``||(1 - M)K(rho)||_inf`` (non-negative).

        Returns
        -------
        float
            ``1 - c1 - c2 KM_inf``.
        """
        KM_inf = real_number(KM_inf, "KM_inf", low=0.0, hint="KM_inf is the norm ||(1 - M)K(rho)||_inf.")
        return 1.0 - self.c1 - self.c2 * KM_inf

    @property
    def max_KM(self):
        """Largest ``||(1 - M)K(rho)||_inf`` for which the bound is positive (``inf`` without noise)."""
        return np.inf if self.c2 == 0 else (1.0 - self.c1) / self.c2


def theorem36_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min):
    """:class:`FiniteDataBound` of Theorem 3.6: ``c1`` = :func:`grid_error`, ``c2`` = :func:`noise_factor`.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta``.
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length.

    Returns
    -------
    FiniteDataBound
        The two constants of the bound.

    Notes
    -----
    Theorem 3.6 of T §3.5, for the spectral estimate (3.15) at the DFT lines.
    """
    kw = dict(A=A, gamma=gamma, p=p, sigma=sigma, Hv_inf=Hv_inf, n_p=n_p, Np=Np, Phi_r_min=Phi_r_min)
    return FiniteDataBound("3.6", grid_error(A, gamma, Np), noise_factor(p, sigma, Hv_inf, n_p, Phi_r_min), kw)


def theorem37_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min):
    """:class:`FiniteDataBound` of Theorem 3.7: ``c1`` = :func:`truncation_error`, ``c2`` = :func:`noise_factor`.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta``.
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length (the length of the FIR model).

    Returns
    -------
    FiniteDataBound
        The two constants of the bound.

    Notes
    -----
    Theorem 3.7 of T §3.5, for the FIR model (3.31)-(3.32).
    """
    kw = dict(A=A, gamma=gamma, p=p, sigma=sigma, Hv_inf=Hv_inf, n_p=n_p, Np=Np, Phi_r_min=Phi_r_min)
    return FiniteDataBound("3.7", truncation_error(A, gamma, Np), noise_factor(p, sigma, Hv_inf, n_p, Phi_r_min),
                           kw)


def line_radii(lines, Np):
    """Half-widths of the frequency intervals that the constraint lines cover (rad/sample).

    Every frequency in ``[0, pi]`` is assigned to its nearest constraint line ``w_k = 2 pi k/Np``
    (or to the mirror line ``-w_k`` / ``2 pi - w_k``); the radius of line ``k`` is the largest
    distance of a frequency assigned to it.

    Parameters
    ----------
    lines : array_like of int
        DFT line indices in ``0..Np/2``.
    Np : int
        Period length.

    Returns
    -------
    ndarray
        One radius per (sorted, unique) line.

    Raises
    ------
    InputError
        If a line is out of range.

    Notes
    -----
    With all lines ``k = 0..floor((Np-1)/2)`` every radius is ``pi/Np`` (``Np`` odd), the half-distance
    of (A.2) in T's proof of Theorem 3.6.  Without the DC line, the lowest line covers ``[0, w_k]``
    and its radius is ``w_k``: the grid term of Theorem 3.6 doubles there.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(line_radii([0, 1, 2], 5) / (np.pi / 5), 6)
    array([1., 1., 1.])
    >>> np.round(line_radii([1, 2], 5) / (np.pi / 5), 6)
    array([2., 1.])
    """
    Np = integer_number(Np, "Np")
    k = np.unique(np.asarray(lines, dtype=int))
    if k.size == 0 or k.min() < 0 or 2 * k.max() > Np:
        raise InputError(f"`lines` must be DFT line indices in 0..{Np // 2}, got {np.asarray(lines).tolist()[:8]}.")
    w = 2 * np.pi * k / Np
    lo = np.concatenate([[-w[0]], w[:-1]])
    hi = np.concatenate([w[1:], [2 * np.pi - w[-1]]])
    return np.maximum(w - lo, hi - w) / 2.0

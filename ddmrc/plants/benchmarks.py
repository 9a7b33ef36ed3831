"""Linear benchmark plants and reference models of the thesis's numerical examples."""

import numpy as np

from ..systems import qtf

__all__ = ["delay_plant", "delay_reference", "flexible_transmission", "flexible_transmission_nmp",
           "flexible_reference"]


def delay_plant(Ts=1.0):
    """``G = q^-1``, the pure delay of T §3.6.1."""
    return qtf([0, 1], [1], Ts)


def delay_reference(a=0.05, Ts=1.0, c=1.0):
    """``M = 1 - a + c a q^-1`` (T §3.6.1: ``c = 1`` for M, ``c = 0.95`` for the altered Ms).

    Note that this M is proper but not strictly proper.
    """
    return qtf([1 - a, c * a], [1], Ts)


_FT_DEN = [1, -1.418, 1.59, -1.316, 0.886]


def flexible_transmission(Ts=1.0):
    """Minimum-phase flexible transmission of T §3.6.2 (benchmark of Landau et al.):
    ``G = 0.7893 q^-3 / (1 - 1.418 q^-1 + 1.59 q^-2 - 1.316 q^-3 + 0.886 q^-4)``."""
    return qtf([0, 0, 0, 0.7893], _FT_DEN, Ts)


def flexible_transmission_nmp(Ts=1.0):
    """Non-minimum-phase flexible transmission of T §5.2.2:
    ``G = (0.283 q^-3 + 0.507 q^-4) / (1 - 1.418 q^-1 + 1.589 q^-2 - 1.316 q^-3 + 0.886 q^-4)``."""
    return qtf([0, 0, 0, 0.283, 0.507], [1, -1.418, 1.589, -1.316, 0.886], Ts)


def flexible_reference(a=0.606, Ts=1.0):
    """``M = q^-3 (1 - a)^2 / (1 - a q^-1)^2`` (T §3.6.2, a = 0.606); unit static gain."""
    return qtf([0, 0, 0, (1 - a) ** 2], np.convolve([1, -a], [1, -a]), Ts)

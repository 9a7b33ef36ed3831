"""What the FAMMDD notebooks compute besides the data-driven designs (T §2.5).

:func:`reconstruct` recovers the reference models ``M1``, ``M2`` from the coefficients T prints,
:func:`loop_shaping` is the 5th-order loop-shaping controller ``K_ls`` that T compares ``K2`` with
(T Fig. 2.15-2.17), and :func:`sensitivity_peak` is the peak of the measured sensitivity.  The measured
complementary sensitivity and ``J-hat_mr`` are :func:`ddmrc.evaluation.measured_T` and
:func:`ddmrc.evaluation.jmr_hat`.
"""

import itertools

import numpy as np
from scipy.signal import bilinear

from ...evaluation import measured_T
from ...exceptions import InputError
from ...systems import freqresp, qtf

__all__ = ["reconstruct", "loop_shaping", "sensitivity_peak"]

# The parameter grid of loop_shaping: lead ratio, damping of the notch's poles and zeros, and the low-pass corner
# as a multiple of the crossover.
_GRID = dict(beta=[4, 6, 9, 12, 16, 25], zp=[0.3, 0.5, 0.7, 1.0], zz=[0.02, 0.05, 0.1],
                         ratio=[3, 5, 8, 12])


def reconstruct(A, B, half_a, half_b=(5e-6, 5e-6)):
    """The reference model nearest to T's printed coefficients with ``M(1) = 1`` and ``1 - M`` double zero at 1.

    T prints ``M = B / A`` with ``A = [1, a1..a5]`` and ``B = [0, 0, 0, 0, b4, b5]`` rounded; rounded, the
    static gain is not 1 and ``1 - M`` loses the double zero at ``q = 1`` the controller's double
    integrator needs.  The correction is the smallest in units of half the last printed digit of each
    coefficient (a weighted least-norm step onto ``sum_k (a_k - b_k) = -1`` with ``a_0 = 1``, and
    ``sum_k k (a_k - b_k) = 0``).

    Parameters
    ----------
    A : array_like
        The printed denominator ``[1, a1, ..., a5]`` (powers of ``q^-1``).
    B : array_like
        The printed numerator ``[0, 0, 0, 0, b4, b5]``.
    half_a : array_like
        Half a unit of the last printed digit of ``a1..a5``.
    half_b : array_like, optional
        The same for ``b4, b5``.

    Returns
    -------
    A, B : ndarray
        The corrected denominator and numerator.
    deviation : ndarray
        The corrections of ``a1..a5, b4, b5`` in half-units of their last printed digit (within 1: within
        the rounding of that coefficient).

    Notes
    -----
    T §2.5 (the reference models ``M1`` and ``M2`` of the FAMMDD designs, T (2.49)-(2.50) and P).

    Examples
    --------
    >>> A, B, dev = reconstruct([1, -3.75, 5.32, -3.42, 0.898, -0.037], [0, 0, 0, 0, 0.00137, -0.00135],
    ...                         [0.005, 0.005, 0.005, 0.0005, 0.0005])
    >>> round(float(B.sum() / A.sum()), 9), round(float(np.abs(dev).max()), 2)
    (1.0, 2.22)
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    if A.shape != (6,) or B.shape != (6,) or A[0] != 1:
        raise InputError("`A` must be [1, a1, ..., a5] and `B` [0, 0, 0, 0, b4, b5] (6 coefficients each).")
    x0 = np.r_[A[1:], B[4:]]
    half = np.r_[half_a, half_b]
    C = np.array([[1, 1, 1, 1, 1, -1, -1], [1, 2, 3, 4, 5, -4, -5.0]])
    d = np.array([-1.0, 0.0])
    W = np.diag(half ** 2)
    x = x0 + W @ C.T @ np.linalg.solve(C @ W @ C.T, d - C @ x0)
    return np.r_[1, x[:5]], np.r_[0, 0, 0, 0, x[5:]], (x - x0) / half


def _tustin(num, den, Ts, prewarp=None):
    fs = 1 / Ts if prewarp is None else prewarp / (2 * np.tan(prewarp * Ts / 2))
    b, a = bilinear(num, den, fs)
    return b / a[0], a / a[0]


def loop_shaping(w, G, wc, Ts, grid=None):
    """The 5th-order loop-shaping controller ``K_ls`` on a measured FRF: notch x lead x 2nd-order low-pass.

    The notch (Tustin with prewarping) sits at the resonance of the FRF between 100 and 300 rad/s (the
    maximum of ``|G| w^2``); the lead has ratio ``beta`` about ``wc``; the low-pass has its corner at
    ``ratio * wc`` (damping 0.7); the gain makes ``|K G|(wc) = 1``.  Of the grid of choices, the one with
    the smallest peak of ``|S| = |1 / (1 + K G)|`` on the FRF and phase margins of at least 30 degrees at
    every gain crossover.

    Parameters
    ----------
    w : array_like
        Frequencies of the FRF (rad/s).
    G : array_like
        The measured plant FRF at ``w``.
    wc : float
        Wanted crossover (rad/s); T's is that of ``M2 / (1 - M2)``.
    Ts : float
        Sampling time (s).
    grid : dict, optional
        Lists of ``beta``, ``zp``, ``zz`` and ``ratio`` to search (default: ``beta`` from 4 to 25, ``zp``
        from 0.3 to 1, ``zz`` from 0.02 to 0.1, ``ratio`` from 3 to 12).

    Returns
    -------
    K : control.TransferFunction
        ``K_ls`` (order 5), in powers of ``q^-1``.
    info : dict
        ``wn`` (notch, rad/s), ``wc``, ``max_S`` and ``pm`` (degrees) on the FRF, and the chosen ``beta``,
        ``zp``, ``zz``, ``ratio``.

    Raises
    ------
    InputError
        If no choice of the grid has phase margins of 30 degrees.

    Notes
    -----
    T §2.5 (Fig. 2.15-2.17) compares ``K2`` with "a 5th-order controller designed by loop shaping" that it
    does not give; this is our design of it, on the FRF measured with the initial controller.
    """
    w, G = np.asarray(w, dtype=float), np.asarray(G)
    band = (w > 100) & (w < 300)
    if not band.any():
        raise InputError("`w` has no frequency between 100 and 300 rad/s, where the notch is placed.")
    wn = w[band][np.argmax(np.abs(G[band]) * w[band] ** 2)]          # the resonance of the FRF

    def design(beta, zp, zz, ratio):
        nb, na = _tustin([1, 2 * zz * wn, wn ** 2], [1, 2 * zp * wn, wn ** 2], Ts, wn)
        lb, la = _tustin([np.sqrt(beta) / wc, 1], [1 / (wc * np.sqrt(beta)), 1], Ts)
        wl = ratio * wc
        pb, pa = _tustin([wl ** 2], [1, 1.4 * wl, wl ** 2], Ts)
        b, a = np.polymul(np.polymul(nb, lb), pb), np.polymul(np.polymul(na, la), pa)
        i = np.argmin(np.abs(w - wc))
        k = 1 / np.abs(freqresp((b, a), [w[i] * Ts])[0] * G[i])
        return k * b, a

    def score(b, a):
        L = freqresp((b, a), w * Ts) * G
        cross = np.flatnonzero(np.diff(np.sign(np.abs(L) - 1)))
        pm = min(((np.degrees(np.angle(L[i])) + 360) % 360) - 180 for i in cross)
        return np.max(np.abs(1 / (1 + L))), pm

    grid = grid or _GRID
    best = None
    for beta, zp, zz, ratio in itertools.product(*(grid[k] for k in ("beta", "zp", "zz", "ratio"))):
        b, a = design(beta, zp, zz, ratio)
        ms, pm = score(b, a)
        if pm >= 30 and (best is None or ms < best[0]):
            best = (ms, pm, dict(beta=beta, zp=zp, zz=zz, ratio=ratio), (b, a))
    if best is None:
        raise InputError("no loop-shaping controller of the grid has 30 degrees of phase margin on this FRF; "
                         "lower `wc` or widen `grid`.")
    ms, pm, choice, (b, a) = best
    return qtf(b, a, Ts), dict(wn=wn, wc=wc, max_S=ms, pm=pm, **choice)


def sensitivity_peak(experiment, lines=None):
    """Peak of the measured sensitivity ``|S-hat| = |1 - T-hat|`` over the lines, and where it is.

    Parameters
    ----------
    experiment : Experiment
        Periodic closed-loop data (:func:`ddmrc.evaluation.measured_T`).
    lines : array_like of int, optional
        DFT lines (default: as :func:`~ddmrc.evaluation.measured_T`).

    Returns
    -------
    peak : float
        ``max |1 - T-hat|`` (the inverse of the modulus margin).
    w : float
        Its frequency (rad/sample).

    Notes
    -----
    T §2.5: ``S = 1 - T = U2 / R`` measured with the controller in the loop (T Fig. 2.13, 2.16: the
    modulus margin of ``K1``, ``K2`` and ``K_ls`` on the robot).
    """
    w, T = measured_T(experiment, lines=lines)
    i = int(np.argmax(np.abs(1 - T)))
    return float(np.abs(1 - T[i])), float(w[i])

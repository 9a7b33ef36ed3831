"""Excitation signals, periodic helpers, correlations and spectra.

Conventions (T §2.2.3):

* the periodic auto-correlation (2.15) ``R_r(tau) = 1/Np sum_t r(t - tau) r(t)`` and spectrum
  (2.16) ``Phi_r(w_k) = sum_tau R_r(tau) e^{-j tau w_k}``, ``w_k = 2 pi k / Np``;
* cross-correlations ``R_xy(tau) = 1/N sum_t x(t - tau) y(t)``, so that for ``y = H x`` the
  cross-spectrum is ``Phi_xy = H Phi_x``;
* the windowed estimates (3.8) use a rectangular lag window of half-width ``l2`` and the
  frequencies ``w_k = 2 pi k / (2 l2 + 1)``.

Everything is computed with FFTs; nothing loops over samples and lags.
"""

import numpy as np
from scipy import signal

from .exceptions import InputError

__all__ = [
    "prbs", "multisine", "periodic", "period_average", "periodic_xcorr", "periodic_spectrum",
    "periodic_cross_spectrum", "xcorr", "windowed_spectrum", "frf_periodic", "snr_noise_std",
]


def _vector(x, name):
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        a = np.squeeze(a)
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"`{name}` must be a non-empty 1-D signal, got shape {np.shape(x)}.")
    if not np.all(np.isfinite(a)):
        raise InputError(f"`{name}` contains NaN or inf at {np.flatnonzero(~np.isfinite(a))[:5].tolist()}; "
                         "remove or interpolate those samples.")
    return a


def prbs(nbits, periods=1, amplitude=1.0):
    """Pseudo-random binary sequence (maximum-length sequence) of period ``2**nbits - 1``.

    Parameters
    ----------
    nbits : int
        Register length, 2..32 (``scipy.signal.max_len_seq``).  ``nbits=8`` gives the
        period 255 used in T §3.6.2.
    periods : int
        Number of repetitions.
    amplitude : float
        The sequence takes the values ``+amplitude`` and ``-amplitude``.

    Returns
    -------
    ndarray
        ``periods * (2**nbits - 1)`` samples.

    Notes
    -----
    One period of a +-1 sequence sums to +1, so ``R_r(tau) = 1`` at ``tau = 0`` and ``-1/Np``
    elsewhere: ``Phi_r(0) = 1/Np`` and ``Phi_r(w_k) = (Np + 1)/Np`` at every other line.  The DC
    line is therefore about ``Np`` times weaker than the others.

    Examples
    --------
    >>> r = prbs(6, periods=4)
    >>> r.size, float(r[:63].sum())
    (252, 1.0)
    """
    if int(nbits) != nbits or not 2 <= nbits <= 32:
        raise InputError(f"`nbits` must be an integer in 2..32, got {nbits!r}.")
    if int(periods) != periods or periods < 1:
        raise InputError(f"`periods` must be a positive integer, got {periods!r}.")
    if not np.isfinite(amplitude) or amplitude <= 0:
        raise InputError(f"`amplitude` must be positive and finite, got {amplitude!r}.")
    seq = signal.max_len_seq(int(nbits))[0].astype(float)
    one = amplitude * (2.0 * seq - 1.0)
    return np.tile(one, int(periods))


def multisine(period, lines=None, amplitudes=1.0, phases="schroeder", periods=1, seed=None):
    """Periodic multisine ``sum_k a_k cos(w_k t + phi_k)`` on DFT lines of a period.

    Parameters
    ----------
    period : int
        Samples per period ``Np``.
    lines : array_like of int, optional
        DFT line indices ``k`` (``w_k = 2 pi k / Np``), default all of ``1..floor((Np-1)/2)``.
    amplitudes : float or array_like
        Amplitude of each line.
    phases : {"schroeder", "random"} or array_like
        Schroeder phases (low crest factor), random phases (``seed``), or given phases.
    periods : int
        Number of periods returned.
    """
    Np = int(period)
    if Np != period or Np < 2:
        raise InputError(f"`period` must be an integer >= 2, got {period!r}.")
    k = np.arange(1, (Np - 1) // 2 + 1) if lines is None else np.asarray(lines, dtype=int)
    if np.any(k < 0) or np.any(k > Np // 2):
        raise InputError("`lines` must lie in 0..Np/2.")
    a = np.broadcast_to(np.asarray(amplitudes, dtype=float), k.shape)
    if isinstance(phases, str):
        if phases == "schroeder":
            n = np.arange(1, k.size + 1)
            phi = -np.pi * n * (n - 1) / k.size
        elif phases == "random":
            phi = np.random.default_rng(seed).uniform(0, 2 * np.pi, k.size)
        else:
            raise InputError(f"`phases` must be 'schroeder', 'random' or an array, got {phases!r}.")
    else:
        phi = np.broadcast_to(np.asarray(phases, dtype=float), k.shape)
    t = np.arange(Np)
    x = (a[:, None] * np.cos(2 * np.pi * np.outer(k, t) / Np + phi[:, None])).sum(axis=0)
    return np.tile(x, int(periods))


def periodic(x_period, periods):
    """Repeat one period ``periods`` times."""
    return np.tile(_vector(x_period, "x_period"), int(periods))


def period_average(x, period):
    """Average of the ``N/period`` periods of ``x`` (one period, ``period`` samples).

    Raises
    ------
    InputError
        If ``len(x)`` is not a whole number of periods.
    """
    x = _vector(x, "x")
    P = int(period)
    if P != period or P < 1:
        raise InputError(f"`period` must be a positive integer, got {period!r}.")
    if x.size % P:
        raise InputError(f"the signal has {x.size} samples, not a whole number of periods of {P}; "
                         f"trim it to {x.size - x.size % P} samples.")
    return x.reshape(-1, P).mean(axis=0)


def periodic_xcorr(x, y):
    """Periodic cross-correlation ``R_xy(tau) = 1/Np sum_t x(t - tau) y(t)``, ``tau = 0..Np-1``.

    ``x`` and ``y`` are one period each (use :func:`period_average` first); with ``x = y`` this is
    the periodic auto-correlation (2.15).
    """
    x, y = _vector(x, "x"), _vector(y, "y")
    if x.size != y.size:
        raise InputError(f"`x` and `y` must be one period of equal length, got {x.size} and {y.size}.")
    return np.real(np.fft.ifft(np.conj(np.fft.fft(x)) * np.fft.fft(y))) / x.size


def periodic_spectrum(x):
    """Periodic spectrum (2.16) ``Phi_x(w_k) = |X_k|^2 / Np`` of one period ``x`` (all ``Np`` lines)."""
    X = np.fft.fft(_vector(x, "x"))
    return np.abs(X) ** 2 / X.size


def periodic_cross_spectrum(x, y):
    """Periodic cross-spectrum ``Phi_xy(w_k) = conj(X_k) Y_k / Np`` (DFT of :func:`periodic_xcorr`)."""
    x, y = _vector(x, "x"), _vector(y, "y")
    return np.conj(np.fft.fft(x)) * np.fft.fft(y) / x.size


def xcorr(x, y, maxlag):
    """Cross-correlation estimate (3.8) ``R_xy(tau) = 1/N sum_t x(t - tau) y(t)``, ``|tau| <= maxlag``.

    Samples outside ``1..N`` count as zero.  Returns ``(lags, R)``.  ``y`` may be 2-D
    (``n_signals x N``); the result then has one row per signal.
    """
    x = _vector(x, "x")
    y = np.asarray(y, dtype=float)
    N = x.size
    if y.shape[-1] != N:
        raise InputError(f"`y` must have the {N} samples of `x`, got {y.shape[-1]}.")
    if int(maxlag) != maxlag or not 0 <= maxlag < N:
        raise InputError(f"`maxlag` must be an integer in 0..{N - 1}, got {maxlag!r}.")
    L = int(maxlag)
    nfft = 1 << int(np.ceil(np.log2(N + L + 1)))
    c = np.fft.irfft(np.conj(np.fft.rfft(x, nfft)) * np.fft.rfft(y, nfft, axis=-1), nfft, axis=-1)
    lags = np.arange(-L, L + 1)
    return lags, c[..., lags % nfft] / N


def windowed_spectrum(x, y, l2, w=None):
    """Windowed (rectangular, half-width ``l2``) cross-spectrum estimate (3.8)-(3.9).

    ``Phi_xy(w_k) = sum_{|tau| <= l2} R_xy(tau) e^{-j tau w_k}``, by default at
    ``w_k = 2 pi k / (2 l2 + 1)``, ``k = 0..l2``.  Returns ``(w, Phi)``.
    """
    lags, R = xcorr(x, y, l2)
    if w is None:
        w = 2 * np.pi * np.arange(int(l2) + 1) / (2 * int(l2) + 1)
    w = np.asarray(w, dtype=float)
    E = np.exp(-1j * np.outer(lags, w))
    return w, R @ E


def frf_periodic(u, y, period, lines=None):
    """Frequency response estimate ``Y_k / U_k`` from periodic data (T Fig 2.9, 3.5).

    Averages the periods, takes the DFT of one period and returns ``(w, H)`` at the lines
    ``k`` (default: all ``1..floor((Np-1)/2)`` where ``U_k`` is nonzero), ``w`` in rad/sample.
    """
    ub = period_average(u, period)
    yb = period_average(y, period)
    U, Y = np.fft.fft(ub), np.fft.fft(yb)
    Np = ub.size
    if lines is None:
        k = np.arange(1, (Np - 1) // 2 + 1)
        k = k[np.abs(U[k]) > 1e-9 * np.abs(U).max()]
    else:
        k = np.asarray(lines, dtype=int)
    return 2 * np.pi * k / Np, Y[k] / U[k]


def snr_noise_std(y0, snr, H=None):
    """Standard deviation of the white noise ``e`` such that ``var(y0) / var(H e) = snr``."""
    if not np.isfinite(snr) or snr <= 0:
        raise InputError(f"`snr` must be a positive variance ratio, got {snr!r}.")
    gain2 = 1.0
    if H is not None:
        from .systems import h2norm2, qcoeffs
        gain2 = h2norm2(*qcoeffs(H))
    return float(np.sqrt(np.var(y0) / snr / gain2))

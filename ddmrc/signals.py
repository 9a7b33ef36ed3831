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

from .exceptions import InputError, InputTypeError
from .systems import h2norm2, qcoeffs

__all__ = [
    "prbs", "multisine", "periodic", "period_average", "periodic_xcorr", "periodic_spectrum",
    "periodic_cross_spectrum", "xcorr", "windowed_spectrum", "frf_periodic", "snr_noise_std",
]


def _vector(x, name):
    if isinstance(x, (str, bytes)):
        raise InputTypeError(f"`{name}` is a {type(x).__name__} ({x[:40]!r}); give the samples as an array of numbers.")
    try:
        a = np.asarray(x)
        if a.dtype.kind == "c":
            if np.any(a.imag != 0):
                raise InputError(f"`{name}` is complex (imaginary part up to {np.abs(a.imag).max():.3g}): give a real "
                                 f"signal (np.real({name}) if the imaginary part is rounding).")
            a = a.real
        a = a.astype(float)
    except (TypeError, ValueError) as err:
        if isinstance(err, InputError):
            raise
        raise InputTypeError(f"`{name}` must be an array of numbers, one sample per time step ({err}).") from None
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
        period 255 used in T §3.6.2 and §3.6.3.
    periods : int
        Number of repetitions.
    amplitude : float
        The sequence takes the values ``+amplitude`` and ``-amplitude``.

    Returns
    -------
    ndarray
        ``periods * (2**nbits - 1)`` samples.

    Raises
    ------
    InputError
        If ``nbits`` is not an integer in 2..32, ``periods`` not a positive integer or
        ``amplitude`` not positive.

    Notes
    -----
    The excitation of every example in T (§3.6, §4.5, §5.2.2).  One period of a +-1 sequence sums
    to +1, so the periodic auto-correlation (2.15) is ``R_r(tau) = 1`` at ``tau = 0`` and
    ``-1/Np`` elsewhere: the spectrum (2.16) is ``Phi_r(0) = 1/Np`` and ``Phi_r(w_k) = (Np + 1)/Np``
    at every other line.  T §3.6.2 approximates it by 1 at every line except DC; the DC line is
    about ``Np`` times weaker than the others.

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
    seed : int or numpy.random.Generator, optional
        Seed of the random phases (used only with ``phases="random"``).

    Returns
    -------
    ndarray
        ``periods * period`` samples.

    Raises
    ------
    InputError
        If ``period`` is not an integer >= 2, a line is outside ``0..Np/2`` or ``phases`` is an
        unknown string.

    Notes
    -----
    T §5.1.5 mentions a multisine as one way to obtain a flat periodic spectrum
    ``Phi_r(w_k) = 1``; T's examples use a PRBS (:func:`prbs`).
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
    """Repeat one period ``periods`` times.

    Parameters
    ----------
    x_period : array_like
        One period of the signal.
    periods : int
        Number of repetitions.

    Returns
    -------
    ndarray
        ``periods * len(x_period)`` samples.

    Notes
    -----
    Builds the ``n_p``-period excitations of T §2.4.4 (``N = n_p N_p``).
    """
    return np.tile(_vector(x_period, "x_period"), int(periods))


def period_average(x, period):
    """Average of the ``N/period`` periods of ``x`` (one period, ``period`` samples).

    Parameters
    ----------
    x : array_like
        A whole number of periods of a signal.
    period : int
        Samples per period ``Np``.

    Returns
    -------
    ndarray
        The mean period.

    Raises
    ------
    InputError
        If ``len(x)`` is not a whole number of periods.

    Notes
    -----
    With periodic data the periodic part is the same in every period and the noise averages out
    (the averaged noise ``v_m`` of (5.37)).  Since ``r`` repeats, a correlation with ``r`` over the
    ``n_p`` periods, such as (3.14), equals the periodic correlation with the averaged period, so
    ddmrc computes those of T §2.4.4 and §3.2 on one period.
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

    Parameters
    ----------
    x, y : array_like
        One period each, of equal length (use :func:`period_average` first).

    Returns
    -------
    ndarray
        ``R_xy(tau)`` for ``tau = 0..Np-1`` (indices taken modulo ``Np``).

    Raises
    ------
    InputError
        If the lengths differ.

    Notes
    -----
    With ``x = y`` this is the periodic auto-correlation (2.15); with ``y = eps_s`` it is (3.14)
    computed on one averaged period.
    """
    x, y = _vector(x, "x"), _vector(y, "y")
    if x.size != y.size:
        raise InputError(f"`x` and `y` must be one period of equal length, got {x.size} and {y.size}.")
    return np.real(np.fft.ifft(np.conj(np.fft.fft(x)) * np.fft.fft(y))) / x.size


def periodic_spectrum(x):
    """Periodic spectrum ``Phi_x(w_k) = |X_k|^2 / Np`` of one period ``x`` (all ``Np`` lines).

    Parameters
    ----------
    x : array_like
        One period.

    Returns
    -------
    ndarray
        ``Phi_x(w_k)``, ``k = 0..Np-1``.

    Notes
    -----
    The spectrum (2.16), the DFT of the periodic auto-correlation (2.15).
    """
    X = np.fft.fft(_vector(x, "x"))
    return np.abs(X) ** 2 / X.size


def periodic_cross_spectrum(x, y):
    """Periodic cross-spectrum ``Phi_xy(w_k) = conj(X_k) Y_k / Np`` (DFT of :func:`periodic_xcorr`).

    Parameters
    ----------
    x, y : array_like
        One period each, of equal length.

    Returns
    -------
    ndarray of complex
        ``Phi_xy(w_k)``, ``k = 0..Np-1``; for ``y = H x`` in periodic steady state,
        ``Phi_xy = H Phi_x``.

    Notes
    -----
    The estimate (3.13) of ``Phi_{r eps_s}`` when ``x = r`` and ``y = eps_s``.
    """
    x, y = _vector(x, "x"), _vector(y, "y")
    return np.conj(np.fft.fft(x)) * np.fft.fft(y) / x.size


def xcorr(x, y, maxlag):
    """Cross-correlation estimate ``R_xy(tau) = 1/N sum_t x(t - tau) y(t)``, ``|tau| <= maxlag``.

    Parameters
    ----------
    x : array_like
        ``N`` samples.
    y : array_like
        ``N`` samples, or a 2-D array ``n_signals x N`` (the result then has one row per signal).
    maxlag : int
        Largest lag, ``0..N-1``.

    Returns
    -------
    lags : ndarray
        ``-maxlag..maxlag``.
    R : ndarray
        The correlations at ``lags`` (last axis).

    Raises
    ------
    InputError
        If the lengths differ or ``maxlag`` is out of range.

    Notes
    -----
    The estimate (3.8) (and the correlations of (2.30)); samples outside ``1..N`` count as zero.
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
    """Windowed (rectangular, half-width ``l2``) cross-spectrum estimate.

    Parameters
    ----------
    x, y : array_like
        The two signals (``y`` may be 2-D, as in :func:`xcorr`).
    l2 : int
        Half-width of the lag window.
    w : array_like, optional
        Frequencies in rad/sample; by default ``w_k = 2 pi k / (2 l2 + 1)``, ``k = 0..l2``.

    Returns
    -------
    w : ndarray
        The frequencies.
    Phi : ndarray of complex
        ``Phi_xy(w_k) = sum_{|tau| <= l2} R_xy(tau) e^{-j tau w_k}``.

    Notes
    -----
    The spectral estimates of T §3.2 for non-periodic data: (3.8) for the correlations, (3.9) for
    ``Phi_{r eps_s}``, on the frequency grid of (3.10).
    """
    lags, R = xcorr(x, y, l2)
    if w is None:
        w = 2 * np.pi * np.arange(int(l2) + 1) / (2 * int(l2) + 1)
    w = np.asarray(w, dtype=float)
    E = np.exp(-1j * np.outer(lags, w))
    return w, R @ E


def frf_periodic(u, y, period, lines=None):
    """Frequency response estimate ``Y_k / U_k`` from periodic data.

    Parameters
    ----------
    u, y : array_like
        Input and output, a whole number of periods each.
    period : int
        Samples per period.
    lines : array_like of int, optional
        DFT lines ``k``; by default all of ``1..floor((Np-1)/2)`` where ``U_k`` is nonzero.

    Returns
    -------
    w : ndarray
        ``2 pi k / Np`` in rad/sample.
    H : ndarray of complex
        The estimate at those lines.

    Notes
    -----
    Averages the periods and divides the DFTs of one period: the measured frequency responses of
    T Fig. 2.9 (plant) and of the closed loops in Fig. 3.5 and Fig. 3.6.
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
    """Standard deviation of the white noise ``e`` such that ``var(y0) / var(H e) = snr``.

    Parameters
    ----------
    y0 : array_like
        Noise-free output.
    snr : float
        Signal-to-noise ratio in terms of variance (positive).
    H : control.TransferFunction, optional
        Noise filter (``v = H e``); white noise if None.

    Returns
    -------
    float
        ``sqrt(var(y0) / snr / ||H||_2^2)``.

    Raises
    ------
    InputError
        If ``snr`` is not positive and finite.

    Notes
    -----
    T's examples set the noise by an SNR "in terms of variance": about 10 in §3.6.2, 100 and 10 in
    §5.2.2.
    """
    if not np.isfinite(snr) or snr <= 0:
        raise InputError(f"`snr` must be a positive variance ratio, got {snr!r}.")
    gain2 = 1.0
    if H is not None:
        gain2 = h2norm2(*qcoeffs(H))
    return float(np.sqrt(np.var(y0) / snr / gain2))

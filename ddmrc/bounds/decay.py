"""Impulse responses of ``Delta`` and the decay constants ``|d(k)| <= A gamma^k`` of T §3.5 (:func:`decay_fit`)."""

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter
from scipy.stats import norm

from ..evaluation import delta_tf, stable_den
from ..exceptions import InputError
from ..systems import freqresp
from .checks import integer_number, real_number

__all__ = ["delta_impulse", "delta_response", "derivative_bound", "tail_bound", "DecayFit", "decay_fit"]


def delta_impulse(Ms, G, K, n):
    """First ``n`` samples of the impulse response ``d(k)`` of the true ``Delta = Ms - K(1 - Ms)G``.

    For a simulated plant, to compare the a-posteriori estimate of ``A, gamma`` with the truth.

    Parameters
    ----------
    Ms : control.TransferFunction
        Model of the stability condition.
    G : control.TransferFunction
        The plant.
    K : control.TransferFunction
        The controller.
    n : int
        Number of samples.

    Returns
    -------
    ndarray, shape (n,)
        ``d(0..n-1)``.

    Raises
    ------
    InputError
        If ``Delta`` is unstable (then no ``A, gamma`` with ``gamma < 1`` exist).

    Notes
    -----
    ``d(k)`` is the impulse response of T §3.5's assumption ``|d(k)| <= A gamma^k``.
    """
    n = integer_number(n, "n")
    num, den = delta_tf(Ms, G, K)
    if not stable_den(den):
        raise InputError("Delta = Ms - K(1 - Ms)G is unstable for this controller: no A, gamma < 1 exist "
                         "(Condition 1 of Theorem 3.1 fails).")
    u = np.zeros(n)
    u[0] = 1.0
    return lfilter(num, den, u)


def delta_response(Ms, G, K, w):
    """Frequency response ``Delta(e^{jw}) = Ms - K(1 - Ms)G`` of the true ``Delta`` at ``w`` (rad/sample).

    Parameters
    ----------
    Ms : control.TransferFunction
        Model of the stability condition.
    G : control.TransferFunction
        The plant.
    K : control.TransferFunction
        The controller.
    w : array_like
        Frequencies in rad/sample.

    Returns
    -------
    ndarray of complex
        ``Delta(e^{jw})``, with the integrators of ``K`` cancelled exactly against the zeros of
        ``1 - Ms`` at 1.

    Notes
    -----
    ``Delta(rho)`` of Theorem 3.1, what ``Delta-hat`` of (3.15) or (3.32) estimates.
    """
    return freqresp(delta_tf(Ms, G, K), np.asarray(w, dtype=float))


def derivative_bound(d):
    """``sum_k k |d(k)|``: a bound on ``||d Delta/dw||_inf`` from the impulse response itself.

    Parameters
    ----------
    d : array_like
        Impulse response ``d(0), d(1), ...``.

    Returns
    -------
    float
        The bound.

    Notes
    -----
    T Appendix A.2 bounds the derivative by ``A gamma/(1-gamma)^2``, which over-estimates this sum
    when ``|d(k)| <= A gamma^k``.
    """
    d = np.asarray(d, dtype=float)
    return float(np.sum(np.arange(d.size) * np.abs(d)))


def tail_bound(d, Np):
    """``2 sum_{k >= Np} |d(k)|``: the aliasing bound (A.6) before ``|d(k)| <= A gamma^k`` is used.

    Parameters
    ----------
    d : array_like
        Impulse response ``d(0), d(1), ...`` (long enough to cover the tail).
    Np : int
        Period length.

    Returns
    -------
    float
        The bound.

    Notes
    -----
    The middle term of T (A.6); :func:`truncation_error` is its right-hand side.
    """
    Np = integer_number(Np, "Np")
    return float(2 * np.sum(np.abs(np.asarray(d, dtype=float)[Np:])))


@dataclass
class DecayFit:
    """``|d(k)| <= A gamma^k``, fitted by :func:`decay_fit`.

    Attributes
    ----------
    A, gamma : float
        The decay constants.
    objective : str
        ``"grid"`` (minimises :func:`grid_error`), ``"truncation"`` (minimises :func:`truncation_error`)
        or ``"fixed"`` (``gamma`` given).
    value : float
        The minimised term for ``Np`` (``nan`` without ``Np``).
    envelope : ndarray
        The values the fit bounds: ``|d(k)|``, less ``z * noise_std`` when a noise floor was given.
    verifiable : int
        Number of lags where the envelope is above zero (significantly nonzero coefficients).

    Notes
    -----
    The assumption of T §3.5 on the impulse response of ``Delta``, "verified a posteriori".
    """

    A: float
    gamma: float
    objective: str
    value: float
    envelope: np.ndarray
    verifiable: int

    def bound(self, k):
        """``A gamma^k``.

        Parameters
        ----------
        k : array_like
            Lags.

        Returns
        -------
        ndarray
            The envelope at ``k``.
        """
        return self.A * self.gamma ** np.asarray(k, dtype=float)

    def check(self, d, noise_std=0.0, z=None):
        """True if ``|d(k)| <= A gamma^k + z noise_std`` at every lag of ``d`` (a-posteriori check).

        Parameters
        ----------
        d : array_like
            Impulse response to check.
        noise_std : float or array_like, optional
            Standard deviation of each ``d(k)``.
        z : float, optional
            Number of standard deviations; ``None``: the two-sided normal quantile at a family-wise level
            of 5 % over the lags (Bonferroni), so that an estimate that satisfies the bound fails the check
            in at most 5 % of the noise realisations.

        Returns
        -------
        bool
            Whether every lag is within the bound.
        """
        d = np.abs(np.asarray(d, dtype=float))
        z = _bonferroni_z(d.size) if z is None else float(z)
        return bool(np.all(d <= self.bound(np.arange(d.size)) + z * np.asarray(noise_std) + 1e-15))


def _bonferroni_z(n, alpha=0.05):
    """Two-sided normal quantile at family-wise level ``alpha`` over ``n`` coefficients."""
    return float(norm.isf(alpha / (2 * max(int(n), 1))))


def decay_fit(d, *, Np=None, objective="grid", gamma=None, noise_std=None, z=None, gammas=None):
    """Fit ``|d(k)| <= A gamma^k`` to an impulse response (T §3.5: verify ``A, gamma`` a posteriori).

    For each ``gamma`` the smallest ``A`` is ``max_k e(k)/gamma^k`` with ``e(k)`` the envelope ``|d(k)|``
    (or ``max(|d(k)| - z noise_std(k), 0)`` for a noisy estimate such as the FIR estimate (3.31): only
    what stands out of the noise can be verified).  ``gamma`` is chosen on a grid to minimise the
    term the bound is used for.

    Parameters
    ----------
    d : array_like
        Impulse response ``d(0), d(1), ...`` (true, or estimated: ``theta-hat``).
    Np : int, optional
        Period; needed for ``objective="truncation"`` and to report ``value``.
    objective : {"grid", "truncation"}
        Minimise ``A gamma/(1-gamma)^2`` (Theorem 3.6) or ``2 A gamma^Np/(1-gamma)`` (Theorem 3.7).
    gamma : float, optional
        Fix ``gamma`` and return the smallest ``A``.
    noise_std : float or array_like, optional
        Standard deviation of each ``d(k)`` (e.g. :func:`fir_noise_std`).
    z : float, optional
        Number of standard deviations of the noise floor; default the two-sided normal quantile at
        a family-wise level of 5 % over the lags (Bonferroni: 3.66 for 255 lags), so that pure
        noise rarely passes for a coefficient.
    gammas : array_like, optional
        Grid of ``gamma`` values in (0, 1) (default: 4000 values, dense near 1).

    Returns
    -------
    DecayFit
        The fit.

    Raises
    ------
    InputError
        On an empty or non-finite ``d``, an unknown ``objective``, ``objective="truncation"`` without
        ``Np``, or values out of range.

    Notes
    -----
    A finite record says nothing about lags beyond it, and a noisy one nothing below its noise floor:
    the fit is a *consistency check*, not a proof (T §3.5: ``A`` and ``gamma`` "are in general not
    known beforehand and might need to be verified a posteriori").

    Examples
    --------
    >>> import numpy as np
    >>> f = decay_fit(0.5 * 0.8 ** np.arange(60), Np=60)
    >>> round(f.A, 3), round(f.gamma, 2)
    (0.5, 0.8)
    """
    d = np.abs(np.asarray(d, dtype=float).ravel())
    if d.size == 0 or not np.all(np.isfinite(d)):
        raise InputError("`d` must be a non-empty finite impulse response.")
    if objective not in ("grid", "truncation"):
        raise InputError(f"`objective` must be 'grid' (Theorem 3.6) or 'truncation' (Theorem 3.7), got {objective!r}.")
    if Np is not None:
        Np = integer_number(Np, "Np")
    if objective == "truncation" and Np is None and gamma is None:
        raise InputError("`Np` is needed for objective='truncation' (the term 2 A gamma^Np/(1-gamma)).")
    env = d.copy()
    if noise_std is not None:
        ns = np.broadcast_to(np.asarray(noise_std, dtype=float), d.shape)
        if np.any(ns < 0) or not np.all(np.isfinite(ns)):
            raise InputError("`noise_std` must be finite and non-negative.")
        z = _bonferroni_z(d.size) if z is None else real_number(z, "z", low=0.0)
        env = np.maximum(d - z * ns, 0.0)
    k = np.arange(d.size)
    verifiable = int(np.count_nonzero(env > 0))

    def term(A, g):
        if Np is None:
            return np.nan
        return (A * g / (1 - g) ** 2 * np.pi / Np) if objective == "grid" else 2 * A * g ** Np / (1 - g)

    if not np.any(env > 0):
        g = 0.0 if gamma is None else real_number(gamma, "gamma", low=0.0, high=1.0, high_open=True)
        return DecayFit(0.0, g, "fixed" if gamma is not None else objective, 0.0 if Np else np.nan, env, 0)
    nz = env > 0
    if gamma is not None:
        g = real_number(gamma, "gamma", low=0.0, high=1.0, low_open=True, high_open=True)
        A = float(np.max(env[nz] / g ** k[nz]))
        return DecayFit(A, g, "fixed", term(A, g), env, verifiable)
    if gammas is None:
        gammas = np.unique(np.concatenate([np.linspace(0.01, 0.9, 200), 1 - np.logspace(-4, -1, 3800)]))
    gammas = np.asarray(gammas, dtype=float)
    if np.any((gammas <= 0) | (gammas >= 1)):
        raise InputError("`gammas` must lie in (0, 1).")
    # log A(gamma) = max_k (log e(k) - k log gamma), for all gammas at once
    logA = np.max(np.log(env[nz])[None, :] - np.outer(np.log(gammas), k[nz]), axis=1)
    if objective == "grid":
        crit = logA + np.log(gammas) - 2 * np.log1p(-gammas)
    else:
        crit = logA + Np * np.log(gammas) - np.log1p(-gammas)
    i = int(np.argmin(crit))
    A, g = float(np.exp(logA[i])), float(gammas[i])
    return DecayFit(A, g, objective, term(A, g), env, verifiable)

"""Data of the finite-data bounds: the FIR estimate (3.31) of ``Delta``, the input spectrum, the noise."""

from dataclasses import dataclass

import numpy as np

from ..data import Experiment
from ..exceptions import InputError, InputTypeError
from ..stability import periodic_constraint
from ..structures import Structure
from ..systems import hinfnorm
from .checks import check_experiment

__all__ = ["input_spectrum", "noise_variance", "FIREstimate", "fir_hinfnorm", "fir_estimate", "fir_noise_std"]


def input_spectrum(experiment):
    """Excitation spectrum ``Phi_r(w_k) = |R_k|^2/Np`` at all ``Np`` lines of one (averaged) period.

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data.

    Returns
    -------
    ndarray, shape (Np,)
        The spectrum (2.16).

    Notes
    -----
    ``Phi_r,min``, its minimum, enters the noise term of Theorems 3.6 and 3.7 (T defines it over the
    lines ``k = 0..Np-1``).
    """
    check_experiment(experiment)
    R = experiment.dft["R"]
    return np.abs(R) ** 2 / experiment.period


def noise_variance(experiment):
    """Variance of the output noise from the scatter of the periods about their mean.

    ``sigma-hat^2 = sum_i sum_t (y_i(t) - y-bar(t))^2 / (Np (n_p - 1))``: unbiased for stationary noise
    on periodic data (the noise-free output is the same in every period).  For white noise it
    estimates ``sigma^2`` (``||H_v||_inf = 1``).

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data with at least 2 periods.

    Returns
    -------
    float
        ``sigma-hat^2``.

    Raises
    ------
    InputError
        With fewer than 2 periods.

    Notes
    -----
    Not in T, which takes ``sigma`` as a priori information in Theorems 3.6 and 3.7; an estimate from
    the data makes the resulting bound itself an estimate.
    """
    check_experiment(experiment)
    if experiment.n_periods < 2:
        raise InputError("`experiment` has one period: the noise variance needs at least 2 periods to compare.")
    Y = experiment.y.reshape(-1, experiment.period)
    return float(np.sum((Y - Y.mean(axis=0)) ** 2) / (Y.size - Y.shape[1]))


@dataclass
class FIREstimate:
    """FIR estimate (3.31) of ``Delta(rho)``, affine in ``rho``: ``theta-hat(rho) = theta0 - Theta @ rho``.

    ``theta-hat`` is the inverse DFT of ``Delta-hat(e^{j w_k}, rho) = c_k - D_k rho`` at all ``Np`` lines
    (the deconvolution of ``R_{r eps_s}`` by ``R_r``), and ``Delta-hat(e^{jw}) = Gamma(e^{jw})^T theta-hat``
    (3.32) interpolates the line values.

    Attributes
    ----------
    theta0 : ndarray, shape (Np,)
        Constant part of ``theta-hat``.
    Theta : ndarray, shape (Np, n_params)
        Linear part of ``theta-hat``.
    c : ndarray, shape (Np,)
        ``Delta-hat`` at all lines ``k = 0..Np-1`` is ``c - D @ rho``.
    D : ndarray, shape (Np, n_params)
        Linear part of the line values.
    Np : int
        Length of the model (the period).
    Phi_r : ndarray, shape (Np,)
        Excitation spectrum at the lines.

    Notes
    -----
    T §3.5, "Implementation using finite impulse response model": the estimate is the time-domain
    equivalent of ``Delta-hat(e^{j w_k}, rho)``, with expectation ``d_per``.
    """

    theta0: np.ndarray
    Theta: np.ndarray
    c: np.ndarray
    D: np.ndarray
    Np: int
    Phi_r: np.ndarray

    def theta(self, rho, dc=None):
        """FIR coefficients at ``rho``.

        Parameters
        ----------
        rho : array_like
            Parameters.
        dc : float, optional
            A real number that replaces the DC line value ``Delta-hat(1)``.

        Returns
        -------
        ndarray, shape (Np,)
            ``theta-hat(rho)``.
        """
        th = self.theta0 - self.Theta @ np.asarray(rho, dtype=float)
        if dc is not None:
            th = th + (float(dc) - float(np.real(self.line_values(rho)[0]))) / self.Np
        return th

    def line_values(self, rho):
        """``Delta-hat(e^{j w_k}, rho)`` at all ``Np`` lines.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray of complex, shape (Np,)
            ``c - D @ rho``.
        """
        return self.c - self.D @ np.asarray(rho, dtype=float)

    def freqresp(self, w, rho, dc=None):
        """``Delta-hat(e^{jw}, rho)`` of the FIR model (3.32) at ``w`` (rad/sample).

        Parameters
        ----------
        w : array_like
            Frequencies in rad/sample.
        rho : array_like
            Parameters.
        dc : float, optional
            Replacement DC line value, as in :meth:`theta`.

        Returns
        -------
        ndarray of complex
            ``Gamma(e^{jw})^T theta-hat``.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return np.exp(-1j * np.outer(w, np.arange(self.Np))) @ self.theta(rho, dc)

    def hinfnorm(self, rho, dc=None):
        """``||Delta-hat||_inf`` of the FIR model, over all frequencies (:func:`fir_hinfnorm`).

        Parameters
        ----------
        rho : array_like
            Parameters.
        dc : float, optional
            Replacement DC line value, as in :meth:`theta`.

        Returns
        -------
        float
            The norm.
        """
        return fir_hinfnorm(self.theta(rho, dc))


def fir_hinfnorm(theta, oversample=32):
    """H-infinity norm of the FIR filter ``sum_t theta_t q^-t``.

    Parameters
    ----------
    theta : array_like
        FIR coefficients.
    oversample : int, optional
        The FFT grid has at least ``oversample * len(theta)`` points (and at least 4096).

    Returns
    -------
    float
        The norm, refined around the peak of the grid (a lower bound that is tight to the grid's
        resolution).

    Notes
    -----
    ``||Delta-hat||_inf`` of the FIR model (3.32), the quantity that Theorem 3.7 bounds.
    """
    theta = np.asarray(theta, dtype=float)
    n = max(1 << int(np.ceil(np.log2(oversample * theta.size))), 1 << 12)
    return hinfnorm((theta, np.ones(1)), n)[0]


def _all_lines(experiment, structure, Ms):
    """``(c, D)`` of ``Delta-hat`` at all ``Np`` lines (conjugate symmetry above ``Np/2``)."""
    Np = experiment.period
    R = experiment.dft["R"]
    if np.any(np.abs(R) <= 1e-8 * np.abs(R).max()):
        raise InputError("the FIR estimate (3.31) needs every DFT line excited (assumption A6; Psi Psi^T is "
                         "singular otherwise): the excitation has no power at the lines "
                         f"{np.flatnonzero(np.abs(R) <= 1e-8 * np.abs(R).max())[:6].tolist()}. Use a PRBS or a full "
                         "multisine.")
    k = np.arange(Np // 2 + 1)
    con = periodic_constraint(experiment, structure, Ms=Ms, frequencies=2 * np.pi * k / Np)
    c = np.empty(Np, dtype=complex)
    D = np.empty((Np, structure.n_params), dtype=complex)
    c[k] = con.c
    D[k] = con.D
    up = np.arange(Np // 2 + 1, Np)
    c[up] = np.conj(c[Np - up])
    D[up] = np.conj(D[Np - up])
    return c, D


def fir_estimate(experiment, structure, *, Ms):
    """FIR estimate (3.31) of ``Delta(rho) = Ms - K(rho)(1 - Ms)G`` of length ``Np``, affine in ``rho``.

    ``theta-hat = [Psi Psi^T]^-1 Psi eps_s`` with ``psi(t) = [r(t) .. r(t - Np + 1)]``; for periodic data
    it is the deconvolution of ``R_{r eps_s}`` by ``R_r``, i.e. the inverse DFT of
    ``Delta-hat(e^{j w_k}, rho)`` at all lines ``k = 0..Np-1``.  Computed from the DFT lines.

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data (every line excited).
    structure : Structure
        The controller structure.
    Ms : control.TransferFunction
        ``M`` for stable minimum-phase plants (Lemma 3.1).

    Returns
    -------
    FIREstimate
        The affine estimate.

    Raises
    ------
    InputError
        If ``Ms`` is missing, the data are not open-loop periodic data, or a DFT line is not excited
        (A6: ``Psi Psi^T`` is singular).
    InputTypeError
        If ``experiment`` or ``structure`` has the wrong type.

    Notes
    -----
    T §3.5: "the FIR estimate ``theta-hat`` is the deconvolution of ``R-hat_{r eps_s}(tau)`` and
    ``R_r(tau)``.  This is the inverse Fourier transform of ``Delta-hat(e^{-j w_k}, rho)``".

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import plants, signals, structures
    >>> from ddmrc.plants import benchmarks as bm
    >>> G, M = bm.flexible_transmission(), bm.flexible_reference(0.606)
    >>> exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(5, 2), period=31)
    >>> fe = fir_estimate(exp, structures.integral(5), Ms=M)
    >>> fe.Theta.shape
    (31, 6)
    """
    check_experiment(experiment)
    if not isinstance(structure, Structure):
        raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
    if Ms is None:
        raise InputError("`Ms` is required (Lemma 3.1: Ms = M for a stable minimum-phase plant).")
    c, D = _all_lines(experiment, structure, Ms)
    theta0 = np.real(np.fft.ifft(c))
    Theta = np.real(np.fft.ifft(D, axis=0))
    return FIREstimate(theta0, Theta, c, D, experiment.period, input_spectrum(experiment))


def fir_noise_std(experiment, structure, rho, *, Ms, dc="data", pooled=True):
    """Standard deviation of each coefficient of the FIR estimate (3.31) at ``rho``, from the periods.

    The estimate is the mean of the ``n_p`` one-period estimates; their scatter gives the noise
    level of the mean (``std / sqrt(n_p)``).  Below this floor ``|d(k)| <= A gamma^k`` cannot be
    verified from the data.  The noise of the line values is independent from line to line, so
    the covariance of ``theta-hat`` is circulant and every coefficient has the same variance: by
    default the variance is pooled over the coefficients (``(n_p - 1) Np`` degrees of freedom
    instead of ``n_p - 1``).

    Parameters
    ----------
    experiment : Experiment
        At least 2 periods.
    structure, rho, Ms
        The structure, the parameters and ``Ms``, as in :func:`fir_estimate`.
    dc : {"data", "line1"}
        ``"data"``: the FIR model of all lines (3.31); ``"line1"``: its DC line replaced by
        ``Re Delta-hat(e^{j w_1})`` (as :func:`design_theorem37` does with ``dc="robust"``).
    pooled : bool
        Pool the variance over the coefficients (default) or return one estimate per coefficient.

    Returns
    -------
    ndarray, shape (Np,)
        The standard deviations.

    Raises
    ------
    InputError
        With fewer than 2 periods or an unknown ``dc``.

    Notes
    -----
    The circulant covariance is that of T Appendix A.3 ("``[Psi Psi^T]`` and ``S_theta`` are circulant
    matrices").  The noise floor serves the a-posteriori check of ``A, gamma`` that T §3.5 asks for.
    """
    check_experiment(experiment)
    if dc not in ("data", "line1"):
        raise InputError(f"`dc` must be 'data' or 'line1', got {dc!r}.")
    n_p, Np = experiment.n_periods, experiment.period
    if n_p < 2:
        raise InputError("`experiment` has one period: the scatter needs at least 2 periods.")
    th = []
    for i in range(n_p):
        sl = slice(i * Np, (i + 1) * Np)
        e = Experiment(experiment.r[sl], experiment.y[sl], Ts=experiment.Ts, period=Np)
        fe = fir_estimate(e, structure, Ms=Ms)
        th.append(fe.theta(rho, None if dc == "data" else float(np.real(fe.line_values(rho)[1]))))
    var = np.array(th).var(axis=0, ddof=1) / n_p
    if pooled:
        var = np.full(Np, var.mean())
    return np.sqrt(var)

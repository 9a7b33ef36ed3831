"""Asymptotic accuracy of the controller estimators, T chapter 5 (Case C1).

For a known plant ``G``, reference model ``M`` and structure with the ideal controller
``K* = M / (G (1 - M))`` in it (Case C1, ``K(rho_0) = K*``), the estimators of T §5.1 and §5.3 have
``sqrt(N)(rho-hat - rho_0) -> N(0, P)`` with the covariance matrices

* ``P_p``, PEM with the tailor-made noise model, the Cramér-Rao bound (5.1)-(5.3): ``sigma^2 C_1^-1``;
* ``P_i``, PEM on the inverse of the controller (5.13)-(5.14): ``= P_p``;
* ``P_IV``, IV with instruments from a repeated experiment (5.5)-(5.6): ``sigma^2 R_0^-1 (C_2 + C_3) R_0^-1``;
* ``P_c``, the correlation approach (CbT), an extended IV (5.17);
* ``P_eiv``, periodic EIV with ``n_p`` periods (5.24)-(5.25), with a correction (below);
* ``P_m``, model-based with a full-order FIR model (5.49): ``sigma^2 R_0^-1 C_2 R_0^-1``.

(``N`` is the number of samples of one experiment; ``P_IV`` needs a second one.)  Every matrix is a
spectral integral, computed here on a frequency grid rather than by simulation:

* ``phi_0 = B_0 r`` with ``B_0 = beta (1 - M)^2 G`` (T (2.20)), so
  ``R_0 = 1/2pi int B_0 B_0^H Phi_r dw``, ``C_2 = 1/2pi int |H*|^2 B_0 B_0^H Phi_r dw`` and
  ``C_1 = 1/2pi int (B_0/H*)(B_0/H*)^H Phi_r dw``, where ``H* = K* (1 - M)^2 H_v`` (5.3);
* the noise part of the regressor is ``phi~ = B_v e``, ``B_v = beta (1 - M)^2 H_v``, so
  ``C_3 = E{[H* phi~][H* phi~]^T} = sigma^2/2pi int |H*|^2 B_v B_v^H dw`` (5.6), (5.25);
* CbT's ``Q`` and ``S`` (5.17) are (cross-)correlations at the instrument lags:
  ``Q_{l,i} = 1/2pi int W B_{0,i} Phi_r e^{j w tau_l} dw``, ``S_{l,m} = 1/2pi int |W|^2 |H*|^2 Phi_r
  e^{j w (tau_l - tau_m)} dw`` (``W = 1`` for ``L = 1 - M``, ``1/Phi_r`` for ``L = (1 - M)/Phi_r``).

The excitation enters through ``Phi_r``: white with unit variance (T's A8, the default), white noise
shaped by a filter, or a periodic signal, whose spectrum is made of the lines
``Phi_r(w_k) = |R_k|^2 / Np`` at ``w_k = 2 pi k / Np``; the integrals against ``Phi_r`` are then sums
over the lines (exact for periodic data in steady state, ``N = n_p Np -> inf``).  Integrals over
the continuous noise spectrum use the midpoint rule on ``n_grid`` frequencies, which for the
rational integrands here is exact up to terms of the order of the integrands' impulse responses
after ``n_grid`` samples.  Integrators of the structure are cancelled exactly against the zeros
of ``1 - M`` at 1, so that DC lines are finite.

A correction to (5.24).  The EIV estimate is ``rho-hat - rho_0 ~ -R_0^-1 (1/N) sum_j sum_t [phi_0(t) +
1/(n_p - 1) sum_{k != j} phi~_k(t)] w_j(t)`` with the equation error ``w_j = rho_0^T phi~_j = H* e_j``.
In the covariance of the noise-times-noise term, the product of the pair of periods ``(j, k)`` meets
that of ``(j, k)`` itself, which gives ``C_3`` of (5.25), and that of ``(k, j)``, which gives the cross term
``C_4 = 1/sigma^2 sum_tau c(tau) c(-tau)^T = sigma^2/2pi int conj(H*)^2 B_v B_v^T dw`` with
``c(tau) = E{phi~(t + tau) w(t)}``, which (5.24) leaves out (it is not small: for ``beta = 1`` and white
noise ``C_4 = C_3``).
:func:`p_eiv` returns ``sigma^2 R_0^-1 (C_2 + (C_3 + C_4)/(n_p - 1)) R_0^-1`` (``form="exact"``, which the
Monte Carlo tests confirm) or T's expression (``form="thesis"``).  The IV estimate with a repeated
experiment (5.5) has no such term: its instruments come from one experiment and its equation
error from the other.
"""

from dataclasses import dataclass

import numpy as np

from .exceptions import InputError, InputTypeError
from .polynomials import polymul, polyval_q
from .structures import Structure
from .systems import as_tf, check_model, is_stable, one_minus, qcoeffs

__all__ = ["optimal_rho", "SpectralTerms", "spectral_terms", "p_p", "p_i", "p_iv", "p_c", "p_eiv", "p_m",
           "covariances"]


# ----------------------------------------------------------------------------------------------
# inputs
# ----------------------------------------------------------------------------------------------

def _check_structure(structure):
    if not isinstance(structure, Structure):
        raise InputTypeError("`structure` must be a ddmrc.structures.Structure (e.g. structures.integral(5)), "
                             f"got {type(structure).__name__}.")


def _check_n_grid(n_grid):
    if isinstance(n_grid, (bool, np.bool_)) or int(n_grid) != n_grid or n_grid < 64:
        raise InputError(f"`n_grid` must be an integer >= 64 (number of frequencies of the integrals), got {n_grid!r}.")
    return int(n_grid)


def _plant(G, Ts=None, name="G"):
    G = as_tf(G, Ts, name)
    b, a = qcoeffs(G)
    if not is_stable((b, a)):
        raise InputError(f"`{name}` is unstable: the accuracy results of T §5.1 are for stable plants excited in "
                         "open loop (T Fig 2.1). Give a stable plant.")
    return G, b, a


def _grid(n):
    """Midpoint grid ``2 pi (k + 1/2) / n``: rectangle rule for periodic integrands, never at DC."""
    return 2 * np.pi * (np.arange(n) + 0.5) / n


def _excitation(excitation, Ts, n_grid):
    """``(w, weight, Phi_r, periodic)`` of the excitation: integrals are ``sum(weight * f(w) * Phi_r)``."""
    if excitation is None:
        w = _grid(n_grid)
        return w, np.full(w.size, 1.0 / n_grid), np.ones(w.size), False
    if hasattr(excitation, "dt") or isinstance(excitation, tuple):
        F = as_tf(excitation, Ts, "excitation")
        fb, fa = qcoeffs(F)
        if not is_stable((fb, fa)):
            raise InputError("the excitation filter `excitation` must be stable (r = F e, e white with unit variance).")
        w = _grid(n_grid)
        return w, np.full(w.size, 1.0 / n_grid), np.abs(polyval_q(fb, w) / polyval_q(fa, w)) ** 2, False
    x = np.asarray(excitation, dtype=float)
    if x.ndim != 1 or x.size < 3 or not np.all(np.isfinite(x)):
        raise InputError("`excitation` must be None (white, unit variance), a stable shaping filter, or one period of "
                         f"a periodic signal as a finite 1-D array of >= 3 samples; got shape {x.shape}.")
    Np = x.size
    Phi = np.abs(np.fft.fft(x)) ** 2 / Np
    if np.max(Phi) <= 0:
        raise InputError("`excitation` is identically zero.")
    return 2 * np.pi * np.arange(Np) / Np, np.full(Np, 1.0 / Np), Phi, True


def optimal_rho(G, M, structure, *, F=None, excitation=None, n_grid=1 << 14):
    """The optimal controller parameters ``rho_0 = argmin J(rho)`` of Definition 2.1 for a known plant.

    ``J(rho) = ||F (1 - M)[M - K(rho)(1 - M) G]||_2^2`` (2.6) is quadratic in ``rho``; its minimiser is the
    least-squares solution on the frequency grid (midpoint rule, ``n_grid`` frequencies).  With an
    ``excitation`` the integrand is weighted by its spectrum ``Phi_r``: the limit of the data-driven
    estimates for that excitation in Case C2 (e.g. (5.31)-(5.32) for EIV: the line sum
    ``1/Np sum_k |...|^2 Phi_r(w_k)`` for a periodic excitation).

    Parameters
    ----------
    G, M : control.TransferFunction
        Plant and reference model (discrete, same sampling time).
    structure : Structure
        Controller parameterisation.
    F : control.TransferFunction, optional
        Weighting filter of (2.1) (default 1).
    excitation : None, control.TransferFunction or array_like
        ``None`` (default): ``J`` itself (2.6).  Otherwise the spectrum weighting ``Phi_r`` of a shaping
        filter or of one period of a periodic signal, as in :func:`spectral_terms`.
    n_grid : int
        Number of frequencies of the midpoint rule.

    Returns
    -------
    ndarray
        ``rho_0``.  In Case C1 (``K* = M/(G(1 - M))`` in the structure) ``K(rho_0) = K*`` and
        ``J(rho_0) = 0``.

    Raises
    ------
    InputError
        If ``1 - M`` lacks the zeros at 1 that the structure's integrators need (``J`` is then
        unbounded), or on a bad ``n_grid``.

    Notes
    -----
    ``rho_0`` of (2.9), the limit of the consistent estimators (CbT: Theorems 2.1-2.3) and the
    reference against which T chapter 5 measures accuracy.  It needs the plant, so it serves
    simulations and tests, not tuning.

    Examples
    --------
    >>> import numpy as np, ddmrc
    >>> from ddmrc import structures, systems
    >>> G = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
    >>> K = structures.integral(1)
    >>> M, _ = systems.closed_loop(G, K.controller([0.8, -0.5]))
    >>> np.round(optimal_rho(G, M, K), 8)
    array([ 0.8, -0.5])
    """
    _check_structure(structure)
    n_grid = _check_n_grid(n_grid)
    G = as_tf(G, name="G")
    Ts = G.dt
    mn, md = check_model(M, Ts, "M")
    bg, ag = qcoeffs(G)
    onum, oden = one_minus(mn, md)
    structure.freqresp_times(np.zeros(1), onum, oden, name="1 - M")
    w, wt, Phi, _ = _excitation(excitation, Ts, n_grid)
    Fw = 1.0
    if F is not None:
        fb, fa = qcoeffs(as_tf(F, Ts, "F"))
        Fw = polyval_q(fb, w) / polyval_q(fa, w)
    a = Fw * polyval_q(polymul(onum, mn), w) / polyval_q(polymul(oden, md), w)
    B = structure.freqresp_times(w, polymul(onum, onum), polymul(oden, oden), name="(1 - M)^2")
    B = B * (Fw * polyval_q(bg, w) / polyval_q(ag, w))
    sq = np.sqrt(wt * Phi)
    A = np.vstack([(B * sq).real.T, (B * sq).imag.T])
    rhs = np.concatenate([(a * sq).real, (a * sq).imag])
    rho, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    return rho


# ----------------------------------------------------------------------------------------------
# the spectral terms
# ----------------------------------------------------------------------------------------------

@dataclass
class SpectralTerms:
    """Matrices of T chapter 5 for a known plant (see :func:`spectral_terms`).

    Attributes
    ----------
    rho0 : ndarray
        ``rho_0`` (:func:`optimal_rho`).
    R0 : ndarray
        ``R_0`` of (5.6) and (5.28).
    C1 : ndarray
        ``C_1`` of (5.2).
    C2 : ndarray
        ``C_2`` of (5.6).
    C3 : ndarray
        ``C_3`` of (5.6) and (5.25).
    C4 : ndarray
        The EIV cross term (module notes).
    sigma2 : float
        Noise variance ``sigma^2``.
    periodic : bool
        Whether the excitation is periodic.
    C3_lines, C4_lines : ndarray or None
        ``C_3`` and ``C_4`` on the DFT lines of a periodic excitation (None otherwise).

    Notes
    -----
    ``C3`` and ``C4`` include ``sigma^2`` (they are expectations over the noise, as in T (5.6)).
    Private fields hold the frequency responses for :func:`p_c`.
    """

    rho0: np.ndarray
    R0: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    C3: np.ndarray
    C4: np.ndarray
    sigma2: float
    periodic: bool
    C3_lines: np.ndarray = None
    C4_lines: np.ndarray = None
    _w: np.ndarray = None
    _wt: np.ndarray = None
    _Phi: np.ndarray = None
    _B0: np.ndarray = None
    _Hs: np.ndarray = None
    _Ci: np.ndarray = None


def _herm(X, wt, Y=None):
    """``Re sum_k wt_k X[:, k] Y[:, k]^H`` (``Y = X`` by default)."""
    Y = X if Y is None else Y
    return np.real((X * wt) @ Y.conj().T)


def spectral_terms(G, M, structure, *, sigma2=1.0, Hv=None, excitation=None, n_grid=1 << 14, c1_tol=1e-8):
    """The matrices ``R_0, C_1, C_2, C_3`` of T chapter 5 (and the EIV cross term ``C_4``) in Case C1.

    Parameters
    ----------
    G : control.TransferFunction
        True plant (stable, discrete).
    M : control.TransferFunction
        Reference model with ``K* = M/(G(1 - M))`` in the structure (Case C1).
    structure : Structure
    sigma2 : float
        Variance ``sigma^2`` of the white noise ``e`` (A2).
    Hv : control.TransferFunction, optional
        Noise model, ``v = H_v e`` (A2; default 1, white output noise as A9).
    excitation : None, control.TransferFunction or array_like
        ``None``: white with unit variance (A8).  A stable filter ``F``: ``r = F e_r`` with ``e_r`` white of
        unit variance, ``Phi_r = |F|^2``.  A 1-D array: one period of a periodic excitation (A5), whose
        spectrum is the line spectrum ``|R_k|^2 / Np`` (e.g. ``signals.prbs(7)``).
    n_grid : int
        Frequencies of the integrals over continuous spectra (midpoint rule).
    c1_tol : float
        Case C1 test: ``J(rho_0) <= c1_tol ||(1 - M) M||_2^2``.

    Returns
    -------
    SpectralTerms

    Raises
    ------
    InputError
        If the plant is unstable, ``sigma2`` is not positive, ``1 - M`` lacks the zeros at 1 that the
        structure's integrators need, or ``K*`` is not in the structure (Case C2: T's covariance
        formulas do not apply; the estimators then converge to ``rho_0`` without these covariances).
    InputTypeError
        Arguments of the wrong type.

    Notes
    -----
    ``R_0 = lim 1/N sum phi_0 phi_0^T`` (5.6), ``C_1`` (5.2) with ``H* = K* H_y~`` (5.3),
    ``H_y~ = (1 - M)^2 H_v`` (2.18), ``C_2``, ``C_3`` (5.6) (``C_3`` of (5.25) is the same matrix), computed
    as the spectral integrals of the module notes.  ``B_0 / H* = (beta / K*) G / H_v``: the structure's
    common denominator and integrators cancel in ``beta / K*``, so the integrand is finite at DC.
    """
    _check_structure(structure)
    n_grid = _check_n_grid(n_grid)
    G, bg, ag = _plant(G)
    Ts = G.dt
    if isinstance(sigma2, (bool, np.bool_)) or not np.isscalar(sigma2) or not np.isfinite(sigma2) or sigma2 <= 0:
        raise InputError(f"`sigma2` must be a positive noise variance, got {sigma2!r}.")
    sigma2 = float(sigma2)
    mn, md = check_model(M, Ts, "M")
    onum, oden = one_minus(mn, md)
    structure.freqresp_times(np.zeros(1), onum, oden, name="1 - M")
    if Hv is None:
        hb, ha = np.ones(1), np.ones(1)
    else:
        hb, ha = qcoeffs(as_tf(Hv, Ts, "Hv"))
        if not (is_stable((hb, ha)) and is_stable((ha, hb))):
            raise InputError("`Hv` must be stable with a stable inverse (T assumption A2).")
    rho0 = optimal_rho(G, M, structure, n_grid=n_grid)
    wc = _grid(n_grid)
    # Case C1 check: J(rho_0) against ||(1 - M) M||^2
    o2n, o2d = polymul(onum, onum), polymul(oden, oden)
    a = polyval_q(polymul(onum, mn), wc) / polyval_q(polymul(oden, md), wc)
    Gc = polyval_q(bg, wc) / polyval_q(ag, wc)
    B0c = structure.freqresp_times(wc, o2n, o2d, name="(1 - M)^2") * Gc
    J0 = float(np.mean(np.abs(a - rho0 @ B0c) ** 2))
    ref = float(np.mean(np.abs(a) ** 2))
    if J0 > c1_tol * ref:
        raise InputError(f"the ideal controller K* = M/(G(1 - M)) is not in the structure (Case C2: J(rho_0) = "
                         f"{J0:.3g}, {J0 / ref:.2g} of ||(1 - M)M||^2): the covariance formulas of T §5.1 hold in "
                         "Case C1 only. Choose M = K G/(1 + K G) for a controller K of the structure (as M_1 of "
                         "T (5.33)), or a richer structure.")

    def responses(w):
        Gw = polyval_q(bg, w) / polyval_q(ag, w)
        Hw = polyval_q(hb, w) / polyval_q(ha, w)
        Bv = structure.freqresp_times(w, o2n, o2d, name="(1 - M)^2") * Hw       # beta (1 - M)^2 H_v
        B0 = Bv * (Gw / Hw)                                                      # beta (1 - M)^2 G
        Hs = rho0 @ Bv                                                           # H* = K* (1 - M)^2 H_v
        # beta / K*: numerators over the common denominator (integrators cancel in the ratio)
        Nb = structure.freqresp_times(w, polymul(*([[1.0, -1.0]] * structure.n_int)), [1.0], name="1")
        Kn = rho0 @ Nb
        if np.any(np.abs(Kn) <= 1e-12 * np.abs(Kn).max()):
            raise InputError("K* has a zero on the unit circle at a frequency of the grid: the Cramér-Rao bound "
                             "(5.1) is infinite there. Use another reference model.")
        Ci = Nb / Kn * (Gw / Hw)                                                 # B_0 / H*
        return B0, Bv, Hs, Ci

    w, wt, Phi, periodic = _excitation(excitation, Ts, n_grid)
    B0, _, Hs, Ci = responses(w)
    R0 = _herm(B0, wt * Phi)
    C1 = _herm(Ci, wt * Phi)
    C2 = _herm(B0, wt * Phi * np.abs(Hs) ** 2)
    # noise-only terms on the continuous grid (and on the lines of a periodic excitation)
    _, Bvc, Hsc, _ = responses(wc)
    wtc = np.full(wc.size, sigma2 / n_grid)
    C3 = _herm(Bvc, wtc * np.abs(Hsc) ** 2)
    C4 = np.real((Bvc * (wtc * np.conj(Hsc) ** 2)) @ Bvc.T)
    C3l = C4l = None
    if periodic:
        _, Bvl, Hsl, _ = responses(w)
        wtl = sigma2 * wt
        C3l = _herm(Bvl, wtl * np.abs(Hsl) ** 2)
        C4l = np.real((Bvl * (wtl * np.conj(Hsl) ** 2)) @ Bvl.T)
    return SpectralTerms(rho0, R0, C1, C2, C3, C4, sigma2, periodic, C3l, C4l, w, wt, Phi, B0, Hs, Ci)


def _inv(R0, name="R_0"):
    c = np.linalg.cond(R0)
    if not np.isfinite(c) or c > 1e12:
        raise InputError(f"{name} is singular (condition number {c:.3g}): the excitation is not persistently "
                         "exciting for this structure (T A7), e.g. a periodic signal with fewer excited lines than "
                         "parameters. Use a richer excitation or fewer parameters.")
    return np.linalg.inv(R0)


def _sandwich(Ri, C, sigma2):
    P = sigma2 * Ri @ C @ Ri
    return (P + P.T) / 2


# ----------------------------------------------------------------------------------------------
# the covariance matrices
# ----------------------------------------------------------------------------------------------

_COMMON = """
    Parameters
    ----------
    G, M : control.TransferFunction
        True plant (stable) and reference model, with ``K* = M/(G(1 - M))`` in the structure (Case C1).
    structure : Structure
    sigma2 : float
        Variance of the white noise ``e``, ``v = H_v e``.
    Hv : control.TransferFunction, optional
        Noise model (default 1).
    excitation : None, control.TransferFunction or array_like
        White unit-variance excitation (default), a shaping filter, or one period of a periodic
        excitation (see :func:`spectral_terms`).
    n_grid : int
        Frequencies of the integrals over continuous spectra.
    terms : SpectralTerms, optional
        Precomputed :func:`spectral_terms` (then ``G, M, structure`` and the noise arguments are not used).
"""


def _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms):
    if terms is not None:
        if not isinstance(terms, SpectralTerms):
            raise InputTypeError(f"`terms` must be a SpectralTerms from spectral_terms, got {type(terms).__name__}.")
        return terms
    return spectral_terms(G, M, structure, sigma2=sigma2, Hv=Hv, excitation=excitation, n_grid=n_grid)


def p_p(G=None, M=None, structure=None, *, sigma2=1.0, Hv=None, excitation=None, n_grid=1 << 14, terms=None):
    """Cramér-Rao bound ``P_p = sigma^2 C_1^-1`` (5.1)-(5.3): PEM with the tailor-made noise model.
    {common}
    Returns
    -------
    ndarray, shape (n_params, n_params)
        Asymptotic covariance of ``sqrt(N)(rho-hat - rho_0)``.

    Raises
    ------
    InputError
        As :func:`spectral_terms`, or a singular ``C_1``.

    Notes
    -----
    ``C_1 = 1/2pi int (B_0/H*)(B_0/H*)^H Phi_r dw`` (5.2) with ``B_0 / H* = beta G / (K* H_v)``: computed by
    spectral integral.  It is also the Fisher information (divided by ``N / sigma^2``) of the direct plant
    parameterisation ``G(rho) = M / ((1 - M) K(rho))`` (T §5.1.3, remark): ``dG/drho = -G beta / K``.
    """
    t = _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms)
    P = t.sigma2 * _inv(t.C1, "C_1")
    return (P + P.T) / 2


def p_i(G=None, M=None, structure=None, *, sigma2=1.0, Hv=None, excitation=None, n_grid=1 << 14, terms=None):
    """``P_i`` (5.13): PEM on the inverse of the controller with the correct noise model.
    {common}
    Returns
    -------
    ndarray, shape (n_params, n_params)

    Raises
    ------
    InputError
        As :func:`spectral_terms`.

    Notes
    -----
    Evaluated from (5.13) with ``psi = -L_i beta / K*^2 r`` (5.12) and ``H_i* = L_i H_y~ / (M (1 - M))`` (5.11):
    ``psi / H_i* = -beta M / (K* . K*(1 - M) . H_v) r`` (the filter ``L_i`` cancels), which uses ``M`` where
    :func:`p_p` uses ``G``; in Case C1 ``M / (K*(1 - M)) = G`` and ``P_i = P_p`` (5.14).  Spectral integral.
    """
    t = _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms)
    if G is None or M is None or structure is None:
        # from precomputed terms only C_1 is available: (5.14)
        return p_p(terms=t)
    G, bg, ag = _plant(G)
    mn, md = check_model(M, G.dt, "M")
    onum, oden = one_minus(mn, md)
    hb, ha = (np.ones(1), np.ones(1)) if Hv is None else qcoeffs(as_tf(Hv, G.dt, "Hv"))
    w, wt, Phi = t._w, t._wt, t._Phi
    Nb = structure.freqresp_times(w, polymul(*([[1.0, -1.0]] * structure.n_int)), [1.0], name="1")
    KM = t.rho0 @ structure.freqresp_times(w, onum, oden, name="1 - M")      # K*(1 - M), finite at DC
    Mw = polyval_q(mn, w) / polyval_q(md, w)
    Hw = polyval_q(hb, w) / polyval_q(ha, w)
    X = Nb / (t.rho0 @ Nb) * (Mw / (KM * Hw))                               # psi / H_i* per unit r
    C = _herm(X, wt * Phi)
    P = t.sigma2 * _inv(C, "the information matrix of (5.13)")
    return (P + P.T) / 2


def p_iv(G=None, M=None, structure=None, *, sigma2=1.0, Hv=None, excitation=None, n_grid=1 << 14, terms=None):
    """``P_IV = sigma^2 R_0^-1 (C_2 + C_3) R_0^-1`` (5.5)-(5.6): IV with instruments from a repeated experiment.
    {common}
    Returns
    -------
    ndarray, shape (n_params, n_params)
        Covariance of ``sqrt(N)(rho-hat - rho_0)``, ``N`` the length of *one* of the two experiments.

    Raises
    ------
    InputError
        As :func:`spectral_terms`, or a singular ``R_0``.

    Notes
    -----
    T §5.1.2, Case C1: the instruments of a second experiment with the same input.  Spectral
    integrals; ``C_3`` over the continuous noise spectrum (the two experiments' noises are
    independent, so only the pairing of the instrument noise with itself and of the equation error with
    itself enters).
    """
    t = _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms)
    return _sandwich(_inv(t.R0), t.C2 + t.C3, t.sigma2)


def p_m(G=None, M=None, structure=None, *, sigma2=1.0, Hv=None, excitation=None, n_grid=1 << 14, terms=None):
    """``P_m = sigma^2 R_0^-1 C_2 R_0^-1`` (5.49): model-based estimate with a full-order FIR model.
    {common}
    Returns
    -------
    ndarray, shape (n_params, n_params)

    Raises
    ------
    InputError
        As :func:`spectral_terms`, or a singular ``R_0``.

    Notes
    -----
    Proposition 5.1 (A9, ``n_p -> inf``); also the limit ``P_opt`` of ``P_eiv`` as ``n_p -> inf`` (T §5.1.5).
    Spectral integrals (line sums for a periodic excitation).  For finite ``n_p`` the model-based
    estimate also has a bias of order ``sigma^2 / n_p`` (least squares on the averaged period, whose
    regressor noise has variance ``sigma^2 / n_p``), which this covariance does not describe.
    """
    t = _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms)
    return _sandwich(_inv(t.R0), t.C2, t.sigma2)


def p_eiv(G=None, M=None, structure=None, *, n_p, form="exact", sigma2=1.0, Hv=None, excitation=None,
          n_grid=1 << 14, terms=None):
    """``P_eiv`` (5.24)-(5.25): periodic errors-in-variables estimate with ``n_p`` periods.
    {params}
    n_p : int
        Number of periods, ``>= 2``.
    form : {"exact", "thesis"}
        ``"exact"`` (default): ``sigma^2 R_0^-1 (C_2 + (C_3 + C_4)/(n_p - 1)) R_0^-1`` with the cross term
        ``C_4`` (module notes); ``"thesis"``: T (5.24), without ``C_4``.

    Returns
    -------
    ndarray, shape (n_params, n_params)
        Covariance of ``sqrt(N)(rho-hat - rho_0)``, ``N = n_p Np``.

    Raises
    ------
    InputError
        ``n_p < 2``, an unknown ``form``, or as :func:`spectral_terms`.

    Notes
    -----
    Spectral integrals.  For a periodic excitation ``C_3`` and ``C_4`` are taken on the ``Np`` DFT lines,
    which for white output noise gives the exact covariance of the linearised error
    ``-R_0^-1 (1/N) sum_j sum_t [phi_0 + 1/(n_p - 1) sum_{k != j} phi~_k] w_j`` of :func:`ddmrc.eiv` with
    ``filtering="period"``, for any ``Np`` (each period's regressor noise is its own noise filtered
    cyclically); over the continuous spectrum (other excitations) it is the limit ``Np -> inf`` of
    Theorem 5.1.  ``C_3 + C_4`` is the variance of the noise-times-noise term and is positive
    semi-definite; ``C_4`` alone need not be.
    """
    if isinstance(n_p, (bool, np.bool_)) or int(n_p) != n_p or n_p < 2:
        raise InputError(f"`n_p` must be an integer >= 2 (the EIV instruments come from the other periods), "
                         f"got {n_p!r}.")
    if form not in ("exact", "thesis"):
        raise InputError(f"`form` must be 'exact' or 'thesis', got {form!r}.")
    t = _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms)
    C3 = t.C3_lines if t.periodic else t.C3
    C4 = t.C4_lines if t.periodic else t.C4
    noise = C3 + (C4 if form == "exact" else 0.0)
    return _sandwich(_inv(t.R0), t.C2 + noise / (int(n_p) - 1), t.sigma2)


def p_c(G=None, M=None, structure=None, *, l1, instruments="two-sided", L="1-M", sigma2=1.0, Hv=None,
        excitation=None, n_grid=1 << 14, terms=None):
    """``P_c = sigma^2 (Q^T Q)^-1 Q^T S Q (Q^T Q)^-1`` (5.17): the correlation approach (CbT).
    {params}
    l1 : int
        Instrument lags, as in :func:`ddmrc.cbt`.
    instruments : {"two-sided", "causal"}
        ``zeta(t) = [r(t + l1) .. r(t - l1)]`` (2.29) or ``[r(t) .. r(t - l1)]`` (2.48), the two choices of
        :func:`ddmrc.cbt` (the lags ``tau`` of ``zeta_l(t) = r(t - tau_l)`` are ``-l1..l1`` or ``0..l1``).
    L : {"1-M", "exact"}
        Error filter ``1 - M`` (T §5.1, and ``L="1-M"`` of :func:`ddmrc.cbt`) or ``(1 - M)/Phi_r`` ((2.33), (2.45),
        ``L="exact"``).

    Returns
    -------
    ndarray, shape (n_params, n_params)

    Raises
    ------
    InputError
        Bad ``l1`` / ``instruments`` / ``L``, fewer lags than parameters, or as :func:`spectral_terms`.

    Notes
    -----
    T §5.1.4, Case C1: the covariance of an extended instrumental-variable estimate, with
    ``Q = lim 1/N sum zeta phi_0^T`` and ``S = lim 1/N sum [H* zeta][H* zeta]^T``.  ``Q`` and ``S`` are the
    correlations of the module notes at the instrument lags, by spectral integral (line sums for a
    periodic excitation, where ``l1 <= (Np - 1)/2`` as in :func:`ddmrc.cbt`).  It does not include the
    finite-data bias (2.44).
    For periodic data ddmrc's CbT works on the averaged period, whose noise has variance
    ``sigma^2 / n_p``; the covariance of ``sqrt(N)(rho-hat - rho_0)`` is the same.
    """
    if isinstance(l1, (bool, np.bool_)) or int(l1) != l1 or l1 < 0:
        raise InputError(f"`l1` must be a non-negative integer number of lags, got {l1!r}.")
    if instruments not in ("two-sided", "causal"):
        raise InputError(f"`instruments` must be 'two-sided' (T (2.29)) or 'causal' (T (2.48)), got {instruments!r}.")
    if L not in ("1-M", "exact"):
        raise InputError(f"`L` must be '1-M' or 'exact', got {L!r}.")
    t = _get_terms(G, M, structure, sigma2, Hv, excitation, n_grid, terms)
    l1 = int(l1)
    lags = np.arange(-l1, l1 + 1) if instruments == "two-sided" else np.arange(0, l1 + 1)
    n = t.R0.shape[0]
    if lags.size < n:
        raise InputError(f"`l1` = {l1} gives {lags.size} instrument lags for {n} parameters; use more lags.")
    if t.periodic and l1 > (t._w.size - 1) // 2:
        raise InputError(f"`l1` = {l1} exceeds (Np - 1)/2 = {(t._w.size - 1) // 2} for the periodic excitation.")
    w, wt, Phi = t._w, t._wt, t._Phi
    W = np.ones(w.size) if L == "1-M" else np.where(Phi > 0, 1.0 / np.where(Phi > 0, Phi, 1.0), 0.0)
    E = np.exp(1j * np.outer(lags, w))                                         # e^{j w tau}
    Q = np.real((E * (wt * W * Phi)) @ t._B0.T)                                # (n_lags, n)
    x = wt * W ** 2 * Phi * np.abs(t._Hs) ** 2
    S = np.real((E * x) @ E.conj().T)
    QtQ = Q.T @ Q
    Qi = _inv(QtQ, "Q^T Q")
    P = t.sigma2 * Qi @ Q.T @ S @ Q @ Qi
    return (P + P.T) / 2


for _f in (p_p, p_i, p_iv, p_m, p_eiv, p_c):
    _f.__doc__ = _f.__doc__.replace("{common}", _COMMON).replace("{params}", _COMMON.rstrip("\n"))


def covariances(G, M, structure, *, sigma2=1.0, Hv=None, excitation=None, l1=25, instruments="two-sided",
                L="1-M", n_p=2, n_grid=1 << 14):
    """All the asymptotic covariance matrices of T chapter 5 in Case C1, as a dict.

    Parameters
    ----------
    G, M, structure, sigma2, Hv, excitation, n_grid
        As in :func:`spectral_terms`.
    l1, instruments, L
        CbT's instruments and filter (:func:`p_c`).
    n_p : int
        Number of periods for ``P_eiv``.

    Returns
    -------
    dict
        ``{"P_p", "P_i", "P_IV", "P_c", "P_eiv", "P_eiv_thesis", "P_m"}`` (covariances of
        ``sqrt(N)(rho-hat - rho_0)``), and ``"terms"``, the :class:`SpectralTerms`.

    Raises
    ------
    InputError
        As the individual functions.

    Notes
    -----
    ``P_p`` (5.1) is the Cramér-Rao bound: every other matrix minus ``P_p`` is positive semi-definite.
    ``P_eiv -> P_m`` as ``n_p -> inf``.  For the criterion, ``E{J(rho-hat)} ~ trace(H P)/N`` with
    ``H = 1/2pi int B_0 B_0^H dw`` the Hessian of ``J`` (2.6) (``= R_0`` for a white unit-variance excitation).

    Examples
    --------
    >>> import numpy as np, ddmrc
    >>> from ddmrc import structures, systems
    >>> G = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
    >>> K = structures.integral(1)
    >>> M, _ = systems.closed_loop(G, K.controller([0.8, -0.5]))
    >>> P = covariances(G, M, K, sigma2=0.01, l1=10, n_p=4)
    >>> bool(np.all(np.linalg.eigvalsh(P["P_m"] - P["P_p"]) > -1e-12))
    True
    """
    t = spectral_terms(G, M, structure, sigma2=sigma2, Hv=Hv, excitation=excitation, n_grid=n_grid)
    return {
        "P_p": p_p(terms=t),
        "P_i": p_i(G, M, structure, sigma2=sigma2, Hv=Hv, excitation=excitation, n_grid=n_grid, terms=t),
        "P_IV": p_iv(terms=t),
        "P_c": p_c(l1=l1, instruments=instruments, L=L, terms=t),
        "P_eiv": p_eiv(n_p=n_p, terms=t),
        "P_eiv_thesis": p_eiv(n_p=n_p, form="thesis", terms=t),
        "P_m": p_m(terms=t),
        "terms": t,
    }


# ----------------------------------------------------------------------------------------------
# the criterion J (2.6) as a least-squares problem, for a known plant
# ----------------------------------------------------------------------------------------------

def one_minus_squared(M):
    """The filter ``(1 - M)^2`` of T (2.6) and (2.20) as q^-1 coefficients.

    Parameters
    ----------
    M : control.TransferFunction
        Reference model (discrete).

    Returns
    -------
    num, den : ndarray
        q^-1 coefficients of ``(1 - M)^2``: ``(den_M - num_M)^2`` over ``den_M^2``.

    Notes
    -----
    ``beta (1 - M)^2 G`` is the regressor ``B_0`` of (2.20) whose spectrum gives ``R_0`` (5.6), and
    ``(1 - M)^2`` is the filter of the noise in the equation error of CbT (2.44); pass the pair to
    :meth:`ddmrc.structures.Structure.freqresp_times`, which cancels the structure's integrators against its
    zeros at 1.

    Examples
    --------
    >>> import ddmrc
    >>> num, den = one_minus_squared(ddmrc.qtf([0, 0.5], [1, -0.5], 1))
    >>> num.tolist(), den.tolist()
    ([1.0, -2.0, 1.0], [1.0, -1.0, 0.25])
    """
    on, od = one_minus(*qcoeffs(M))
    return np.convolve(on, on), np.convolve(od, od)


def criterion_ls(G, M, structure, *, n_grid=1 << 16):
    """The criterion ``J(rho)`` of (2.6) (``F = 1``) as a least-squares problem ``||A rho - b||^2``.

    ``J(rho) = ||(1 - M)[M - K(rho)(1 - M) G]||_2^2 = 1/2pi int |(1 - M) M - rho^T beta (1 - M)^2 G|^2 dw``
    is quadratic in ``rho``; on ``n_grid`` equally spaced frequencies ``w_k = 2 pi k / n_grid`` (DC included,
    the rectangle rule of :func:`ddmrc.evaluation.criterion_J`) it is ``||A rho - b||^2`` with real and
    imaginary parts stacked.

    Parameters
    ----------
    G, M : control.TransferFunction
        Plant and reference model (discrete, same sampling time).
    structure : Structure
        Controller parameterisation ``K(rho) = beta^T rho``.
    n_grid : int
        Number of frequencies (default ``2^16``).

    Returns
    -------
    A : ndarray, shape (2 n_grid, n_params)
        ``[Re B; Im B] / sqrt(n_grid)``, ``B = beta (1 - M)^2 G`` on the grid.
    b : ndarray, shape (2 n_grid,)
        ``[Re a; Im a] / sqrt(n_grid)``, ``a = (1 - M) M`` on the grid.

    Raises
    ------
    InputError
        If ``1 - M`` lacks the zeros at 1 that the structure's integrators need, or on a bad ``n_grid``.

    Notes
    -----
    The minimiser is ``rho_0`` of (2.9) (as :func:`optimal_rho`, which uses the midpoint rule), and with
    ``R`` the Cholesky factor of ``A^T A``, ``J(rho) = J(rho_0) + ||R (rho - rho_0)||^2``: the Hessian ``H = R^T R``
    for which ``E J(rho-hat) ~ J(rho_0) + tr(H P)/N`` for an estimator of covariance ``P/N`` (T chapter 5).
    Pass ``(A, b)`` to :class:`ddmrc.solve.LinearProblem` to solve it.

    Examples
    --------
    >>> import numpy as np, ddmrc
    >>> from ddmrc import structures, systems
    >>> G = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
    >>> K = structures.integral(1)
    >>> M, _ = systems.closed_loop(G, K.controller([0.8, -0.5]))
    >>> A, b = criterion_ls(G, M, K, n_grid=1024)
    >>> np.round(np.linalg.lstsq(A, b, rcond=None)[0], 8)
    array([ 0.8, -0.5])
    """
    _check_structure(structure)
    n = _check_n_grid(n_grid)
    G = as_tf(G, name="G")
    bg, ag = qcoeffs(G)
    mn, md = check_model(M, G.dt, "M")
    w = 2 * np.pi * np.arange(n) / n
    Bw = structure.freqresp_times(w, *one_minus_squared(M), name="(1 - M)^2") * (polyval_q(bg, w) / polyval_q(ag, w))
    Mw = polyval_q(mn, w) / polyval_q(md, w)
    aw = (1 - Mw) * Mw
    A = np.vstack([Bw.real.T, Bw.imag.T]) / np.sqrt(n)
    return A, np.concatenate([aw.real, aw.imag]) / np.sqrt(n)


__all__ += ["one_minus_squared", "criterion_ls"]

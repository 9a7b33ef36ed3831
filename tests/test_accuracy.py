"""Tests of ddmrc.accuracy: the asymptotic covariance matrices of T chapter 5 (Case C1).

What the formulas must do, checked here:

* ``optimal_rho`` is the minimiser of ``J`` (2.6) (against ddmrc.evaluation's independent ``J``) and gives
  T's ``rho_0`` for ``M_1`` (5.33);
* ``P_p`` (5.1) is the inverse Fisher information of the direct plant parameterisation
  ``G(rho) = M/((1 - M) K(rho))``, computed here by numerical differentiation of python-control's
  frequency responses; ``P_i = P_p`` (5.14); ``P_p`` bounds every other matrix from below; ``P_eiv -> P_m``
  as ``n_p -> inf``; T's ``P_eiv`` for ``n_p = 2`` is ``P_IV``;
* ``R_0`` on a periodic excitation is the matrix the EIV estimate sees in noise-free data;
* Monte Carlo on a tiny example (first-order plant, 2-parameter integral controller), seed 2010 fixed
  before looking, tolerances of 4 Monte-Carlo standard errors: the covariance of
  ``sqrt(N)(rho-hat - rho_0)`` of ddmrc.eiv, ddmrc.cbt (two-sided and causal instruments),
  ddmrc.vrft with a repeated experiment and ddmrc.modelbased against ``P_eiv``, ``P_c``, ``P_IV``, ``P_m``;
* the second-order noise term of the EIV estimate has the covariance ``C_3 + C_4``, not ``C_3`` as in
  T (5.24) (direct Monte Carlo of the term);
* bad input raises errors that name the argument.
"""

import numpy as np
import pytest
from helpers import tf_response

import ddmrc
from ddmrc import Experiment, InputError, InputTypeError, plants, signals, structures, systems
from ddmrc import accuracy as acc
from ddmrc.correlation import correlation_problem
from ddmrc.errors_in_variables import eiv_problem
from ddmrc.modelbased import model_based_problem
from ddmrc.plants import benchmarks
from ddmrc.systems import one_minus, polymul, qcoeffs
from ddmrc.virtual_reference import vrft_problem

G_S = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
K_S = structures.integral(1)
RHO_S = np.array([0.8, -0.5])
M_S, _ = systems.closed_loop(G_S, K_S.controller(RHO_S))
HV = ddmrc.qtf([1], [1, -0.5], 1)

G_FT = benchmarks.flexible_transmission_nmp()
K_FT = structures.integral(5)
RHO_C1 = np.array([0.2045, -0.2715, 0.2931, -0.2396, 0.1643, 0.0084])
M1, _ = systems.closed_loop(G_FT, K_FT.controller(RHO_C1))

SEED = 2010


def _ls(problem):
    return np.linalg.lstsq(problem.A, problem.b, rcond=None)[0]


def _psd(A, tol=1e-10):
    return np.linalg.eigvalsh((A + A.T) / 2).min() >= -tol * np.abs(A).max()


# --- optimal_rho -------------------------------------------------------------------------------

def test_optimal_rho_case_c1():
    np.testing.assert_allclose(acc.optimal_rho(G_FT, M1, K_FT), RHO_C1, atol=1e-10)
    np.testing.assert_allclose(acc.optimal_rho(G_S, M_S, K_S), RHO_S, atol=1e-12)


def test_optimal_rho_minimises_J_case_c2(rng):
    M2 = benchmarks.flexible_reference(0.606)
    rho0 = acc.optimal_rho(G_FT, M2, K_FT)
    J = ddmrc.evaluation.criterion_J
    J0 = J(G_FT, M2, K_FT.controller(rho0))
    assert J0 > 1e-3                                          # Case C2: J(rho_0) > 0
    for _ in range(4):
        d = 1e-3 * rng.standard_normal(6)
        assert J(G_FT, M2, K_FT.controller(rho0 + d)) > J0


# --- identities between the formulas -----------------------------------------------------------

def _fisher_direct(G, M, structure, rho, sigma2, Hv, Phi_r, n=4096, h=1e-6):
    """Fisher information / N of y = G(rho) r + Hv e with G(rho) = M/((1 - M) K(rho)), numerically."""
    w = 2 * np.pi * (np.arange(n) + 0.5) / n
    Mw, Hw = tf_response(M, w), tf_response(Hv, w)

    def Grho(r):
        return Mw / ((1 - Mw) * tf_response(structure.controller(r), w))
    dG = np.array([(Grho(rho + h * e) - Grho(rho - h * e)) / (2 * h) for e in np.eye(rho.size)])
    return np.real((dG * (Phi_r(w) / np.abs(Hw) ** 2 / n)) @ dG.conj().T) / sigma2


def test_p_p_is_the_cramer_rao_bound_of_the_direct_parameterisation():
    F = ddmrc.qtf([1, 0.4], [1, -0.3], 1)                   # a coloured excitation r = F e_r
    sigma2 = 0.04
    P = acc.p_p(G_S, M_S, K_S, sigma2=sigma2, Hv=HV, excitation=F)
    fim = _fisher_direct(G_S, M_S, K_S, RHO_S, sigma2, HV, lambda w: np.abs(tf_response(F, w)) ** 2)
    np.testing.assert_allclose(np.linalg.inv(P), fim, rtol=1e-6)


@pytest.mark.parametrize("excitation", [None, "prbs"])
def test_p_i_equals_p_p(excitation):
    exc = signals.prbs(6) if excitation == "prbs" else None
    for G, M, K in ((G_S, M_S, K_S), (G_FT, M1, K_FT)):
        Pp = acc.p_p(G, M, K, sigma2=0.1, Hv=HV, excitation=exc)
        Pi = acc.p_i(G, M, K, sigma2=0.1, Hv=HV, excitation=exc)
        np.testing.assert_allclose(Pi, Pp, rtol=1e-8, atol=1e-12 * np.abs(Pp).max())


@pytest.mark.parametrize("excitation", [None, "prbs"])
def test_orderings_and_limits(excitation):
    exc = signals.prbs(7) if excitation == "prbs" else None
    for G, M, K, Hv in ((G_S, M_S, K_S, None), (G_S, M_S, K_S, HV), (G_FT, M1, K_FT, None)):
        P = acc.covariances(G, M, K, sigma2=0.05, Hv=Hv, excitation=exc, l1=25, n_p=3)
        assert set(P) == {"P_p", "P_i", "P_IV", "P_c", "P_eiv", "P_eiv_thesis", "P_m", "terms"}
        for name in ("P_IV", "P_c", "P_eiv", "P_eiv_thesis", "P_m"):
            assert _psd(P[name] - P["P_p"]), name                # the Cramér-Rao bound
        assert _psd(P["P_eiv"] - P["P_m"]) and _psd(P["P_IV"] - P["P_m"])
        t = P["terms"]
        far = acc.p_eiv(n_p=10 ** 9, terms=t)
        np.testing.assert_allclose(far, P["P_m"], rtol=1e-7, atol=1e-12 * np.abs(far).max())
        if exc is None:
            # T §5.1.5: C_3 of (5.25) is C_3 of (5.6), so (5.24) with n_p = 2 is P_IV
            np.testing.assert_allclose(acc.p_eiv(n_p=2, form="thesis", terms=t), P["P_IV"], rtol=1e-12)


def test_r0_is_what_the_estimates_see():
    r = signals.prbs(6, 3)
    exp = plants.open_loop_experiment(plants.LinearPlant(G_FT), r, period=63)
    t = acc.spectral_terms(G_FT, M1, K_FT, excitation=r[:63])
    _, info = eiv_problem(exp, M1, K_FT)
    np.testing.assert_allclose(info["R0_hat"], t.R0, rtol=1e-9, atol=1e-14)


def test_white_excitation_is_the_limit_of_long_periods():
    t_w = acc.spectral_terms(G_S, M_S, K_S, sigma2=0.1)
    t_p = acc.spectral_terms(G_S, M_S, K_S, sigma2=0.1, excitation=signals.prbs(12))
    # a PRBS of period 4095 is white up to O(1/Np): Phi_r = (Np + 1)/Np off DC
    np.testing.assert_allclose(t_p.R0, t_w.R0, rtol=2e-3)
    np.testing.assert_allclose(acc.p_c(l1=10, terms=t_p), acc.p_c(l1=10, terms=t_w), rtol=2e-3)
    np.testing.assert_allclose(t_p.C3_lines, t_w.C3, rtol=1e-8)


# --- Monte Carlo ---------------------------------------------------------------------------------

def _mc_check(X, P, runs):
    """X: runs x n samples of sqrt(N)(rho-hat - rho_0).  Checks the mean normalised squared error (chi-square
    with n degrees of freedom if P is right) and each diagonal second moment, within 4 standard errors."""
    n = P.shape[0]
    chi = np.einsum("ri,ij,rj->r", X, np.linalg.inv(P), X)
    se = chi.std(ddof=1) / np.sqrt(runs)
    assert abs(chi.mean() - n) < 4 * se, (chi.mean(), se)
    sq = X ** 2
    for i in range(n):
        se_i = sq[:, i].std(ddof=1) / np.sqrt(runs)
        assert abs(sq[:, i].mean() - P[i, i]) < 4 * se_i, (i, sq[:, i].mean(), P[i, i], se_i)
    return chi.mean(), se


def _noisy(nbits, n_p, sigma, runs, seed):
    Np = 2 ** nbits - 1
    r = signals.prbs(nbits, n_p)
    y0 = plants.open_loop_experiment(plants.LinearPlant(G_S), r, period=Np).y
    rng = np.random.default_rng(seed)
    return r, Np, (Experiment(r, y0 + sigma * rng.standard_normal(r.size), period=Np) for _ in range(runs))


def test_monte_carlo_eiv():
    nbits, n_p, sigma, runs = 8, 4, 0.3, 600
    r, Np, exps = _noisy(nbits, n_p, sigma, runs, SEED)
    X = np.array([_ls(eiv_problem(e, M_S, K_S)[0]) for e in exps])
    X = np.sqrt(r.size) * (X - RHO_S)
    P = acc.p_eiv(G_S, M_S, K_S, n_p=n_p, sigma2=sigma ** 2, excitation=r[:Np])
    _mc_check(X, P, runs)


def test_monte_carlo_cbt():
    nbits, n_p, sigma, runs, l1 = 7, 4, 0.1, 400, 10
    r, Np, exps = _noisy(nbits, n_p, sigma, runs, SEED + 1)
    est = {"two-sided": [], "causal": []}
    for e in exps:
        for ins in est:
            est[ins].append(_ls(correlation_problem(e, M_S, K_S, l1=l1, L="1-M", instruments=ins)[0]))
    t = acc.spectral_terms(G_S, M_S, K_S, sigma2=sigma ** 2, excitation=r[:Np])
    for ins, v in est.items():
        _mc_check(np.sqrt(r.size) * (np.array(v) - RHO_S), acc.p_c(l1=l1, instruments=ins, terms=t), runs)


def test_monte_carlo_iv_repeated_experiment():
    nbits, n_p, sigma, runs = 7, 4, 0.1, 400
    r, Np, exps = _noisy(nbits, n_p, sigma, 2 * runs, SEED + 2)
    exps = list(exps)
    X = np.array([_ls(vrft_problem(exps[2 * i], M_S, K_S, instrument_experiment=exps[2 * i + 1])[0])
                  for i in range(runs)])
    P = acc.p_iv(G_S, M_S, K_S, sigma2=sigma ** 2, excitation=r[:Np])
    _mc_check(np.sqrt(r.size) * (X - RHO_S), P, runs)


def test_monte_carlo_model_based():
    # Proposition 5.1 is for n_p -> inf: many short periods (the bias ~ sigma^2/n_p is then small)
    nbits, n_p, sigma, runs = 5, 64, 0.05, 400
    r, Np, exps = _noisy(nbits, n_p, sigma, runs, SEED + 3)
    X = np.array([_ls(model_based_problem(e, M_S, K_S)[0]) for e in exps])
    P = acc.p_m(G_S, M_S, K_S, sigma2=sigma ** 2, excitation=r[:Np])
    _mc_check(np.sqrt(r.size) * (X - RHO_S), P, runs)


def test_monte_carlo_eiv_second_order_term():
    # The noise-times-noise term of the EIV estimate, T2 = sum_{j != k} sum_t phi~_k(t) w_j(t) with
    # w_j = rho_0^T phi~_j, has covariance n_p (n_p - 1) Np sigma^2 (C_3 + C_4) (C_3 alone in T (5.24)).
    Np, n_p, sigma, runs = 31, 3, 1.0, 3000
    t = acc.spectral_terms(G_S, M_S, K_S, sigma2=sigma ** 2, excitation=signals.prbs(5))
    mn, md = qcoeffs(M_S)
    on, od = one_minus(mn, md)
    w = 2 * np.pi * np.arange(Np) / Np
    Bv = K_S.freqresp_times(w, polymul(on, on), polymul(od, od))
    E = np.random.default_rng(SEED + 4).standard_normal((runs, n_p, Np)) * sigma
    phi = np.real(np.fft.ifft(Bv[None, None] * np.fft.fft(E, axis=-1)[:, :, None, :], axis=-1))  # per-period
    wj = np.einsum("i,rjit->rjt", RHO_S, phi)
    T2 = sum(np.einsum("rit,rt->ri", phi[:, k], wj[:, j]) for j in range(n_p) for k in range(n_p) if k != j)
    T2 = T2 / np.sqrt(n_p * (n_p - 1) * Np * sigma ** 2)
    prods = np.einsum("ri,rj->rij", T2, T2)
    C, se = prods.mean(axis=0), prods.std(axis=0, ddof=1) / np.sqrt(runs)
    exact = t.C3_lines + t.C4_lines
    assert np.all(np.abs(C - exact) < 4 * se), (C, exact, se)
    assert np.any(np.abs(C - t.C3_lines) > 10 * se)              # T's (5.24) misses C_4


# --- bad input -------------------------------------------------------------------------------------

def test_bad_inputs():
    with pytest.raises(InputError, match="Case C2"):
        acc.p_p(G_FT, benchmarks.flexible_reference(0.606), K_FT)
    with pytest.raises(InputError, match="unstable"):
        acc.p_m(ddmrc.qtf([0, 1], [1, -1.2], 1), M_S, K_S)
    with pytest.raises(InputError, match="`sigma2`"):
        acc.p_m(G_S, M_S, K_S, sigma2=0.0)
    with pytest.raises(InputError, match="`n_p`"):
        acc.p_eiv(G_S, M_S, K_S, n_p=1)
    with pytest.raises(InputError, match="`form`"):
        acc.p_eiv(G_S, M_S, K_S, n_p=3, form="T")
    with pytest.raises(InputError, match="lags"):
        acc.p_c(G_FT, M1, K_FT, l1=2)
    with pytest.raises(InputError, match=r"\(Np - 1\)/2"):
        acc.p_c(G_S, M_S, K_S, l1=20, excitation=signals.prbs(5))
    with pytest.raises(InputError, match="`instruments`"):
        acc.p_c(G_S, M_S, K_S, l1=5, instruments="both")
    with pytest.raises(InputError, match="`L`"):
        acc.p_c(G_S, M_S, K_S, l1=5, L="F(1-M)")
    with pytest.raises(InputError, match="`l1`"):
        acc.p_c(G_S, M_S, K_S, l1=-1)
    with pytest.raises(InputError, match="`excitation`"):
        acc.p_m(G_S, M_S, K_S, excitation=np.ones((3, 3)))
    with pytest.raises(InputError, match="zero"):
        acc.p_m(G_S, ddmrc.qtf([0, 0.5], [1], 1), K_S)            # integrator without a zero of 1 - M at 1
    with pytest.raises(InputError, match="`Hv`"):
        acc.p_m(G_S, M_S, K_S, Hv=ddmrc.qtf([1, -2], [1], 1))     # unstable inverse
    with pytest.raises(InputTypeError, match="`structure`"):
        acc.p_m(G_S, M_S, "integral")
    with pytest.raises(InputError, match="`n_grid`"):
        acc.p_m(G_S, M_S, K_S, n_grid=10)
    with pytest.raises(InputTypeError, match="`terms`"):
        acc.p_m(terms={})
    with pytest.raises(InputError, match="singular"):
        acc.p_m(G_FT, M1, K_FT, excitation=signals.multisine(15, lines=[1], periods=1))

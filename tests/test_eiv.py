"""Tests of ddmrc.errors_in_variables (ddmrc.eiv): the periodic errors-in-variables estimate of T §5.1.5, (5.18)-(5.23).

What EIV must do, checked here:

* Case C1 (the ideal controller in the structure, T (5.33)): noise-free periodic data give ``K*``
  exactly, for both ways of filtering the regressors, on T's flexible transmission example;
* the fast computation (per-period sums, an FFT over the period index) equals the definition
  (5.19)-(5.23) written out with the stacked instruments, on noisy data;
* Case C2 (``M_2`` of T §5.2.2): the noise-free estimate is the minimiser of ``J`` weighted by the
  excitation spectrum (5.31)-(5.32), close to the optimum ``rho_0`` of (2.9); with noise, EIV and CbT
  (``L = 1 - M``, ``l1 = 25``) approach ``rho_0`` as the number of periods grows;
* a property: random small FIR ideal controllers are recovered from noise-free data;
* stability constraints compose with EIV; bad input raises errors that name the argument.
"""

import numpy as np
import pytest
from helpers import coefficient_vectors, stable_plants
from hypothesis import assume, given
from hypothesis import strategies as st

import ddmrc
from ddmrc import Experiment, InputError, InputTypeError, plants, signals, structures, systems
from ddmrc import accuracy as acc
from ddmrc.correlation import correlation_problem
from ddmrc.errors_in_variables import eiv, eiv_problem
from ddmrc.plants import benchmarks
from ddmrc.systems import one_minus, polymul, polyval_q, qcoeffs

G_FT = benchmarks.flexible_transmission_nmp()
K_FT = structures.integral(5)
RHO_C1 = np.array([0.2045, -0.2715, 0.2931, -0.2396, 0.1643, 0.0084])     # T §5.2.2
M1, _ = systems.closed_loop(G_FT, K_FT.controller(RHO_C1))                  # T (5.33)
M2 = benchmarks.flexible_reference(0.606)                                   # T §5.2.2, Case C2

# a small Case C1 example: G = 0.3 q^-1/(1 - 0.7 q^-1), K* = (0.8 - 0.5 q^-1)/(1 - q^-1)
G_S = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
K_S = structures.integral(1)
RHO_S = np.array([0.8, -0.5])
M_S, _ = systems.closed_loop(G_S, K_S.controller(RHO_S))


def _ls(problem):
    return np.linalg.lstsq(problem.A, problem.b, rcond=None)[0]


def _data(G, nbits, periods):
    return plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(nbits, periods), period=2 ** nbits - 1)


# --- Case C1: exact recovery -----------------------------------------------------------------------

@pytest.mark.parametrize("nbits, periods", [(6, 2), (6, 4), (7, 2), (7, 3)])
@pytest.mark.parametrize("filtering", ["period", "record"])
def test_recovers_ideal_controller_flexible_transmission(nbits, periods, filtering):
    res = eiv(_data(G_FT, nbits, periods), M1, K_FT, filtering=filtering)
    np.testing.assert_allclose(res.rho, RHO_C1, atol=1e-9)
    assert res.criterion < 1e-20
    assert res.method == "EIV periodic" and res.status == "optimal" and res.active is None
    assert res.info["filtering"] == filtering and res.info["n_periods"] == periods
    # every block of R is R_0 (5.29) on noise-free data
    R0 = res.info["R0_hat"]
    A = res.info["problem"].A.reshape(periods - 1, 6, 6)
    np.testing.assert_allclose(A, np.broadcast_to(R0, A.shape), atol=1e-12 * np.abs(R0).max())


# --- the fast computation against the definition (5.19)-(5.23) ----------------------------------

def _cyclic(x, num, den, structure=None):
    n = x.size
    w = 2 * np.pi * np.arange(n) / n
    if structure is None:
        return np.real(np.fft.ifft(polyval_q(num, w) / polyval_q(den, w) * np.fft.fft(x)))
    return np.real(np.fft.ifft(structure.freqresp_times(w, num, den) * np.fft.fft(x), axis=1))


@pytest.mark.parametrize("filtering", ["period", "record"])
@pytest.mark.parametrize("n_p", [2, 3, 5])
def test_blocks_equal_stacked_instruments(filtering, n_p, rng):
    Np = 31
    exp0 = _data(G_S, 5, n_p)
    exp = Experiment(exp0.r, exp0.y + 0.3 * rng.standard_normal(exp0.N), period=Np)
    mn, md = qcoeffs(M_S)
    on, od = one_minus(mn, md)
    f2 = (polymul(on, on), polymul(od, od))
    if filtering == "period":
        phis = [_cyclic(exp.y[j * Np:(j + 1) * Np], *f2, K_S) for j in range(n_p)]
    else:
        whole = _cyclic(exp.y, *f2, K_S)
        phis = [whole[:, j * Np:(j + 1) * Np] for j in range(n_p)]
    s = _cyclic(exp.r[:Np], polymul(on, mn), polymul(od, md))
    R = np.zeros(((n_p - 1) * 2, 2))
    r = np.zeros((n_p - 1) * 2)
    for j in range(n_p):
        zeta = np.vstack([phis[(j + m) % n_p] for m in range(1, n_p)])     # (5.19)
        R += zeta @ phis[j].T / exp.N                                       # (5.23)
        r += zeta @ s / exp.N
    prob, _ = eiv_problem(exp, M_S, K_S, filtering=filtering)
    np.testing.assert_allclose(prob.A, R, atol=1e-13)
    np.testing.assert_allclose(prob.b, r, atol=1e-13)
    res = eiv(exp, M_S, K_S, filtering=filtering)
    np.testing.assert_allclose(res.rho, np.linalg.solve(R.T @ R, R.T @ r), rtol=1e-9)     # (5.22)


# --- Case C2 -----------------------------------------------------------------------------------------

def _hessian_J(G, M, structure):
    """J(rho) = J(rho_0) + (rho - rho_0)^T H (rho - rho_0): the exact Hessian of (2.6)."""
    return acc.spectral_terms(G, M, structure, c1_tol=np.inf).R0


def test_case_c2_noise_free_limit():
    rho0 = acc.optimal_rho(G_FT, M2, K_FT)
    J0 = ddmrc.evaluation.criterion_J(G_FT, M2, K_FT.controller(rho0))
    for nbits in (6, 7):
        exp = _data(G_FT, nbits, 2)
        res = eiv(exp, M2, K_FT)
        # (5.32): the minimiser of the J integrand weighted by Phi_r at the DFT lines
        np.testing.assert_allclose(res.rho, acc.optimal_rho(G_FT, M2, K_FT, excitation=exp.r[:exp.period]),
                                   atol=1e-9)
    # with Np = 127 the line sum is close to the integral (2.6): J within 1e-3 of the optimum
    J = ddmrc.evaluation.criterion_J(G_FT, M2, res.controller)
    assert 0 <= J / J0 - 1 < 1e-3


def test_case_c2_convergence_with_periods():
    # T §5.2.2, Case C2 at SNR 10: EIV and CbT (L = 1 - M, F = None, l1 = 25) tend to rho_0 as n_p grows
    rho0 = acc.optimal_rho(G_FT, M2, K_FT)
    H = _hessian_J(G_FT, M2, K_FT)
    J0 = ddmrc.evaluation.criterion_J(G_FT, M2, K_FT.controller(rho0))
    pl = plants.LinearPlant(G_FT)
    n_ps = (4, 16, 64, 256)
    excess = {"eiv": [], "cbt": []}
    seeds = np.random.SeedSequence(2010).spawn(8)
    for n_p in n_ps:
        r = signals.prbs(7, n_p)
        ex = {"eiv": [], "cbt": []}
        for s in seeds:
            exp = plants.open_loop_experiment(pl, r, period=127, snr=10, seed=s)
            for name, rho in (("eiv", _ls(eiv_problem(exp, M2, K_FT)[0])),
                              ("cbt", _ls(correlation_problem(exp, M2, K_FT, l1=25, L="1-M", F=None)[0]))):
                d = rho - rho0
                ex[name].append(d @ H @ d / J0)                  # relative excess of J over J(rho_0)
        for name in ex:
            excess[name].append(np.mean(ex[name]))
    for name, e in excess.items():
        # the mean excess falls about as 1/n_p (a factor 64 from 4 to 256 periods; ask for 20)
        assert np.all(np.diff(e) < 0), (name, e)
        assert e[-1] < e[0] / 20, (name, e)
        assert e[-1] < 0.05, (name, e)


# --- property: random ideal controllers ----------------------------------------------------------

@given(G=stable_plants(), k=coefficient_vectors(1, 3, low=0.05, high=0.6), filtering=st.sampled_from(["period",
                                                                                                      "record"]))
def test_property_recovers_random_fir_controller(G, k, filtering):
    K = structures.fir(k.size - 1)
    M, _ = systems.closed_loop(G, K.controller(k))
    assume(systems.is_stable(M, margin=0.05))
    exp = _data(G, 5, 2)
    res = eiv(exp, M, K, filtering=filtering)
    np.testing.assert_allclose(res.rho, k, atol=1e-7 * max(1.0, np.abs(k).max()))


# --- stability constraints -------------------------------------------------------------------------

def test_stability_constraint_composes():
    exp = plants.open_loop_experiment(plants.LinearPlant(G_FT), signals.prbs(6, 4), period=63, snr=10, seed=3)
    free = eiv(exp, M2, K_FT)
    bound = 0.9 * free.delta_hat
    con = eiv(exp, M2, K_FT, delta_N=bound)
    assert con.delta_hat <= bound * (1 + 1e-5)
    assert con.constraint_active and con.status.startswith("optimal")
    assert con.criterion >= free.criterion


# --- bad input -------------------------------------------------------------------------------------

def test_bad_inputs():
    exp = _data(G_S, 5, 3)
    with pytest.raises(InputError, match="not periodic"):
        eiv(Experiment(exp.r, exp.y), M_S, K_S)
    with pytest.raises(InputError, match="n_p >= 2"):
        eiv(_data(G_S, 5, 1), M_S, K_S)
    with pytest.raises(InputError, match="closed-loop"):
        eiv(Experiment(exp.r, exp.y, u1=0 * exp.r, period=31), M_S, K_S)
    with pytest.raises(InputTypeError, match="`experiment`"):
        eiv((exp.r, exp.y), M_S, K_S)
    with pytest.raises(InputTypeError, match="`structure`"):
        eiv(exp, M_S, "integral")
    with pytest.raises(InputError, match="`filtering`"):
        eiv(exp, M_S, K_S, filtering="rest")
    # an integrator needs a zero of 1 - M at 1: M with static gain 0.5 has none
    with pytest.raises(InputError, match="zero"):
        eiv(exp, ddmrc.qtf([0, 0.5], [1], 1), K_S)
    with pytest.raises(InputError, match="Np >= n_rho"):
        eiv(_data(G_S, 2, 3), M_S, structures.fir(4))
    with pytest.raises(InputError, match="delta_N"):
        eiv(exp, M_S, K_S, delta_N=1.5)
    with pytest.raises(InputError, match="`M`"):
        eiv(exp, ddmrc.qtf([0, 1], [1, -1.5], 1), K_S)              # unstable reference model

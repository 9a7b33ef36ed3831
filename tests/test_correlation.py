"""Tests of ddmrc.correlation: correlation-based tuning (CbT), T §2.4 and §3.2-3.4.

The property tests check CbT against what the thesis proves it computes: with noise-free periodic
data it recovers an ideal controller that lies in the structure; with the exact filter and all
``Np`` lags it minimises the frequency-domain criterion (2.6) sampled on the DFT grid; the DFT
cones (3.16) and the circulant LMI (3.26) give the same constrained controller; and the open- and
closed-loop schemes give the same controller on a stable plant.
"""

import control
import cvxpy as cp
import numpy as np
import pytest
from helpers import coefficient_vectors, stable_plants, tf_response
from hypothesis import assume, given
from hypothesis import strategies as st

import ddmrc
from ddmrc import (
    Experiment,
    InfeasibleError,
    InputError,
    InputTypeError,
    SolverError,
    plants,
    signals,
    structures,
)
from ddmrc.plants import benchmarks

DELAY_G = benchmarks.delay_plant()
DELAY_M = benchmarks.delay_reference()                # 0.95 + 0.05 q^-1


def _max_pole(sys):
    p = control.poles(sys)
    return float(np.abs(p).max()) if p.size else 0.0


def _periodic_ol(G, nbits, periods=2, **kw):
    Np = 2 ** nbits - 1
    return plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(nbits, periods), period=Np, **kw)


@pytest.fixture(scope="module")
def delay_exp():
    return _periodic_ol(DELAY_G, 6, 4)                 # T §3.6.1: PRBS 63 x 4 periods, noise free


@pytest.fixture(scope="module")
def ft_exp():
    return _periodic_ol(benchmarks.flexible_transmission(), 5, 3)


# --- the delay example of T §3.6.1 ------------------------------------------------------------

def test_delay_example_unconstrained_is_model_reference_optimum(delay_exp):
    res = ddmrc.cbt(delay_exp, DELAY_M, structures.fir(0), l1=31)
    alpha = 0.05
    # J(rho) (2.6) is minimised by (4 alpha - 1)/(6 alpha) = -2.667; the error is a polynomial of
    # degree 3 < Np, so its DFT-grid sum is the integral and CbT finds the optimum exactly
    assert np.isclose(res.rho[0], (4 * alpha - 1) / (6 * alpha), rtol=1e-10)
    assert res.status == "optimal" and res.active is None and res.delta_N is None
    assert not ddmrc.systems.is_stabilizing(DELAY_G, res.controller)
    # the same with L = 1 - M (the PRBS spectrum taken as 1), as T does
    res2 = ddmrc.cbt(delay_exp, DELAY_M, structures.fir(0), l1=31, L="1-M")
    assert np.isclose(res2.rho[0], -2.67, atol=0.01)


def test_delay_example_constrained_is_infeasible(delay_exp):
    # delta = ||M - K(1 - M)G||_inf = 1 for every stabilising K: no controller meets delta_N = 0.999
    with pytest.raises(InfeasibleError, match=r"reconsider the reference model"):
        ddmrc.cbt(delay_exp, DELAY_M, structures.fir(0), l1=31, delta_N=0.999)
    with pytest.raises(InfeasibleError):
        ddmrc.cbt(delay_exp, DELAY_M, structures.fir(0), l1=31, delta_N=0.999, method="direct")


def test_delay_example_with_altered_Ms_stabilises():
    exp = _periodic_ol(DELAY_G, 6, 4, snr=10.0, seed=1)
    Ms = benchmarks.delay_reference(c=0.95)
    free = ddmrc.cbt(exp, DELAY_M, structures.fir(0), l1=31)
    con = ddmrc.cbt(exp, DELAY_M, structures.fir(0), l1=31, delta_N=0.999, Ms=Ms)
    assert free.rho[0] < -1.5                                # T: -2.34, destabilising
    assert abs(con.rho[0]) < 1 and ddmrc.systems.is_stabilizing(DELAY_G, con.controller)   # T: -0.33
    assert con.constraint_active and con.delta_hat <= 0.999 * (1 + 1e-5)
    assert con.criterion >= free.criterion


# --- result fields ----------------------------------------------------------------------------

def test_result_fields(ft_exp):
    M = benchmarks.flexible_reference()
    s = structures.fir(3)
    res = ddmrc.cbt(ft_exp, M, s, l1=10)
    assert res.rho.shape == (4,)
    np.testing.assert_allclose(tf_response(res.controller, [0.3, 1.0]),
                               tf_response(s.controller(res.rho), [0.3, 1.0]))
    assert res.controller.dt == ft_exp.Ts
    np.testing.assert_array_equal(res.info["lags"], np.arange(-10, 11))
    prob = res.info["problem"]
    assert prob.A.shape == (21, 4)
    assert np.isclose(res.criterion, prob.criterion(res.rho))
    # delta_hat is reported for unconstrained designs too, with Ms = M for open-loop data
    con = ddmrc.stability.periodic_constraint(ft_exp, s, Ms=M)
    assert np.isclose(res.delta_hat, con.delta_hat(res.rho))
    np.testing.assert_allclose(res.frequencies, con.w)
    assert set(res.timings) == {"reduce", "solve", "total"}
    assert "open loop" in res.method and "periodic" in res.method
    causal = ddmrc.cbt(ft_exp, M, s, l1=10, instruments="causal")
    np.testing.assert_array_equal(causal.info["lags"], np.arange(0, 11))


# --- property: the ideal controller is recovered ----------------------------------------------

@given(G=stable_plants(), k=coefficient_vectors(1, 3, low=0.05, high=0.6), nbits=st.sampled_from([5, 6]),
       instruments=st.sampled_from(["two-sided", "causal"]))
def test_ideal_fir_controller_is_recovered(G, k, nbits, instruments):
    s = structures.fir(k.size - 1)
    M = control.feedback(s.controller(k) * G, 1)          # M = K* G / (1 + K* G)
    assume(_max_pole(M) < 0.95)
    exp = _periodic_ol(G, nbits)
    res = ddmrc.cbt(exp, M, s, l1=(exp.period - 1) // 2, instruments=instruments)
    np.testing.assert_allclose(res.rho, k, atol=1e-8)
    assert res.criterion < 1e-16


@given(G=stable_plants(), k=coefficient_vectors(1, 2, low=0.02, high=0.4))
def test_ideal_integral_controller_is_recovered(G, k):
    s = structures.integral(k.size - 1)
    M = control.feedback(s.controller(k) * G, 1)          # unit static gain: 1 - M has a zero at 1
    assume(_max_pole(M) < 0.95)
    exp = _periodic_ol(G, 6)
    res = ddmrc.cbt(exp, M, s, l1=31)
    np.testing.assert_allclose(res.rho, k, atol=1e-8)


def test_ideal_controller_recovered_from_non_periodic_data(rng):
    G = ddmrc.qtf([0, 0.6, 0.2], [1, -0.7, 0.12], 1)
    k = np.array([0.4, -0.1, 0.05])
    s = structures.fir(2)
    M = control.feedback(s.controller(k) * G, 1)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), rng.standard_normal(1000))
    for L in ("1-M", "exact"):
        res = ddmrc.cbt(exp, M, s, l1=8, L=L)
        np.testing.assert_allclose(res.rho, k, atol=1e-8)
    assert "periodic" not in res.method


# --- property: CbT minimises J on the DFT grid ------------------------------------------------

@st.composite
def reference_models(draw):
    """Stable reference model q^-d (1 - a) / (1 - a q^-1)  (unit static gain) or a second-order one."""
    d = draw(st.integers(1, 3))
    a = draw(st.floats(0.2, 0.85))
    if draw(st.booleans()):
        return ddmrc.qtf(np.r_[np.zeros(d), 1 - a], [1, -a], 1)
    return ddmrc.qtf(np.r_[np.zeros(d), (1 - a) ** 2], np.convolve([1, -a], [1, -a]), 1)


def _dft_grid_ls(G_k, M_k, B_k, F_k):
    """LS minimiser of sum_k |F_k (1 - M_k) (M_k - K_k (1 - M_k) G_k)|^2, K_k = rho @ B_k."""
    oneM = 1 - M_k
    A = (F_k * oneM * oneM * G_k)[None, :] * B_k          # n_params x Np
    b = F_k * oneM * M_k
    Ar = np.vstack([A.real.T, A.imag.T])
    br = np.r_[b.real, b.imag]
    return np.linalg.lstsq(Ar, br, rcond=None)[0]


@given(G=stable_plants(), M=reference_models(), which=st.sampled_from(["fir2", "fir4", "laguerre3"]),
       nbits=st.sampled_from([4, 5]), noisy=st.booleans(), weighted=st.booleans(),
       seed=st.integers(0, 2**32 - 1))
def test_unconstrained_cbt_is_dft_grid_minimiser_of_J(G, M, which, nbits, noisy, weighted, seed):
    s = {"fir2": structures.fir(2), "fir4": structures.fir(4),
         "laguerre3": structures.laguerre(3, 0.5)}[which]
    F = ddmrc.qtf([1.0, 0.5], [1.0, -0.3], 1) if weighted else None
    exp = _periodic_ol(G, nbits, 3, noise_std=0.1 if noisy else 0.0, seed=seed)
    Np = exp.period
    res = ddmrc.cbt(exp, M, s, l1=(Np - 1) // 2, L="exact", F=F)
    w = 2 * np.pi * np.arange(Np) / Np
    # G on the grid: the true plant for noise-free data, the data's ETFE Y_k / R_k otherwise
    G_k = exp.dft["Y"] / exp.dft["R"] if noisy else tf_response(G, w)
    B_k = np.array([tf_response(s.basis(i), w) for i in range(s.n_params)])
    F_k = np.ones(Np) if F is None else tf_response(F, w)
    ref = _dft_grid_ls(G_k, tf_response(M, w), B_k, F_k)
    np.testing.assert_allclose(res.rho, ref, rtol=1e-7, atol=1e-9 * (1 + np.abs(ref).max()))


# --- property: DFT cones (3.16) and circulant LMI (3.26) agree --------------------------------

# The LMI covers every line, DC included, and Delta(1) = M(1) for any K when M(1) = 1 (the zero of
# 1 - M kills the K term, T §3.6.1): the LMI would then be infeasible for every delta_N < 1.  These
# tests therefore use a reference model with M(1) = 0.8.
LMI_G = ddmrc.qtf([0, 0.8, 0.3], [1, -0.5], 1)
LMI_M = ddmrc.qtf([0, 0.4], [1, -0.5], 1)


def _forms(exp, order, dN):
    Np = exp.period
    every_line = 2 * np.pi * np.arange((Np - 1) // 2 + 1) / Np     # the LMI covers all Np lines
    kw = dict(l1=(Np - 1) // 2, delta_N=dN, frequencies=every_line)
    s = structures.fir(order)
    try:
        dft = ddmrc.cbt(exp, LMI_M, s, form="dft", **kw)
    except InfeasibleError:
        with pytest.raises(InfeasibleError):
            ddmrc.cbt(exp, LMI_M, s, form="lmi", **kw)
        return None, None
    lmi = ddmrc.cbt(exp, LMI_M, s, form="lmi", **kw)
    np.testing.assert_allclose(lmi.rho, dft.rho, rtol=1e-5, atol=1e-6)
    assert lmi.info["form"] == "lmi"
    assert lmi.delta_hat <= dN * (1 + 1e-5)
    return dft, lmi


@given(order=st.sampled_from([0, 1]), dN=st.floats(0.5, 0.95), seed=st.integers(0, 2**32 - 1))
def test_dft_and_lmi_forms_agree(order, dN, seed):
    # Np = 15 here; one Np = 31 case below (the 62 x 62 LMI takes seconds with Clarabel)
    _forms(_periodic_ol(LMI_G, 4, 2, snr=5.0, seed=seed), order, dN)


def test_dft_and_lmi_forms_agree_with_active_constraints():
    # guards the property above against only ever testing inactive constraints
    for nbits, order, seed in [(4, 0, 2), (4, 1, 1), (5, 0, 1)]:
        dft, lmi = _forms(_periodic_ol(LMI_G, nbits, 2, snr=5.0, seed=seed), order, 0.6)
        assert dft is not None and dft.constraint_active
        np.testing.assert_array_equal(lmi.active, dft.active)


# --- property: open- and closed-loop schemes agree without noise ------------------------------

@given(G=stable_plants(), M=reference_models(), ks=st.floats(-0.4, 0.4), integral=st.booleans(),
       which=st.sampled_from(["fir2", "laguerre3"]))
def test_open_and_closed_loop_schemes_agree(G, M, ks, integral, which):
    Ks = ddmrc.qtf([ks], [1.0, -1.0] if integral else [1.0], 1)
    assume(abs(ks) > 0.02 and ddmrc.systems.is_stabilizing(G, Ks))
    assume(_max_pole(control.feedback(Ks * G, 1)) < 0.95)
    s = {"fir2": structures.fir(2), "laguerre3": structures.laguerre(3, 0.5)}[which]
    r = signals.prbs(5, 2)
    ol = plants.open_loop_experiment(plants.LinearPlant(G), r, period=31)
    cl = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, r, period=31)
    a = ddmrc.cbt(ol, M, s, l1=15, L="exact")
    b = ddmrc.cbt(cl, M, s, l1=15, L="exact")
    assert "closed loop" in b.method
    np.testing.assert_allclose(b.rho, a.rho, rtol=1e-7, atol=1e-9 * (1 + np.abs(a.rho).max()))


def test_closed_loop_constrained_design_stabilises():
    # unstable plant, closed-loop data with a stabilising K_s; the constraint (3.19) keeps K near K_s
    G = ddmrc.qtf([0, 0.5], [1, -1.1], 1)
    Ks = ddmrc.qtf([0.6], [1.0], 1)
    M = ddmrc.qtf([0, 0.0, 0.4], [1, -0.6], 1)
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, signals.prbs(6, 4), period=63, snr=20,
                                        seed=3)
    res = ddmrc.cbt(exp, M, structures.fir(1), l1=31, delta_N=0.9, scheme="closed-loop")
    assert res.delta_hat <= 0.9 * (1 + 1e-5)
    assert ddmrc.systems.is_stabilizing(G, res.controller)
    d, _ = ddmrc.evaluation.delta(ddmrc.systems.closed_loop(G, Ks)[0], G, res.controller)
    assert d < 1


# --- options ----------------------------------------------------------------------------------

def test_user_filter_L_equals_named_filter(ft_exp):
    M = benchmarks.flexible_reference()
    s = structures.fir(3)
    L = 1 - M
    a = ddmrc.cbt(ft_exp, M, s, l1=10, L="1-M")
    b = ddmrc.cbt(ft_exp, M, s, l1=10, L=L)
    np.testing.assert_allclose(b.rho, a.rho, rtol=1e-9)
    assert b.info["L"] == "user"


def test_weighting_filter_F_changes_the_design(ft_exp):
    M = benchmarks.flexible_reference()
    s = structures.fir(3)
    a = ddmrc.cbt(ft_exp, M, s, l1=10)
    b = ddmrc.cbt(ft_exp, M, s, l1=10, F=ddmrc.qtf([1.0], [1.0, -0.9], 1))
    assert not np.allclose(a.rho, b.rho, rtol=1e-3)


def test_constrained_non_periodic_design(rng):
    G = benchmarks.flexible_transmission()
    M = benchmarks.flexible_reference()
    exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(8, 4), snr=10, seed=2)
    free = ddmrc.cbt(exp, M, structures.fir(5), l1=20, l2=30)
    assert free.delta_hat < 1
    dN = 0.95 * free.delta_hat
    res = ddmrc.cbt(exp, M, structures.fir(5), l1=20, delta_N=dN, l2=30)
    assert res.constraint_active and res.delta_hat <= dN * (1 + 1e-5)
    # DC is left out by default: Delta(1) = M(1) = 1 for every FIR controller (T §3.6.1)
    np.testing.assert_allclose(res.frequencies, 2 * np.pi * np.arange(1, 31) / 61)


# --- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(l1=16), InputError, r"`l1` = 16 exceeds \(Np - 1\)/2 = 15"),
    (dict(l1=-1), InputError, r"`l1`"),
    (dict(l1=2.5), InputError, r"`l1`"),
    (dict(l1=1, structure=structures.fir(5)), InputError,
     r"`l1` = 1 gives 3 correlation lags for 6 parameters.*l1 >= 3"),
    (dict(l1=3, instruments="causal", structure=structures.fir(5)), InputError, r"`l1` = 3 gives 4.*l1 >= 5"),
    (dict(instruments="one-sided"), InputError, r"`instruments`"),
    (dict(L="ideal"), InputError, r"`L`"),
    (dict(form="toeplitz"), InputError, r"`form`"),
    (dict(delta_N=1.0), InputError, r"`delta_N` must lie in \(0, 1\)"),
    (dict(delta_N=0.0), InputError, r"`delta_N`"),
    (dict(delta_N=-0.3), InputError, r"`delta_N`"),
    (dict(delta_N=np.nan), InputError, r"`delta_N`"),
    (dict(delta_N=0.9, method="interior"), InputError, r"`method`"),
    (dict(scheme="closed-loop"), InputError, r"closed-loop scheme.*`u1`.*`u2`"),
    (dict(scheme="open"), InputError, r"`scheme`"),
    (dict(M=ddmrc.qtf([0, 1], [1, -1.2], 1)), InputError, r"`M` is not stable"),
    (dict(M=control.tf([1, 0, 0], [1, 0.5], 1)), InputError, r"`M` is not proper"),
    (dict(M=ddmrc.qtf([0, 0.5], [1, -0.5], 0.1)), InputError, r"`M` has dt=0.1 but the data have Ts=1"),
    (dict(M=control.tf([1], [1, 1])), InputError, r"`M` is continuous-time"),
    (dict(M="M"), InputTypeError, r"`M` must be a discrete control.TransferFunction"),
    (dict(Ms=ddmrc.qtf([0, 1], [1, -1.2], 1), delta_N=0.9), InputError, r"`Ms` is not stable"),
    (dict(F=ddmrc.qtf([1], [1], 0.5)), InputError, r"`F` has dt=0.5 but Ts=1.0 is needed"),
    (dict(L=ddmrc.qtf([1], [1], 0.5)), InputError, r"`L` has dt=0.5"),
    (dict(structure=structures.integral(1), M=ddmrc.qtf([0, 0.4], [1, -0.5], 1)), InputError,
     r"1 integrator.*1 - M has only 0 zero.*unit static gain"),
    (dict(structure="fir"), InputTypeError, r"`structure`"),
    (dict(frequencies=[0.1], delta_N=0.9), InputError, r"`frequencies`"),
    (dict(frequencies=[], delta_N=0.9), InputError, r"`frequencies` is empty"),
    (dict(l1=None), InputTypeError, r"`l1` must be a non-negative integer.*no default.*at least 2 for 4 parameters"),
    (dict(l1="10"), InputTypeError, r"`l1`"),
    (dict(l1=np.inf), InputError, r"`l1`"),
    (dict(M=1.0), InputError, r"`M` = 1: 1 - M is identically zero"),
    (dict(Ms=ddmrc.qtf([1], [1], 1), delta_N=0.9), InputError, r"`Ms` = 1"),
    (dict(F=ddmrc.qtf([1], [1, -1.0], 1)), InputError, r"`F` is not stable \(poles \[1\.0\]"),
    (dict(L=ddmrc.qtf([1], [1, 0.5, 1.2], 1)), InputError, r"`L` is not stable"),
])
def test_bad_input(ft_exp, kwargs, exc, match):
    kw = dict(M=benchmarks.flexible_reference(), structure=structures.fir(3), l1=10)
    kw.update(kwargs)
    M, s = kw.pop("M"), kw.pop("structure")
    with pytest.raises(exc, match=match):
        ddmrc.cbt(ft_exp, M, s, **kw)


def test_lmi_form_needs_periodic_data(rng):
    G = benchmarks.flexible_transmission()
    exp = plants.open_loop_experiment(plants.LinearPlant(G), rng.standard_normal(300))
    with pytest.raises(InputError, match=r"`form`='lmi'.*these are non-periodic"):
        ddmrc.cbt(exp, benchmarks.flexible_reference(), structures.fir(1), l1=7, delta_N=0.9, form="lmi")
    ddmrc.cbt(exp, benchmarks.flexible_reference(), structures.fir(1), l1=7, form="lmi")   # unconstrained: no LMI


def test_unstable_filter_non_periodic(rng):
    G = benchmarks.flexible_transmission()
    exp = plants.open_loop_experiment(plants.LinearPlant(G), rng.standard_normal(300))
    with pytest.raises(InputError, match=r"`F` is not stable"):
        ddmrc.cbt(exp, benchmarks.flexible_reference(), structures.fir(1), l1=7, F=ddmrc.qtf([1], [1, -1.5], 1))


def test_solver_options_reach_the_dft_form(ft_exp, monkeypatch):
    seen = {}
    real = cp.Problem.solve

    def spy(self, *args, **kwargs):
        seen.update(kwargs)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(cp.Problem, "solve", spy)
    M = benchmarks.flexible_reference()
    free = ddmrc.cbt(ft_exp, M, structures.fir(3), l1=10)
    try:
        ddmrc.cbt(ft_exp, M, structures.fir(3), l1=10, delta_N=0.99 * free.delta_hat, solver="SCS",
                  solver_options={"eps_abs": 1e-8, "eps_rel": 1e-8})
    except InfeasibleError:
        pass
    assert seen.get("solver") == "SCS" and seen.get("eps_abs") == 1e-8


def test_bad_experiment():
    with pytest.raises(InputTypeError, match="`experiment`"):
        ddmrc.cbt((np.ones(3), np.ones(3)), DELAY_M, structures.fir(0), l1=1)


def test_open_loop_scheme_on_closed_loop_data():
    G = benchmarks.flexible_transmission()
    cl = plants.closed_loop_experiment(plants.LinearPlant(G), ddmrc.qtf([0.1], [1], 1), signals.prbs(5, 2),
                                       period=31)
    with pytest.raises(InputError, match="scheme='open-loop'.*u1/u2"):
        ddmrc.cbt(cl, benchmarks.flexible_reference(), structures.fir(2), l1=10, scheme="open-loop")


def test_multisine_on_some_lines_with_exact_filter():
    G = benchmarks.flexible_transmission()
    ms = signals.multisine(31, lines=[1, 2, 3, 4, 5], periods=2)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), ms, period=31)
    with pytest.raises(InputError, match=r"Phi_r vanishes at the lines k = \[6, 7,.*L='1-M'"):
        ddmrc.cbt(exp, benchmarks.flexible_reference(), structures.fir(2), l1=10, L="exact")
    # the suggested fix works
    ddmrc.cbt(exp, benchmarks.flexible_reference(), structures.fir(2), l1=10, L="1-M")


def test_too_few_lags_for_non_periodic_data(rng):
    r = rng.standard_normal(40)
    exp = Experiment(r, np.roll(r, 1))
    with pytest.raises(InputError, match=r"`l1` = 20 is too large for N = 40"):
        ddmrc.cbt(exp, DELAY_M, structures.fir(0), l1=20)


def test_constant_excitation_rejected_before_tuning():
    with pytest.raises(InputError, match="`r` is constant"):
        Experiment(np.ones(63), np.ones(63), period=63)


@pytest.mark.parametrize("form", ["dft", "lmi"])
def test_solver_failure_becomes_SolverError(delay_exp, monkeypatch, form):
    def fail(self, *args, **kwargs):
        raise cp.error.SolverError("simulated solver crash")

    monkeypatch.setattr(cp.Problem, "solve", fail)
    Ms = benchmarks.delay_reference(c=0.95)
    with pytest.raises(SolverError, match="simulated solver crash"):
        ddmrc.cbt(delay_exp, DELAY_M, structures.fir(0), l1=31, delta_N=0.5, Ms=Ms, form=form)


def test_lmi_form_needs_open_loop_periodic_data():
    G = benchmarks.flexible_transmission()
    cl = plants.closed_loop_experiment(plants.LinearPlant(G), ddmrc.qtf([0.1], [1], 1), signals.prbs(4, 2),
                                       period=15)
    with pytest.raises(InputError, match="open-loop periodic"):
        ddmrc.cbt(cl, benchmarks.flexible_reference(), structures.fir(1), l1=7, delta_N=0.9, form="lmi")


def test_closed_loop_non_periodic_integral_structure(rng):
    # the closed-loop error (3.19) with an integral structure: K(rho) y keeps the integrator
    G = ddmrc.qtf([0, 0.5], [1, -0.6], 1)
    Ks = ddmrc.qtf([0.2], [1, -1], 1)
    M = ddmrc.qtf([0, 0.4], [1, -0.6], 1)                      # unit static gain
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, rng.standard_normal(4000))
    free = ddmrc.cbt(exp, M, structures.integral(0), l1=10, L="1-M")
    res = ddmrc.cbt(exp, M, structures.integral(0), l1=10, L="1-M", delta_N=0.5)
    assert np.all(res.frequencies > 0)
    assert res.delta_hat <= 0.5 * (1 + 1e-5)
    assert free.delta_hat > 0.5 and res.constraint_active
    assert ddmrc.systems.is_stabilizing(G, res.controller)


# --- the correlation function f(rho) (2.30) computed sample by sample -------------------------

def _direct_f(r, eps, lags, periodic):
    """f_tau = 1/N sum_t r(t - tau) eps(t), zeta(t) = [r(t - tau)]_tau (2.29)/(2.48), by explicit loops."""
    N = r.size
    out = []
    for tau in lags:
        acc = 0.0
        for t in range(N):
            s = t - tau
            if periodic:
                acc += r[s % N] * eps[t]
            elif 0 <= s < N:
                acc += r[s] * eps[t]
        out.append(acc / N)
    return np.array(out)


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("instruments", ["two-sided", "causal"])
@pytest.mark.parametrize("which", ["fir", "laguerre"])
@pytest.mark.parametrize("weighted", [False, True])
def test_correlation_problem_is_the_instrument_error_correlation(periodic, instruments, which, weighted, rng):
    from scipy.signal import lfilter
    G = ddmrc.qtf([0, 0.6, 0.2], [1, -0.5], 1)
    M = ddmrc.qtf([0, 0.3], [1, -0.6], 1)
    s = structures.fir(2, delay=1) if which == "fir" else structures.laguerre(3, 0.4)
    if periodic:
        exp = _periodic_ol(G, 5, 2, noise_std=0.2, seed=4)
    else:
        exp = plants.open_loop_experiment(plants.LinearPlant(G), rng.standard_normal(120), noise_std=0.2,
                                          seed=4)
    l1 = 4
    F = ddmrc.qtf([1.0, -0.4], [1.0, -0.8], 1) if weighted else None
    prob, lags, _ = ddmrc.correlation.correlation_problem(exp, M, s, l1=l1, instruments=instruments, L="1-M",
                                                          F=F)
    rho = rng.standard_normal(s.n_params)
    K = s.controller(rho)
    # eps_c = L [M r - K (1 - M) y]  (2.10) with L = F (1 - M)
    L = (1 - M) if F is None else F * (1 - M)
    if periodic:
        cyc = ddmrc.systems.lsim_periodic
        r1, y1 = exp.averaged["r"], exp.averaged["y"]
        eps = cyc(L * M, r1) - cyc(L * K * (1 - M), y1)
        f = _direct_f(r1, eps, lags, True)
    else:
        def filt(sys, x):
            b, a = ddmrc.systems.qcoeffs(sys)
            return lfilter(b, a, x)
        eps = filt(L * M, exp.r) - filt(L * K * (1 - M), exp.y)
        f = _direct_f(exp.r, eps, lags, False)
    expected_lags = np.arange(-l1, l1 + 1) if instruments == "two-sided" else np.arange(l1 + 1)
    np.testing.assert_array_equal(lags, expected_lags)
    np.testing.assert_allclose(prob.b - prob.A @ rho, f, atol=1e-10)

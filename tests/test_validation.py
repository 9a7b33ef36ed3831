"""Data-driven stability test (T chapter 4): ddmrc.validate."""

import control
import numpy as np
import pytest

import ddmrc
from ddmrc import signals, structures
from ddmrc.exceptions import InputError, InputTypeError
from ddmrc.plants import benchmarks
from ddmrc.systems import freqresp, is_stabilizing, lsim_periodic
from ddmrc.validation import ValidationResult, minmax_bound, validate

NP = 127


@pytest.fixture(scope="module")
def setup():
    G = benchmarks.flexible_transmission()
    M = benchmarks.flexible_reference()
    r1 = signals.prbs(7, 1)
    y1 = lsim_periodic(G, r1)
    exp = ddmrc.Experiment(np.tile(r1, 4), np.tile(y1, 4), period=NP)
    K = ddmrc.cbt(exp, M, structures.integral(5), l1=20, L="1-M").controller
    assert is_stabilizing(G, K) and not is_stabilizing(G, 5 * K)
    return {"G": G, "K": K, "exp": exp, "r1": r1}


def test_stabilising_controller_validated(setup):
    res = validate(setup["K"], setup["exp"], structures.fir(7), delta_N=0.9)
    assert isinstance(res, ValidationResult)
    assert res.gamma < 0.9 and res.validated and bool(res)
    assert res.unit_gain and res.case == "a"
    assert np.isclose(res.rho.sum(), 1.0, atol=1e-7)                 # X(1) = 1 (integral controller)
    assert np.isclose(np.max(np.abs(res.Delta_hat)), res.gamma)
    assert res.w_peak in res.frequencies
    assert 0 not in res.frequencies                                  # K infinite at DC
    assert res.frequencies.size == (NP - 1) // 2
    # the returned X is the filter of rho
    w = np.linspace(0, np.pi, 7)
    assert np.allclose(freqresp(res.X, w), structures.fir(7).freqresp(w).T @ res.rho)


def test_default_structure_is_fir8(setup):
    a = validate(setup["K"], setup["exp"], delta_N=0.9)
    b = validate(setup["K"], setup["exp"], structures.fir(7), delta_N=0.9)
    assert a.rho.size == 8 and np.isclose(a.gamma, b.gamma, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("gain", [4.0, 5.0])
def test_destabilising_controller_not_validated(setup, gain):
    # Theorem 4.1: no X makes delta < 1 for a destabilising K
    assert not is_stabilizing(setup["G"], gain * setup["K"])
    for n in (4, 8, 16):
        res = validate(gain * setup["K"], setup["exp"], structures.fir(n - 1), delta_N=0.9)
        assert res.gamma >= 1 - 1e-6 and not res.validated


def test_gamma_decreases_with_n_rho(setup):
    g = [validate(setup["K"], setup["exp"], structures.fir(n - 1), delta_N=0.9).gamma for n in (2, 4, 8, 12, 16)]
    assert all(b <= a + 1e-6 for a, b in zip(g, g[1:]))
    assert g[-1] < 0.1


def test_unit_gain_forced(setup):
    free = validate(setup["K"], setup["exp"], structures.fir(7), delta_N=0.9, unit_gain=False)
    fixed = validate(setup["K"], setup["exp"], structures.fir(7), delta_N=0.9, unit_gain=True)
    assert not free.unit_gain and fixed.unit_gain
    assert free.gamma <= fixed.gamma + 1e-6


def test_frequencies_subset(setup):
    w = 2 * np.pi * np.arange(1, 20) / NP
    res = validate(setup["K"], setup["exp"], structures.fir(7), delta_N=0.9, frequencies=w)
    assert np.allclose(res.frequencies, w)
    full = validate(setup["K"], setup["exp"], structures.fir(7), delta_N=0.9)
    assert res.gamma <= full.gamma + 1e-6


def test_stable_controller_no_unit_gain(setup):
    # a static gain: no integrator, no equality; DC usable on request
    w = 2 * np.pi * np.arange(0, 64) / NP
    good = validate(0.02, setup["exp"], structures.fir(15), delta_N=0.9, frequencies=w)
    assert not good.unit_gain and 0.0 in good.frequencies
    assert good.validated and is_stabilizing(setup["G"], control.tf([0.02], [1], 1.0))
    bad = validate(0.2, setup["exp"], structures.fir(15), delta_N=0.9)
    assert bad.gamma >= 1 - 1e-6 and not is_stabilizing(setup["G"], control.tf([0.2], [1], 1.0))


def test_case_b_closed_loop(setup):
    G, K, r1 = setup["G"], setup["K"], setup["r1"]
    y = lsim_periodic(control.feedback(G, K), r1)
    u1 = -lsim_periodic(control.feedback(K * G, 1), r1)
    exp = ddmrc.Experiment(np.tile(r1, 4), np.tile(y, 4), u1=np.tile(u1, 4), period=NP)
    same = validate(K, exp, structures.fir(0), delta_N=0.9, plant_type="unstable")
    assert same.gamma < 1e-8 and same.case == "b"                   # X = 1 gives Delta = 0 for K = K0
    assert validate(1.5 * K, exp, structures.fir(7), delta_N=0.9, plant_type="unstable").validated
    bad = validate(5 * K, exp, structures.fir(7), delta_N=0.9, plant_type="unstable")
    assert bad.gamma >= 1 - 1e-6 and not bad.validated
    forced = validate(K, exp, structures.fir(7), delta_N=0.9, plant_type="unstable", unit_gain=True)
    assert np.isclose(forced.rho.sum(), 0.0, atol=1e-7)
    with pytest.raises(InputError, match="closed-loop"):
        validate(K, setup["exp"], delta_N=0.9, plant_type="unstable")
    with pytest.raises(InputError, match="open-loop"):
        validate(K, exp, delta_N=0.9)


def test_case_c_nonminimum_phase(setup):
    K, r1 = setup["K"], setup["r1"]
    Gn = benchmarks.flexible_transmission_nmp()
    y1 = lsim_periodic(Gn, r1)
    y2 = lsim_periodic(Gn, y1)
    e1 = ddmrc.Experiment(np.tile(r1, 4), np.tile(y1, 4), period=NP)
    e2 = ddmrc.Experiment(np.tile(y1, 4), np.tile(y2, 4), period=NP)
    assert is_stabilizing(Gn, K) and not is_stabilizing(Gn, 5 * K)
    good = validate(K, e1, structures.fir(15), delta_N=0.9, plant_type="nonminimum-phase", experiment2=e2)
    assert good.validated and good.case == "c"
    bad = validate(5 * K, e1, structures.fir(15), delta_N=0.9, plant_type="nonminimum-phase", experiment2=e2)
    assert bad.gamma >= 1 - 1e-6 and not bad.validated
    with pytest.raises(InputError, match="experiment2"):
        validate(K, e1, delta_N=0.9, plant_type="nonminimum-phase")
    with pytest.raises(InputError, match="experiment2"):
        validate(K, e1, delta_N=0.9, experiment2=e2)


def test_bad_inputs(setup):
    K, exp = setup["K"], setup["exp"]
    with pytest.raises(InputError, match="plant_type"):
        validate(K, exp, delta_N=0.9, plant_type="weird")
    for d in (0.0, 1.0, 1.5, -0.1, np.nan):
        with pytest.raises(InputError, match="delta_N"):
            validate(K, exp, delta_N=d)
    with pytest.raises(InputTypeError, match="delta_N"):
        validate(K, exp, delta_N="0.5")
    with pytest.raises(InputTypeError, match="delta_N"):
        validate(K, exp, delta_N=None)
    with pytest.raises(InputTypeError, match="unit_gain"):
        validate(K, exp, delta_N=0.9, unit_gain="yes")
    with pytest.raises(InputTypeError, match="Experiment"):
        validate(K, np.zeros(10), delta_N=0.9)
    nonper = ddmrc.Experiment(exp.r, exp.y)
    with pytest.raises(InputError, match="periodic"):
        validate(K, nonper, delta_N=0.9)
    with pytest.raises(InputTypeError, match="Structure"):
        validate(K, exp, [1, 2], delta_N=0.9)
    with pytest.raises(InputError, match="stable filter"):
        validate(K, exp, structures.integral(2), delta_N=0.9)
    with pytest.raises(InputError, match="DC"):
        validate(K, exp, delta_N=0.9, frequencies=[0.0, 2 * np.pi / NP])
    with pytest.raises(InputError, match="frequencies"):
        validate(K, exp, delta_N=0.9, frequencies=[0.1234])
    with pytest.raises(InputError, match="stable controllers"):
        validate(control.tf([1], [1, -1.5], 1.0), exp, delta_N=0.9)


def test_minmax_bound_simple():
    # min_rho max(|1 - rho|, |rho|) = 1/2 at rho = 1/2
    t, rho = minmax_bound(np.array([1.0, 0.0]), np.array([[1.0], [-1.0]]))
    assert np.isclose(t, 0.5, atol=1e-6) and np.isclose(rho[0], 0.5, atol=1e-6)
    t, rho = minmax_bound(np.array([1.0, 0.0]), np.array([[1.0], [-1.0]]), A_eq=[[1.0]], b_eq=[0.0])
    assert np.isclose(t, 1.0, atol=1e-6) and abs(rho[0]) < 1e-8


def test_exported():
    assert ddmrc.validate is validate
    assert "validate" in ddmrc.__all__ and "validation" in ddmrc.__all__

"""Tests of ddmrc.structures: every parameterisation against python-control's own evaluation."""

import numpy as np
import pytest
from helpers import lfilter_tf, tf_response
from hypothesis import given
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P
from scipy.signal import lfilter

import ddmrc
from ddmrc import structures
from ddmrc.exceptions import InputError
from ddmrc.plants import benchmarks

W = np.linspace(0.01, np.pi, 41)              # off DC (integrators are infinite there)

NOTCH = [1.0, -2 * 0.9 * np.cos(1.2), 0.81]   # (1 - 0.9 e^{1.2j} q^-1)(1 - 0.9 e^{-1.2j} q^-1)

STRUCTURES = {
    "fir3": lambda: structures.fir(3),
    "fir2_delay2": lambda: structures.fir(2, delay=2),
    "integral0": lambda: structures.integral(0),
    "integral2": lambda: structures.integral(2),
    "laguerre4": lambda: structures.laguerre(4, 0.6),
    "laguerre3_noconst": lambda: structures.laguerre(3, -0.4, constant=False),
    "fixed_notch": lambda: structures.fixed(NOTCH, [1.0, -0.5], 2),
    "fixed_integrator": lambda: structures.fixed([1.0, 0.3], [1.0, -1.5, 0.5], 1),   # (1-q^-1)(1-0.5q^-1)
    "pid": lambda: structures.pid(0.1, Tf=0.05),
    "pi": lambda: structures.pid(0.1, terms="pi"),
    "pd": lambda: structures.pid(0.1, Tf=0.02, terms="pd"),
    "p": lambda: structures.pid(0.1, terms="p"),
}


def _rho(s, seed=0):
    return np.random.default_rng(seed).uniform(-2, 2, s.n_params)


@pytest.mark.parametrize("name", STRUCTURES)
def test_controller_and_freqresp_agree_with_python_control(name):
    s = STRUCTURES[name]()
    rho = _rho(s)
    K = s.controller(rho, Ts=0.1)
    assert K.dt == 0.1
    ref = tf_response(K, W)
    np.testing.assert_allclose(rho @ s.freqresp(W), ref, rtol=1e-10, atol=1e-12)
    # each basis function on its own
    B = s.freqresp(W)
    for i in range(s.n_params):
        np.testing.assert_allclose(B[i], tf_response(s.basis(i), W), rtol=1e-10, atol=1e-12)
    assert s.freqresp(W).shape == (s.n_params, W.size)


@pytest.mark.parametrize("name", STRUCTURES)
def test_filter_is_lfilter_of_basis(name, rng):
    s = STRUCTURES[name]()
    x = rng.standard_normal(150)
    out = s.filter(x)
    assert out.shape == (s.n_params, x.size)
    for i in range(s.n_params):
        np.testing.assert_allclose(out[i], lfilter_tf(s.basis(i), x), atol=1e-9)


@pytest.mark.parametrize("name", ["fir2_delay2", "laguerre4", "fixed_notch"])
def test_filter_with_extra_filter(name, rng):
    s = STRUCTURES[name]()
    x = rng.standard_normal(120)
    fnum, fden = [0.5, 0.2], [1.0, -0.7]
    out = s.filter(x, fnum, fden)
    for i in range(s.n_params):
        ref = lfilter(fnum, fden, lfilter_tf(s.basis(i), x))
        np.testing.assert_allclose(out[i], ref, atol=1e-9)


@pytest.mark.parametrize("name", ["integral0", "integral2", "fixed_integrator", "pid", "pi"])
def test_filter_and_freqresp_times_cancel_integrator_against_one_minus_M(name, rng):
    s = STRUCTURES[name]()
    M = benchmarks.flexible_reference(Ts=s.Ts)          # unit static gain: 1 - M has a zero at 1
    mn, md = ddmrc.systems.qcoeffs(M)
    onum = P.polysub(md, mn)                              # 1 - M = (md - mn)/md
    w = np.r_[0.0, W]
    got = s.freqresp_times(w, onum, md, name="1 - M")
    assert np.all(np.isfinite(got))
    # off DC: beta_i (1 - M) from python-control
    oneM = 1 - tf_response(M, W)
    np.testing.assert_allclose(got[:, 1:], s.freqresp(W) * oneM, rtol=1e-8, atol=1e-10)
    # at DC: the limit, from the polynomials with (1 - q^-1) divided out by numpy
    q, rem = P.polydiv(onum, [1.0, -1.0])
    assert np.allclose(rem, 0, atol=1e-12)
    full_den = s.full_den()
    dq, drem = P.polydiv(full_den, [1.0, -1.0])
    assert np.allclose(drem, 0, atol=1e-12)
    lim = s.nums.sum(axis=1) * q.sum() / (dq.sum() * np.sum(md))
    np.testing.assert_allclose(got[:, 0], lim, rtol=1e-9, atol=1e-12)
    # time domain: beta_i (1 - M) x equals the uncancelled cascade
    x = rng.standard_normal(100)
    out = s.filter(x, onum, md, name="1 - M")
    for i in range(s.n_params):
        ref = lfilter(onum, md, lfilter_tf(s.basis(i), x))
        np.testing.assert_allclose(out[i], ref, atol=1e-8)


def test_integrator_without_zero_of_one_minus_M_is_rejected():
    s = structures.integral(1)
    M = ddmrc.qtf([0, 0.4], [1, -0.5], 1)                # M(1) = 0.8
    mn, md = ddmrc.systems.qcoeffs(M)
    for call in (lambda: s.freqresp_times(W, P.polysub(md, mn), md, name="1 - M"),
                 lambda: s.filter(np.ones(5), P.polysub(md, mn), md, name="1 - M")):
        with pytest.raises(InputError, match=r"1 - M has only 0 zero\(s\) at 1.*unit static gain"):
            call()


def test_fir_controller_coefficients():
    K = structures.fir(2, delay=1).controller([1.0, 0.5, 0.25])
    b, a = ddmrc.systems.qcoeffs(K)
    np.testing.assert_allclose(b, [0, 1.0, 0.5, 0.25])
    np.testing.assert_allclose(a, [1.0])
    assert structures.fir(2).is_fir and not structures.integral(2).is_fir


def test_integral_controller_coefficients():
    K = structures.integral(1).controller([2.0, -1.0])
    b, a = ddmrc.systems.qcoeffs(K)
    np.testing.assert_allclose(b, [2.0, -1.0])
    np.testing.assert_allclose(a, [1.0, -1.0])
    s = structures.integral(1)
    assert s.n_int == 1 and s.n_params == 2


def test_pid_formula():
    Ts, Tf = 0.1, 0.05
    kp, ki, kd = 1.5, 0.7, 0.2
    K = structures.pid(Ts, Tf=Tf).controller([kp, ki, kd], Ts=Ts)
    x = np.exp(-1j * W)
    ref = kp + ki * Ts / (1 - x) + kd * (1 - x) / (Tf + Ts - Tf * x)
    np.testing.assert_allclose(tf_response(K, W), ref, rtol=1e-10)
    Kpi = structures.pid(Ts, terms="pi").controller([kp, ki])
    np.testing.assert_allclose(tf_response(Kpi, W), kp + ki * Ts / (1 - x), rtol=1e-10)
    Kd = structures.pid(Ts, Tf=Tf, terms="d").controller([kd])
    np.testing.assert_allclose(tf_response(Kd, W), kd * (1 - x) / (Tf + Ts - Tf * x), rtol=1e-10)


def test_fixed_factor():
    s = structures.fixed(NOTCH, [1.0, -0.5], 1)
    K = s.controller([1.0, 0.3])
    x = np.exp(-1j * W)
    ref = (1 + 0.3 * x) * np.polyval(NOTCH[::-1], x) / (1 - 0.5 * x)
    np.testing.assert_allclose(tf_response(K, W), ref, rtol=1e-10)
    assert s.n_int == 0
    assert structures.fixed([1.0], [1.0, -1.0], 0).n_int == 1


@given(n=st.integers(1, 5), a=st.floats(-0.9, 0.9))
def test_laguerre_functions_are_orthonormal(n, a):
    s = structures.laguerre(n, a, constant=False)
    imp = np.zeros(800)
    imp[0] = 1.0
    h = s.filter(imp)
    np.testing.assert_allclose(h @ h.T, np.eye(n), atol=1e-8)


def test_laguerre_first_function_is_one_with_constant():
    s = structures.laguerre(3, 0.5)
    np.testing.assert_allclose(s.freqresp(W)[0], 1.0, atol=1e-14)


def test_unit_static_gain_row():
    s = structures.laguerre(3, 0.5)
    rho = np.array([0.3, -1.0, 2.0])
    K = s.controller(rho)
    assert np.isclose(s.unit_static_gain_row() @ rho, tf_response(K, [0.0])[0].real)
    with pytest.raises(InputError, match="integrators"):
        structures.integral(1).unit_static_gain_row()


def test_custom_structure_and_repr():
    s = structures.Structure([[1.0, 0.0], [0.0, 1.0]], den=[2.0, -1.0], name="mine")
    assert s.n_params == 2 and "mine" in repr(s)
    np.testing.assert_allclose(s.den, [1.0, -0.5])
    np.testing.assert_allclose(tf_response(s.controller([1.0, 1.0]), W), (1 + np.exp(-1j * W)) /
                               (2 - np.exp(-1j * W)), rtol=1e-12)


@pytest.mark.parametrize("make, match", [
    (lambda: structures.fir(-1), "`order`"),
    (lambda: structures.fir(1.5), "`order`"),
    (lambda: structures.integral(-2), "`order`"),
    (lambda: structures.fixed([1], [1], 0.5), "`order`"),
    (lambda: structures.laguerre(0, 0.5), "`n`"),
    (lambda: structures.laguerre(3, 1.0), "`pole`"),
    (lambda: structures.pid(0.0), "`Ts`"),
    (lambda: structures.pid(0.1, Tf=-1), "`Tf`"),
    (lambda: structures.pid(0.1, terms="pix"), "`terms`"),
    (lambda: structures.pid(0.1, terms=""), "`terms`"),
    (lambda: structures.Structure([[1.0]], den=[1.0, -1.2]), "`den`"),
    (lambda: structures.Structure([[1.0]], den=[0.0, 1.0]), "`den`"),
    (lambda: structures.Structure([[np.nan]]), "`nums`"),
    (lambda: structures.fir(2).controller([1.0, 2.0]), "`rho` has 2 entries.*3 parameters"),
])
def test_bad_input(make, match):
    with pytest.raises(InputError, match=match):
        make()


# --- a basis given as a list of transfer functions (issue 15) ----------------------------------------

W_OFF_PI = np.linspace(0.01, 3.0, 41)          # off DC and off w = pi (a pole at z = -1 is infinite there)

BASES = {
    # PythonVRFT's test basis: z^-1, z^-2, z^-3 and z/(z + 1), a pole on the unit circle at -1
    "pythonvrft_test": [ddmrc.qtf([0, 1], [1], 1), ddmrc.qtf([0, 0, 1], [1], 1), ddmrc.qtf([0, 0, 0, 1], [1], 1),
                        ddmrc.qtf([1], [1, 1], 1)],
    # PythonVRFT's PI basis, in its order [1/(z-1), z/(z-1)]: one shared denominator with an integrator
    "pi_reversed": [ddmrc.qtf([0, 1], [1, -1], 1), ddmrc.qtf([1], [1, -1], 1)],
    # different denominators: an integrator, a stable pole, the two together and a complex pair
    "mixed": [ddmrc.qtf([1], [1, -1], 1), ddmrc.qtf([0, 1], [1, -0.5], 1), ddmrc.qtf([1, 0.3], [1, -1.5, 0.5], 1),
              ddmrc.qtf([0, 1], [1, -1.2, 0.72], 1)],
}


def systems_q(K):
    """All q^-1 coefficients of a transfer function, numerator then denominator."""
    return np.concatenate(ddmrc.systems.qcoeffs(K))


@pytest.mark.parametrize("name", BASES)
def test_from_basis_keeps_each_function_and_its_order(name, rng):
    basis = BASES[name]
    s = structures.from_basis(basis)
    assert s.n_params == len(basis)
    for i, b in enumerate(basis):
        np.testing.assert_allclose(s.freqresp(W_OFF_PI)[i], tf_response(b, W_OFF_PI), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(tf_response(s.basis(i), W_OFF_PI), tf_response(b, W_OFF_PI), rtol=1e-9)
    rho = _rho(s)
    np.testing.assert_allclose(tf_response(s.controller(rho), W_OFF_PI),
                               sum(r * tf_response(b, W_OFF_PI) for r, b in zip(rho, basis)), rtol=1e-9)
    x = rng.standard_normal(200)
    out = s.filter(x)
    for i, b in enumerate(basis):
        np.testing.assert_allclose(out[i], lfilter_tf(b, x), atol=1e-8)


def test_from_basis_denominators_and_integrators():
    s = structures.from_basis(BASES["mixed"])
    assert s.n_int == 1                               # (1 - q^-1) once, shared by the first and third functions
    np.testing.assert_allclose(s.den, np.convolve([1, -0.5], [1, -1.2, 0.72]), atol=1e-12)
    p = structures.from_basis(BASES["pythonvrft_test"])
    assert p.n_int == 0
    np.testing.assert_allclose(p.den, [1.0, 1.0])
    pi = structures.from_basis(BASES["pi_reversed"])
    np.testing.assert_allclose(pi.nums, [[0.0, 1.0], [1.0, 0.0]])     # rho = [theta_{1/(z-1)}, theta_{z/(z-1)}]
    np.testing.assert_allclose(systems_q(pi.controller([-1.08, 1.2])), systems_q(structures.integral(1).controller(
        [1.2, -1.08])))
    # the sampling time comes from the transfer functions
    assert structures.from_basis([ddmrc.qtf([1], [1, -1], 0.01)]).Ts == 0.01


def test_pole_on_the_unit_circle_is_refused_where_infinite():
    s = structures.from_basis(BASES["pythonvrft_test"])
    for call in (lambda: s.freqresp([0.5, np.pi]), lambda: s.freqresp_times([np.pi], [1.0, -0.5], [1.0])):
        with pytest.raises(InputError, match=r"poles on the unit circle at the angles \[3.141593\].*cyclic=False"):
            call()
    assert np.all(np.isfinite(s.freqresp(W_OFF_PI)))
    f = structures.fixed([1.0], [1.0, 1.0], 1)         # a fixed factor 1/(1 + q^-1) is now accepted
    assert f.n_int == 0 and f.n_params == 2


@pytest.mark.parametrize("make, match", [
    (lambda: structures.from_basis([]), "empty"),
    (lambda: structures.from_basis(ddmrc.qtf([1], [1, -1], 1)), "list"),
    (lambda: structures.from_basis([ddmrc.qtf([0], [1], 1)]), r"`basis\[0\]` is zero"),
    (lambda: structures.from_basis([ddmrc.qtf([1], [1], 1), ddmrc.qtf([1], [1, -1.5], 1)]),
     r"`basis\[1\]` has poles outside"),
    (lambda: structures.from_basis([ddmrc.qtf([1], [1], 0.1), ddmrc.qtf([1], [1], 0.2)]), r"`basis\[1\]`.*dt=0.2"),
    (lambda: structures.from_basis([ddmrc.qtf([1], [1], 1)], Ts=-1), "`Ts`"),
    (lambda: structures.from_basis(["z"]), r"basis\[0\]"),
    (lambda: structures.Structure([[1.0]], den=[1.0, -1.0]), "root at 1.*n_int"),
    (lambda: structures.Structure([[1.0]], den=[1.0, 1.0001]), "outside the unit circle"),
    (lambda: structures.fir(1).controller([1.0, np.nan]), r"`rho` contains NaN or inf \(entries \[1\]\)"),
    (lambda: structures.laguerre(3, 0.5).realization([np.inf, 0, 0]), "`rho` contains NaN or inf"),
])
def test_bad_basis_and_parameters(make, match):
    with pytest.raises((InputError, ddmrc.InputTypeError), match=match):
        make()

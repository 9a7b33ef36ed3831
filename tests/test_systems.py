"""Tests of ddmrc.systems: q^-1 transfer functions, frequency responses, unit roots, loops, norms."""

import control
import numpy as np
import pytest
from helpers import coefficient_vectors, poly_from_roots, stable_plants, stable_polys, tf_response
from hypothesis import given
from hypothesis import strategies as st
from scipy.signal import lfilter

import ddmrc
from ddmrc import systems
from ddmrc.exceptions import InputError, InputTypeError

W = np.linspace(0.0, np.pi, 37)


# --- qtf / qcoeffs ----------------------------------------------------------------------------

def test_qtf_unit_delay_is_one_over_z():
    G = ddmrc.qtf([0, 1], [1], 1)
    assert G.dt == 1
    z = 0.3 + 0.7j
    assert np.isclose(G(z), 1 / z)
    b, a = systems.qcoeffs(G)
    np.testing.assert_array_equal(b, [0.0, 1.0])
    np.testing.assert_array_equal(a, [1.0])


def test_qtf_matches_z_transfer_function():
    # (1 + 0.5 q^-1) / (1 - 0.8 q^-1) = (z + 0.5) / (z - 0.8)
    G = ddmrc.qtf([1, 0.5], [1, -0.8], 0.01)
    H = control.tf([1, 0.5], [1, -0.8], 0.01)
    assert G.dt == 0.01
    z = np.exp(1j * np.array([0.1, 1.0, 2.5]))
    np.testing.assert_allclose(tf_response(G, np.angle(z)), tf_response(H, np.angle(z)), rtol=1e-13)


def test_qcoeffs_normalises_and_trims():
    G = control.tf([0, 2, 1], [2, -1, 0], 1)          # (2z + 1)/(2z^2 - z) = (q^-1 + 0.5 q^-2)/(1 - 0.5 q^-1)
    b, a = systems.qcoeffs(G)
    np.testing.assert_allclose(b, [0.0, 1.0, 0.5])
    np.testing.assert_allclose(a, [1.0, -0.5])


@given(b=coefficient_vectors(1, 4), a=stable_polys(), d=st.integers(0, 3))
def test_qtf_qcoeffs_round_trip(b, a, d):
    num = np.concatenate([np.zeros(d), b])
    G = ddmrc.qtf(num, a, 0.5)
    b2, a2 = systems.qcoeffs(G)
    np.testing.assert_allclose(b2, num, atol=1e-12)
    np.testing.assert_allclose(a2, a, atol=1e-12)
    # and the round trip again through qtf gives the same system
    G2 = ddmrc.qtf(b2, a2, 0.5)
    np.testing.assert_allclose(tf_response(G2, W), tf_response(G, W), rtol=1e-10, atol=1e-12)


def test_qcoeffs_rejects_improper_and_continuous():
    with pytest.raises(InputError, match="not proper"):
        systems.qcoeffs(control.tf([1, 0, 0], [1, 0.5], 1))
    with pytest.raises(InputError, match="continuous-time"):
        systems.qcoeffs(control.tf([1], [1, 1]))


@pytest.mark.parametrize("num, den, Ts, match", [
    ([1], [0, 1], 1, "`den`"),
    ([1], [1], 0, "`Ts`"),
    ([1], [1], -1.0, "`Ts`"),
    ([np.nan], [1], 1, "`num`"),
    ([1], [1, np.inf], 1, "`den`"),
    ([], [1], 1, "`num`"),
])
def test_qtf_bad_input(num, den, Ts, match):
    with pytest.raises(InputError, match=match):
        ddmrc.qtf(num, den, Ts)


def test_as_tf_variants():
    G = systems.as_tf(2.0, Ts=0.1)
    assert G.dt == 0.1 and np.isclose(G(1.0), 2.0)
    H = systems.as_tf(([0, 1], [1, -0.5]), Ts=1)
    assert np.isclose(H(2.0), 1 / (2.0 - 0.5))
    S = systems.as_tf(control.tf2ss(control.tf([1], [1, -0.5], 1)))
    assert isinstance(S, control.TransferFunction) and np.isclose(S(2.0), 1 / 1.5)
    with pytest.raises(InputError, match="sampling time"):
        systems.as_tf(2.0)
    with pytest.raises(InputTypeError, match="`M`"):
        systems.as_tf("a string", Ts=1, name="M")
    with pytest.raises(InputTypeError, match="`M`"):
        systems.as_tf(None, Ts=1, name="M")
    with pytest.raises(InputError, match="SISO"):
        systems.as_tf(control.tf([[[1]], [[1]]], [[[1, 0.5]], [[1, 0.5]]], 1), name="G")


# --- frequency response -----------------------------------------------------------------------

@given(G=stable_plants())
def test_freqresp_matches_python_control(G):
    np.testing.assert_allclose(systems.freqresp(G, W), tf_response(G, W), rtol=1e-10, atol=1e-12)
    b, a = systems.qcoeffs(G)
    np.testing.assert_allclose(systems.freqresp((b, a), W), tf_response(G, W), rtol=1e-10, atol=1e-12)


def test_freqresp_convention_delay():
    # q^-1 at w is e^{-jw}
    np.testing.assert_allclose(systems.freqresp(([0, 1], [1]), W), np.exp(-1j * W), atol=1e-15)


# --- polynomials and unit roots ---------------------------------------------------------------

def test_polymul_polyadd():
    np.testing.assert_allclose(systems.polymul([1, -1], [1, 1]), [1, 0, -1])
    np.testing.assert_allclose(systems.polymul(), [1.0])
    np.testing.assert_allclose(systems.polyadd([1, 2], [0, 0, 3]), [1, 2, 3])


@given(p=stable_polys(), m=st.integers(0, 3), c=st.floats(0.5, 3.0))
def test_unit_root_multiplicity_and_removal(p, m, c):
    full = c * systems.polymul(p, *([[1.0, -1.0]] * m))
    assert systems.unit_root_multiplicity(full) == m
    np.testing.assert_allclose(systems.remove_unit_roots(full, m), systems.trim_q(c * p), atol=1e-9)


def test_unit_root_multiplicity_zero_for_near_one():
    assert systems.unit_root_multiplicity([1.0, -0.999]) == 0
    assert systems.unit_root_multiplicity([1.0]) == 0


def test_one_minus():
    n, d = systems.one_minus([0.95, 0.05], [1.0])
    np.testing.assert_allclose(n, [0.05, -0.05])
    np.testing.assert_allclose(d, [1.0])
    assert systems.unit_root_multiplicity(n) == 1


# --- properness, stability, loops -------------------------------------------------------------

def test_proper_and_stable():
    assert systems.is_proper(ddmrc.qtf([1, 2], [1], 1))
    assert not systems.is_proper(control.tf([1, 0], [1], 1))            # z: a one-step advance
    assert systems.is_strictly_proper(ddmrc.qtf([0, 1], [1, -0.5], 1))
    assert not systems.is_strictly_proper(ddmrc.qtf([1, 1], [1, -0.5], 1))
    assert systems.is_stable(ddmrc.qtf([1], [1, -0.99], 1))
    assert not systems.is_stable(ddmrc.qtf([1], [1, -1.0], 1))
    assert not systems.is_stable(ddmrc.qtf([1], [1, -0.95], 1), margin=0.1)
    assert systems.is_stable(([1.0], [1.0]))


def test_closed_loop_and_is_stabilizing_delay():
    G = ddmrc.qtf([0, 1], [1], 1)
    for rho, ok in [(0.5, True), (-0.9, True), (1.1, False), (-1.5, False)]:
        K = ddmrc.qtf([rho], [1], 1)
        assert systems.is_stabilizing(G, K) is ok
        T, S = systems.closed_loop(G, K)
        z = np.exp(1j * W)
        np.testing.assert_allclose(tf_response(T, W), rho / z / (1 + rho / z), rtol=1e-12)
        np.testing.assert_allclose(tf_response(S, W), 1 / (1 + rho / z), rtol=1e-12)


@given(G=stable_plants(), k=st.floats(-3, 3))
def test_closed_loop_matches_python_control_feedback(G, k):
    K = ddmrc.qtf([k, 0.3 * k], [1, -0.2], 1)
    T, S = systems.closed_loop(G, K)
    Tc = control.feedback(K * G, 1)
    w = np.linspace(0.05, 3.0, 11)
    np.testing.assert_allclose(tf_response(T, w), tf_response(Tc, w), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(tf_response(S, w) + tf_response(T, w), 1.0, atol=1e-9)
    pmax = np.abs(control.poles(Tc)).max(initial=0.0)
    if abs(pmax - 1) > 1e-6:                     # leave the marginal cases out
        assert systems.is_stabilizing(G, K) == bool(pmax < 1)


def test_is_stabilizing_detects_hidden_unstable_cancellation():
    # K cancels the unstable plant pole: T = 1/(z) looks fine but the loop is not internally stable
    G = ddmrc.qtf([0, 1], [1, -2.0], 1)
    K = ddmrc.qtf([1, -2.0], [1], 1)
    assert not systems.is_stabilizing(G, K)


def test_characteristic_polynomial():
    G = ddmrc.qtf([0, 1], [1, -0.5], 1)
    K = ddmrc.qtf([2.0], [1, -1], 1)
    # (1 - 0.5x)(1 - x) + 2x
    np.testing.assert_allclose(systems.characteristic_polynomial(G, K), [1.0, 0.5, 0.5])


# --- simulation -------------------------------------------------------------------------------

def test_lsim_is_lfilter(rng):
    G = ddmrc.qtf([0, 0.5, 0.2], [1, -0.7, 0.1], 1)
    u = rng.standard_normal(100)
    np.testing.assert_allclose(systems.lsim(G, u), lfilter([0, 0.5, 0.2], [1, -0.7, 0.1], u), atol=1e-14)


@given(G=stable_plants(), Np=st.integers(5, 40), seed=st.integers(0, 2**32 - 1))
def test_lsim_periodic_is_steady_state_of_lfilter(G, Np, seed):
    u1 = np.random.default_rng(seed).standard_normal(Np)
    y1 = systems.lsim_periodic(G, u1)
    n = int(np.ceil(400 / Np)) + 1                  # poles <= 0.8 in modulus: 0.8^400 ~ 1e-39
    b, a = systems.qcoeffs(G)
    y = lfilter(b, a, np.tile(u1, n))
    np.testing.assert_allclose(y1, y[-Np:], atol=1e-10 * max(1.0, np.abs(y).max()))


def test_lsim_periodic_integrator_zero_mean_input():
    u = np.array([1.0, -1.0, 2.0, -2.0])
    y = systems.lsim_periodic(([1.0], [1.0, -1.0]), u)
    # steady state of the integrator with zero-mean input: y(t) - y(t-1) = u(t), DC level zero
    np.testing.assert_allclose(y - np.roll(y, 1), u, atol=1e-12)
    assert abs(y.mean()) < 1e-12


def test_lsim_periodic_errors():
    with pytest.raises(InputError, match="pole on the unit circle"):
        systems.lsim_periodic(([1.0], [1.0, -1.0]), np.ones(5) + np.arange(5))
    with pytest.raises(InputError, match="unstable"):
        systems.lsim_periodic(([1.0], [1.0, -1.5]), np.arange(5.0))


# --- grids and norms --------------------------------------------------------------------------

def test_frequency_grids():
    w = systems.freq_grid(Ts=0.01, n=50)
    assert w.size == 50 and np.isclose(w[-1], np.pi / 0.01) and np.all(np.diff(w) > 0)
    np.testing.assert_allclose(systems.dft_frequencies(7), 2 * np.pi * np.arange(4) / 7)
    np.testing.assert_allclose(systems.dft_frequencies(8), 2 * np.pi * np.arange(4) / 8)
    assert systems.dft_frequencies(7, half=False).size == 7


@given(G=stable_plants())
def test_h2norm2_is_sum_of_squared_impulse_response(G):
    b, a = systems.qcoeffs(G)
    imp = np.zeros(600)
    imp[0] = 1.0
    h = lfilter(b, a, imp)
    assert np.isclose(systems.h2norm2(b, a), np.sum(h ** 2), rtol=1e-9)


def test_h2norm2_fir_exact():
    assert np.isclose(systems.h2norm2([1.0, -2.0, 3.0], [1.0]), 14.0, rtol=1e-14)
    assert np.isclose(systems.h2norm2([1.0], [1.0, -0.5]), 1 / (1 - 0.25), rtol=1e-12)


def test_hinfnorm():
    # first order: peak 1/(1 - 0.5) at DC; 1/(1 + 0.5 q^-1): peak 2 at pi
    n, w = systems.hinfnorm(([1.0], [1.0, -0.5]))
    assert np.isclose(n, 2.0, rtol=1e-10) and np.isclose(w, 0.0, atol=1e-9)
    n, w = systems.hinfnorm(([1.0], [1.0, 0.5]))
    assert np.isclose(n, 2.0, rtol=1e-10) and np.isclose(w, np.pi, atol=1e-6)
    # resonance off the grid: the golden-section refinement finds the true peak
    r, th = 0.99, 1.0001
    a = poly_from_roots([r * np.exp(1j * th), r * np.exp(-1j * th)])
    n, w = systems.hinfnorm(([1.0], a), n=257)
    wd = np.linspace(th - 0.05, th + 0.05, 200001)
    ref = np.abs(1 / np.polyval(a[::-1], np.exp(-1j * wd))).max()
    assert np.isclose(n, ref, rtol=1e-8) and abs(w - th) < 1e-2


def test_check_model():
    b, a = systems.check_model(ddmrc.qtf([0, 0.5], [1, -0.5], 1), 1.0)
    np.testing.assert_allclose(b, [0, 0.5])
    with pytest.raises(InputError, match="`M` is not stable"):
        systems.check_model(ddmrc.qtf([0, 1], [1, -1.0], 1), 1.0)
    with pytest.raises(InputError, match="`M` is not proper"):
        systems.check_model(control.tf([1, 0], [1], 1), 1.0)
    with pytest.raises(InputError, match="`Ms` has dt=0.5"):
        systems.check_model(ddmrc.qtf([0, 0.5], [1, -0.5], 0.5), 1.0, name="Ms")


def test_as_tf_checks_the_sampling_time():
    G = ddmrc.qtf([0, 1], [1, -0.5], 0.5)
    assert systems.as_tf(G, Ts=0.5, name="F") is G
    with pytest.raises(InputError, match="`F` has dt=0.5 but Ts=1.0 is needed"):
        systems.as_tf(G, Ts=1.0, name="F")
    assert systems.as_tf(G, Ts=1.0, check_dt=False) is G
    Gu = control.tf([1], [1, -0.5], True)                       # unspecified discrete time is accepted
    assert systems.as_tf(Gu, Ts=0.1) is Gu
    with pytest.raises(InputError, match="`K` is the scalar nan"):
        systems.as_tf(np.nan, Ts=1, name="K")
    with pytest.raises(InputTypeError, match="`K`"):
        systems.as_tf(True, Ts=1, name="K")


def test_lsim_periodic_slow_stable_and_unit_circle_lines():
    from ddmrc.systems import lsim_periodic
    a = np.poly([0.997] * 4)                               # stable but slow: |A(1)| = 8e-11
    y = lsim_periodic(([1e-10], list(a)), np.ones(8))
    assert np.allclose(y, 1e-10 / 0.003 ** 4)
    # a pole pair on the unit circle at line 2 of 8, input without energy there: fine
    a2 = np.poly(np.exp([2j * np.pi * 2 / 8, -2j * np.pi * 2 / 8])).real
    u = np.cos(2 * np.pi * np.arange(8) / 8)               # line 1 only
    assert np.all(np.isfinite(lsim_periodic(([1.0], list(a2)), u)))
    with pytest.raises(InputError, match="unit circle"):
        lsim_periodic(([1.0], list(a2)), np.cos(2 * np.pi * 2 * np.arange(8) / 8))


# --- bad input (issue 15) ---------------------------------------------------------------------------------------

def test_qtf_coefficient_and_sampling_time_types():
    with pytest.raises(InputTypeError, match=r"`num` is a str"):
        ddmrc.qtf("0 1", [1], 1)
    with pytest.raises(InputTypeError, match=r"`den` must be a sequence of numbers"):
        ddmrc.qtf([1], [object()], 1)
    with pytest.raises(InputTypeError, match=r"`Ts` must be a positive sampling time.*got str '0\.1'"):
        ddmrc.qtf([1], [1], "0.1")
    with pytest.raises(InputError, match=r"`Ts` must be a positive sampling time, got None"):
        ddmrc.qtf([1], [1], None)
    with pytest.raises(InputError, match=r"`num` has complex coefficients"):
        ddmrc.qtf(np.array([0, 1 + 1e-3j]), [1], 1)
    # a complex array with a zero imaginary part is real
    assert systems.qcoeffs(ddmrc.qtf(np.array([0, 1 + 0j]), [1], 1))[0].tolist() == [0.0, 1.0]


def test_as_tf_accepts_scipy_dlti():
    from scipy import signal
    ref = ddmrc.qtf([0, 0.4], [1, -0.6], 0.1)
    for sys in (signal.dlti([0.4], [1, -0.6], dt=0.1), signal.ZerosPolesGain([], [0.6], 0.4, dt=0.1),
                signal.StateSpace([[0.6]], [[1.0]], [[0.4]], [[0.0]], dt=0.1)):
        tf = systems.as_tf(sys, Ts=0.1, name="M")
        assert tf.dt == 0.1
        for a, b in zip(systems.qcoeffs(tf), systems.qcoeffs(ref)):
            np.testing.assert_allclose(a, b, atol=1e-15)
    assert systems.as_tf(signal.dlti([1], [1, -0.5]), Ts=0.2).dt is True      # scipy's default dt=True
    with pytest.raises(InputError, match=r"`G` has dt=0\.1 but Ts=0\.2"):
        systems.as_tf(signal.dlti([1], [1, -0.5], dt=0.1), Ts=0.2, name="G")
    with pytest.raises(InputError, match=r"`G` is a continuous-time scipy\.signal system"):
        systems.as_tf(signal.lti([1], [1, 1]), name="G")
    with pytest.raises(InputError, match=r"`G` must be SISO.*2 output\(s\) and 2 input\(s\)"):
        systems.as_tf(signal.StateSpace(np.eye(2) * 0.5, np.eye(2), np.eye(2), np.zeros((2, 2)), dt=0.1), name="G")


def test_check_noise_model():
    H = ddmrc.qtf([1.0, 0.5], [1.0, -0.7], 1)
    assert systems.check_noise_model(H, 1) is H
    with pytest.raises(InputError, match=r"`H` is not monic: h\(0\) = b0/a0 = 0.5"):
        systems.check_noise_model(ddmrc.qtf([0.5, 0.5], [1.0, -0.7], 1))
    with pytest.raises(InputError, match=r"`H` is not monic.*leading delay"):
        systems.check_noise_model(ddmrc.qtf([0, 1.0], [1.0, -0.7], 1))
    with pytest.raises(InputError, match=r"`H` is not stable"):
        systems.check_noise_model(ddmrc.qtf([1.0], [1.0, -1.2], 1))
    with pytest.raises(InputError, match=r"`H` has zeros on or outside the unit circle"):
        systems.check_noise_model(ddmrc.qtf([1.0, -1.0], [1.0], 1))
    with pytest.raises(InputError, match=r"`Hv` has dt=1"):
        systems.check_noise_model(H, 0.5, name="Hv")

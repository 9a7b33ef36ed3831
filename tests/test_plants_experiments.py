"""Tests of ddmrc.plants.experiments: the open-loop (T Fig 2.1) and closed-loop (T Fig 2.2) schemes."""

import numpy as np
import pytest
from helpers import stable_plants
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.signal import lfilter

import ddmrc
from ddmrc import plants, signals, systems
from ddmrc.exceptions import InputError
from ddmrc.plants import LinearPlant, benchmarks


class HiddenPlant:
    """A linear plant seen only through the plant protocol (like a PyBullet model): no transfer function."""

    def __init__(self, G):
        self._p = LinearPlant(G)
        self.Ts = self._p.Ts

    def reset(self, seed=None):
        return self._p.reset(seed)

    def step(self, u):
        return self._p.step(u)


def _steady_state(b, a, x_period, n_periods=None):
    """Periodic steady state by brute force: lfilter over many periods, keep the last one."""
    n = n_periods or int(np.ceil(3000 / x_period.size)) + 1
    return lfilter(b, a, np.tile(x_period, n))[-x_period.size:]


# --- open loop --------------------------------------------------------------------------------

@given(G=stable_plants(), nbits=st.integers(3, 6), periods=st.integers(1, 3))
def test_open_loop_periodic_is_exact_steady_state(G, nbits, periods):
    Np = 2 ** nbits - 1
    r = signals.prbs(nbits, periods)
    exp = plants.open_loop_experiment(LinearPlant(G), r, period=Np)
    assert exp.period == Np and exp.n_periods == periods and not exp.closed_loop
    b, a = systems.qcoeffs(G)
    ref = np.tile(_steady_state(b, a, r[:Np]), periods)
    np.testing.assert_allclose(exp.y, ref, atol=1e-10)
    np.testing.assert_array_equal(exp.info["v"], 0)
    assert exp.info["snr"] == np.inf


def test_open_loop_non_periodic_starts_from_rest(rng):
    G = ddmrc.qtf([0, 0.5, 0.2], [1, -0.6], 1)
    r = rng.standard_normal(300)
    exp = plants.open_loop_experiment(LinearPlant(G), r)
    np.testing.assert_allclose(exp.y, lfilter([0, 0.5, 0.2], [1, -0.6], r), atol=1e-13)
    assert not exp.periodic


@pytest.mark.parametrize("H", [None, ddmrc.qtf([1.0, 0.5], [1.0, -0.7], 1)])
def test_open_loop_snr_is_realised(H):
    G = benchmarks.flexible_transmission()
    exp = plants.open_loop_experiment(LinearPlant(G, H=H), signals.prbs(9, 8), period=511, snr=10.0, seed=4)
    y0, v = exp.info["y0"], exp.info["v"]
    np.testing.assert_allclose(exp.y, y0 + v)
    assert np.isclose(np.var(y0) / np.var(v), 10.0, rtol=0.1)
    assert np.isclose(exp.info["snr"], np.var(y0) / np.var(v))
    # noise_std: the std of the white noise e driving H
    gain2 = 1.0 if H is None else systems.h2norm2(*systems.qcoeffs(H))
    assert np.isclose(exp.info["noise_std"] ** 2 * gain2, np.var(y0) / 10.0, rtol=1e-9)


def test_open_loop_noise_std_and_seeds():
    G = benchmarks.flexible_transmission()
    r = signals.prbs(7, 4)
    a = plants.open_loop_experiment(LinearPlant(G), r, period=127, noise_std=0.2, seed=5)
    b = plants.open_loop_experiment(LinearPlant(G), r, period=127, noise_std=0.2, seed=5)
    c = plants.open_loop_experiment(LinearPlant(G), r, period=127, noise_std=0.2, seed=6)
    np.testing.assert_array_equal(a.y, b.y)
    assert not np.allclose(a.y, c.y)
    assert np.isclose(np.std(a.info["v"]), 0.2, rtol=0.1)
    # a SeedSequence and a Generator are accepted too
    ss = np.random.SeedSequence(5)
    d = plants.open_loop_experiment(LinearPlant(G), r, period=127, noise_std=0.2, seed=ss)
    e = plants.open_loop_experiment(LinearPlant(G), r, period=127, noise_std=0.2,
                                    seed=np.random.default_rng(np.random.SeedSequence(5)))
    np.testing.assert_array_equal(d.y, e.y)
    # the plant's own noise level is the default
    f = plants.open_loop_experiment(LinearPlant(G, noise_std=0.3), r, period=127, seed=1)
    assert f.info["noise_std"] == 0.3


def test_open_loop_protocol_plant_matches_linear_path():
    G = ddmrc.qtf([0, 0.4, 0.3], [1, -0.5, 0.06], 0.1)
    r = signals.prbs(5, 3)
    lin = plants.open_loop_experiment(LinearPlant(G), r, period=31)
    hid = plants.open_loop_experiment(HiddenPlant(G), r, period=31, warmup_periods=3)
    np.testing.assert_allclose(hid.y, lin.y, atol=1e-12)
    assert hid.Ts == 0.1
    # non-periodic: both start from rest
    rr = np.random.default_rng(0).standard_normal(80)
    np.testing.assert_allclose(plants.open_loop_experiment(HiddenPlant(G), rr).y,
                               plants.open_loop_experiment(LinearPlant(G), rr).y, atol=1e-12)


def test_open_loop_bad_input():
    p = LinearPlant(benchmarks.flexible_transmission())
    r = signals.prbs(5, 2)
    with pytest.raises(InputError, match="`r` is not periodic with period 31"):
        plants.open_loop_experiment(p, np.r_[r[:31], -r[:31]], period=31)
    with pytest.raises(InputError, match="not a whole number of periods"):
        plants.open_loop_experiment(p, r[:-1], period=31)
    with pytest.raises(InputError, match="`period`"):
        plants.open_loop_experiment(p, r, period=31.5)
    with pytest.raises(InputError, match="`r` contains NaN"):
        plants.open_loop_experiment(p, np.r_[r[:-1], np.nan])
    with pytest.raises(InputError, match="either `noise_std` or `snr`"):
        plants.open_loop_experiment(p, r, snr=10, noise_std=0.1)
    with pytest.raises(InputError, match="`snr`"):
        plants.open_loop_experiment(p, r, snr=0.0)
    with pytest.raises(InputError, match="`noise_std`"):
        plants.open_loop_experiment(p, r, noise_std=-0.1)
    unstable = LinearPlant(ddmrc.qtf([0, 1.0], [1.0, -1.2], 1))
    with pytest.raises(InputError, match="`plant` is unstable.*closed_loop_experiment"):
        plants.open_loop_experiment(unstable, r, period=31)


# --- closed loop ------------------------------------------------------------------------------

@given(G=stable_plants(), k=st.floats(-0.5, 0.5), integral=st.booleans())
def test_closed_loop_periodic_is_steady_state_of_the_loop(G, k, integral):
    Ks = ddmrc.qtf([k, 0.2 * k], [1.0, -1.0] if integral else [1.0], 1)
    assume(systems.is_stabilizing(G, Ks) and abs(k) > 1e-3)
    c = systems.characteristic_polynomial(G, Ks)
    assume(np.abs(np.roots(c)).max() < 0.95)
    r = signals.prbs(5, 2)
    exp = plants.closed_loop_experiment(LinearPlant(G), Ks, r, period=31)
    assert exp.closed_loop and exp.period == 31
    np.testing.assert_allclose(exp.u2, exp.u1 + r, atol=1e-12)
    # A_G y = B_G u2 and A_K u1 = -B_K y, as periodic (cyclic) convolutions of one period
    cyc = systems.lsim_periodic
    b, a = systems.qcoeffs(G)
    bk, ak = systems.qcoeffs(Ks)
    y, u1, u2 = exp.y[:31], exp.u1[:31], exp.u2[:31]
    np.testing.assert_allclose(cyc((a, [1.0]), y), cyc((b, [1.0]), u2), atol=1e-9)
    np.testing.assert_allclose(cyc((ak, [1.0]), u1), cyc((bk, [1.0]), -y), atol=1e-9)
    np.testing.assert_allclose(exp.y[31:], exp.y[:31], atol=1e-12)
    assert exp.info["controller"] is not None


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("with_reference", [False, True])
def test_closed_loop_linear_path_matches_sample_by_sample_loop(periodic, with_reference):
    G = ddmrc.qtf([0, 0.4, 0.3], [1, -0.5, 0.06], 1)
    Ks = ddmrc.qtf([0.3, -0.1], [1.0, -1.0], 1)                 # PI-like controller with an integrator
    r = signals.prbs(5, 3)
    ref = np.tile(np.r_[np.ones(15), -np.ones(16)], 3) if with_reference else None
    kw = dict(period=31) if periodic else {}
    lin = plants.closed_loop_experiment(LinearPlant(G), Ks, r, ref, **kw)
    hid = plants.closed_loop_experiment(HiddenPlant(G), Ks, r, ref, warmup_periods=4, **kw)
    np.testing.assert_allclose(hid.y, lin.y, atol=1e-9)
    np.testing.assert_allclose(hid.u1, lin.u1, atol=1e-9)
    np.testing.assert_allclose(hid.u2, lin.u2, atol=1e-9)


def test_closed_loop_noise_enters_through_the_sensitivity():
    G = ddmrc.qtf([0, 0.4, 0.3], [1, -0.5, 0.06], 1)
    Ks = ddmrc.qtf([0.3], [1.0], 1)
    r = np.random.default_rng(1).standard_normal(400)
    for plant in (LinearPlant(G), HiddenPlant(G)):
        exp = plants.closed_loop_experiment(plant, Ks, r, noise_std=0.1, seed=2)
        _, S = systems.closed_loop(G, Ks)
        sb, sa = systems.qcoeffs(S)
        noise_part = exp.y - exp.info["y0"]
        if isinstance(plant, LinearPlant):
            # the linear path runs the noise from a warm-up, so compare the recorded part only
            full = lfilter(sb, sa, exp.info["v"])
            np.testing.assert_allclose(noise_part[200:], full[200:], atol=1e-9)
        else:
            np.testing.assert_allclose(noise_part, lfilter(sb, sa, exp.info["v"]), atol=1e-10)
        assert np.isclose(np.std(exp.info["v"]), 0.1, rtol=0.15)


def test_closed_loop_snr_is_realised():
    G = benchmarks.flexible_transmission()
    Ks = ddmrc.qtf([0.05], [1.0], 1)
    exp = plants.closed_loop_experiment(LinearPlant(G), Ks, signals.prbs(9, 8), period=511, snr=10, seed=8)
    assert np.isclose(np.var(exp.info["y0"]) / np.var(exp.info["v"]), 10.0, rtol=0.1)


def test_closed_loop_bad_input():
    G = benchmarks.flexible_transmission()
    r = signals.prbs(5, 2)
    with pytest.raises(InputError, match="`controller` does not stabilise the plant"):
        plants.closed_loop_experiment(LinearPlant(G), ddmrc.qtf([5.0], [1.0], 1), r, period=31)
    with pytest.raises(InputError, match="algebraic loop"):
        plants.closed_loop_experiment(LinearPlant(ddmrc.qtf([1.0, 0.5], [1.0], 1)), ddmrc.qtf([0.1], [1], 1),
                                      r)
    with pytest.raises(InputError, match="`reference` must have the 62 samples"):
        plants.closed_loop_experiment(LinearPlant(G), ddmrc.qtf([0.1], [1.0], 1), r, np.ones(10))
    with pytest.raises(InputError, match="`reference` contains NaN"):
        plants.closed_loop_experiment(LinearPlant(G), ddmrc.qtf([0.1], [1.0], 1), r,
                                      np.r_[np.ones(61), np.nan])
    with pytest.raises(InputError, match="`controller` has dt=0.5"):
        plants.closed_loop_experiment(LinearPlant(G), ddmrc.qtf([0.1], [1.0], 0.5), r)
    with pytest.raises(InputError, match="`r` is not periodic"):
        plants.closed_loop_experiment(LinearPlant(G), ddmrc.qtf([0.1], [1.0], 1), np.r_[r[:31], -r[:31]],
                                      period=31)


def test_open_loop_integrating_plant_with_zero_mean_input():
    # T §3.6.3: an integrating plant in open loop, excited by a zero-mean PRBS
    G = ddmrc.qtf([0, 0.5], [1.0, -1.0], 1)
    r = signals.prbs(5, 2)
    r0 = r - r[:31].mean()
    exp = plants.open_loop_experiment(LinearPlant(G), r0, period=31)
    y = exp.y[:31]
    np.testing.assert_allclose(y - np.roll(y, 1), 0.5 * np.roll(r0[:31], 1), atol=1e-12)
    with pytest.raises(InputError, match="pole on the unit circle.*remove the mean"):
        plants.open_loop_experiment(LinearPlant(G), r, period=31)

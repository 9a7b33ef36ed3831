"""Tests of ddmrc.plants.linear: LinearPlant (plant protocol and whole-signal simulation) and LTIFilter."""

import numpy as np
import pytest
from helpers import stable_plants
from hypothesis import given
from hypothesis import strategies as st
from scipy.signal import lfilter

import ddmrc
from ddmrc import plants
from ddmrc.exceptions import InputError, InputTypeError
from ddmrc.plants import LinearPlant, LTIFilter


@given(G=stable_plants(), seed=st.integers(0, 2**32 - 1))
def test_step_protocol_matches_simulate(G, seed):
    u = np.random.default_rng(seed).standard_normal(60)
    p = LinearPlant(G)
    y = np.empty(u.size)
    y[0] = p.reset()
    for t in range(u.size - 1):
        y[t + 1] = p.step(u[t])
    np.testing.assert_allclose(y, p.simulate(u), atol=1e-12)
    # a reset starts again from zero state
    p.reset()
    assert p.step(u[0]) == pytest.approx(y[1], abs=1e-14)


def test_step_needs_strictly_proper_plant():
    p = LinearPlant(ddmrc.qtf([1.0, 0.5], [1.0, -0.5], 1))
    with pytest.raises(InputError, match="strictly proper"):
        p.step(1.0)
    # whole-signal simulation is fine
    np.testing.assert_allclose(p.simulate([1.0, 0.0]), [1.0, 1.0])


def test_noise_model_and_reproducibility():
    H = ddmrc.qtf([1.0, 0.5], [1.0, -0.5], 1)
    p = LinearPlant(ddmrc.qtf([0, 1.0], [1.0], 1), H=H, noise_std=0.3)
    v1 = p.noise(20_000, 7)
    v2 = p.noise(20_000, 7)
    np.testing.assert_array_equal(v1, v2)
    # stationary H e: variance s^2 ||H||_2^2, ||H||_2^2 = 1 + (1)^2/(1 - 0.25) for (1 + 0.5x)/(1 - 0.5x)
    h2 = ddmrc.systems.h2norm2([1.0, 0.5], [1.0, -0.5])
    assert np.isclose(np.var(v1), 0.09 * h2, rtol=0.05)
    # its filtered structure: e = H^-1 v is white
    e = lfilter([1.0, -0.5], [1.0, 0.5], v1)
    r1 = np.corrcoef(e[1:], e[:-1])[0, 1]
    assert abs(r1) < 0.03
    assert np.all(p.noise(5, 1, noise_std=0.0) == 0)


def test_measurement_noise_in_step_protocol():
    p = LinearPlant(ddmrc.qtf([0, 1.0], [1.0], 1), noise_std=0.5)
    ys = [p.reset(seed=3)] + [p.step(0.0) for _ in range(4999)]
    assert np.isclose(np.std(ys), 0.5, rtol=0.05)
    ys2 = [p.reset(seed=3)] + [p.step(0.0) for _ in range(4999)]
    np.testing.assert_array_equal(ys, ys2)


def test_linear_plant_bad_input():
    G = ddmrc.qtf([0, 1.0], [1.0, -0.5], 1)
    with pytest.raises(InputError, match="`H` is not stable"):
        LinearPlant(G, H=ddmrc.qtf([1.0], [1.0, -1.2], 1))
    with pytest.raises(InputError, match="`H` is not monic.*divide `H` by 2"):      # issue 15: T assumption A2
        LinearPlant(G, H=ddmrc.qtf([2.0, 0.5], [1.0, -0.5], 1))
    with pytest.raises(InputError, match="`H` has dt=0.5"):
        LinearPlant(G, H=ddmrc.qtf([1.0], [1.0, -0.2], 0.5))
    with pytest.raises(InputError, match="`noise_std`"):
        LinearPlant(G, noise_std=-1.0)
    with pytest.raises(InputTypeError, match="`G`"):
        LinearPlant([1.0, 2.0, 3.0])
    assert "noise_std=0.0" in repr(LinearPlant(G))
    assert LinearPlant(ddmrc.qtf([0, 1], [1], 0.01)).Ts == 0.01


def test_lti_filter_matches_lfilter(rng):
    b, a = [0.5, 0.2, -0.1], [1.0, -0.6, 0.08]
    f = LTIFilter(b, a)
    x = rng.standard_normal(50)
    np.testing.assert_allclose([f.step(v) for v in x], lfilter(b, a, x), atol=1e-13)
    f.reset()
    assert f.step(1.0) == pytest.approx(0.5)
    # from a transfer function, and a static gain
    g = LTIFilter.from_tf(ddmrc.qtf(b, a, 1))
    np.testing.assert_allclose([g.step(v) for v in x], lfilter(b, a, x), atol=1e-13)
    assert LTIFilter([2.0], [1.0]).step(3.0) == 6.0
    # a non-monic denominator is normalised
    h = LTIFilter([1.0], [2.0, -1.0])
    np.testing.assert_allclose([h.step(v) for v in x], lfilter([1.0], [2.0, -1.0], x), atol=1e-13)


def test_package_exports():
    assert plants.LinearPlant is LinearPlant and callable(plants.open_loop_experiment)

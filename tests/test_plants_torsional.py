"""Tests of ddmrc.plants.torsional: the PyBullet model of the ECP 205 torsional setup (T §3.6.3)."""

import pickle

import numpy as np
import pytest

import ddmrc
from ddmrc import plants, signals, structures, systems
from ddmrc.exceptions import InputError
from ddmrc.plants.torsional import TorsionalParameters, TorsionalPlant

TS = 0.06
# documented in the module docstring: natural frequencies of the shaft modes and amplitude peaks (rad/s)
MODES = (20.4, 43.9)
PEAKS = (19.9, 43.8)


def _detrend(y, period):
    """Remove the drift of an integrating plant's output: the mean displacement per period, as a ramp."""
    slope = np.mean(y[period:] - y[:-period]) / period
    yd = y - slope * np.arange(y.size)
    return yd - yd.mean()


@pytest.fixture(scope="module")
def frf():
    """FRF from a short open-loop experiment: zero-mean PRBS of 255 samples, 0.5 V, 2 periods after 1."""
    plant = TorsionalPlant()
    r = signals.prbs(8, periods=2, amplitude=0.5)
    r = r - r[:255].mean()
    exp = plants.open_loop_experiment(plant, r, period=255, seed=0, warmup_periods=1)
    w, H = signals.frf_periodic(exp.r, _detrend(exp.y, 255), 255)
    return w / TS, H, plant


def test_the_offset_makes_the_open_loop_drift():
    r = np.tile([0.5, -0.5], 50)                            # zero mean
    drift = []
    for off in (0.0, 0.005):
        p = TorsionalPlant(u_offset=off, torque_noise_std=0.0)
        p.reset()
        y = np.array([p.step(v) for v in r])
        drift.append(y[-1] - y[49])                         # over the last 50 samples (3 s)
    assert abs(drift[0]) < 0.5 and 3 < drift[1] < 6         # about 1.5 deg/s for 5 mV


def test_frf_shows_the_integrator(frf):
    w, H, _ = frf
    lo = w < 1.3                                            # lines 1..3: 0.41 .. 1.23 rad/s
    slope = np.polyfit(np.log10(w[lo]), 20 * np.log10(np.abs(H[lo])), 1)[0]
    assert -23 < slope < -17, f"{slope:.1f} dB/decade"


@pytest.mark.parametrize("i, band", [(0, (12.0, 30.0)), (1, (32.0, 52.0))])
def test_frf_shows_the_two_resonances(frf, i, band):
    w, H, plant = frf
    sel = (w > band[0]) & (w < band[1])
    mag = np.abs(H[sel])
    k = int(np.argmax(mag))
    w_pk = w[sel][k]
    assert abs(w_pk - PEAKS[i]) <= 0.05 * PEAKS[i]
    assert abs(w_pk - plant.modes()[0][i]) <= 0.05 * plant.modes()[0][i]
    assert 0 < k < mag.size - 1 and mag[k] > 1.2 * min(mag[0], mag[-1])      # a peak, not a band edge


def test_modes_and_sampled_model_are_as_documented():
    plant = TorsionalPlant()
    wn, zeta, real = plant.modes()
    np.testing.assert_allclose(wn, MODES, rtol=0.01)
    assert np.all(wn < np.pi / TS) and np.all(zeta < 0.15)
    assert abs(real[0]) < 1e-9                              # the integrator
    b, a = systems.qcoeffs(plant.linearized())
    assert systems.unit_root_multiplicity(a) == 1
    assert b[0] == 0 and b[1] != 0                          # one sample of delay (zero-order hold)
    z = np.roots(np.trim_zeros(b, "f"))
    assert np.all(np.abs(z.imag) < 1e-6) and np.all(z.real < 0)   # sampling zeros on the negative real axis
    assert np.sum(np.abs(z) > 1) == 2                       # not minimum phase (T assumes it is): see docs


def test_inertia_with_weights_at_9_cm_is_the_ecp_value():
    J = TorsionalParameters(weight_radius=(0.09, 0.09, 0.09)).inertia
    assert abs(J[0] - 0.0108) < 0.0002 and abs(J[1] - 0.0103) < 0.0002


def test_linearized_model_matches_the_frictionless_simulation():
    plant = TorsionalPlant(coulomb=(0, 0, 0), static=(0, 0, 0), encoder_counts=0, torque_noise_std=0.0, u_offset=0.0)
    r = signals.prbs(6, amplitude=0.5)
    r = r - r.mean()
    plant.reset()
    y = np.array([0.0] + [plant.step(v) for v in r[:-1]])
    y_lin = systems.lsim(plant.linearized(), r)
    assert np.max(np.abs(y - y_lin)) < 0.01 * np.ptp(y_lin)


def _step_gain(plant, K=0.01, ref=5.0, n=250):
    f = plants.LTIFilter([K], [1.0])
    y = plant.reset(seed=0)
    for _ in range(n):
        y = plant.step(f.step(ref - y))
    return y / ref


def test_static_friction_makes_the_static_gain_less_than_one():
    kw = dict(torque_noise_std=0.0, u_offset=0.0)
    assert _step_gain(TorsionalPlant(**kw)) < 0.9
    free = _step_gain(TorsionalPlant(coulomb=(0, 0, 0), static=(0, 0, 0), **kw))
    assert abs(free - 1) < 0.01                             # encoder quantisation: 0.0225 deg of 5 deg


def test_deterministic_for_a_given_seed():
    u = np.sin(np.arange(60) * 0.4)
    a, b = TorsionalPlant(), TorsionalPlant()

    def run(p, seed):
        p.reset(seed=seed)
        return np.array([p.step(v) for v in u])

    ya = run(a, 3)
    np.testing.assert_array_equal(ya, run(b, 3))
    np.testing.assert_array_equal(ya, run(a, 3))            # reset rebuilds the same world
    assert not np.array_equal(ya, run(a, 4))                # another torque disturbance


def test_experiments_run_on_it_unchanged():
    plant = TorsionalPlant()
    r = signals.prbs(5, periods=2, amplitude=0.5)
    r = r - r[:31].mean()
    e = plants.open_loop_experiment(plant, r, period=31, seed=1, warmup_periods=1)
    assert e.Ts == TS and e.n_periods == 2 and not e.closed_loop
    K = structures.fir(0, Ts=TS).controller([0.01])
    e2 = plants.closed_loop_experiment(plant, K, signals.prbs(5, 2, 0.3), period=31, seed=1, warmup_periods=1)
    assert e2.closed_loop and np.allclose(e2.u2, e2.u1 + e2.r)


def test_saturation_and_bad_input():
    plant = TorsionalPlant(torque_noise_std=0.0)
    plant.reset()
    y_big = [plant.step(100.0) for _ in range(3)]
    assert plant.n_saturated == 3
    plant.reset()
    np.testing.assert_array_equal(y_big, [plant.step(10.0) for _ in range(3)])
    with pytest.raises(InputError):
        plant.step(np.nan)
    with pytest.raises(InputError):
        TorsionalParameters(static=(0.001, 0.003, 0.003))   # below the Coulomb friction of disc 1
    with pytest.raises(InputError):
        TorsionalParameters(stiffness=(2.7,))
    with pytest.raises(InputError):
        TorsionalPlant(substeps=0)
    with pytest.raises(InputError):
        TorsionalParameters(u_offset=np.inf)


def test_render_and_pickle():
    plant = TorsionalPlant()
    img = plant.render(160, 120)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8 and img.std() > 10
    clone = pickle.loads(pickle.dumps(plant))
    assert clone.params == plant.params and clone.reset(seed=0) == 0.0
    assert isinstance(clone.linearized(), type(ddmrc.qtf([0, 1], [1], TS)))


def test_cached_lab_sessions(tmp_path):
    from ddmrc.plants import torsional
    r = signals.prbs(5, 2, amplitude=0.5)
    r = r - r[:31].mean()
    y = torsional.open_loop_run(r, period=31, seed=np.random.SeedSequence(0), memory=str(tmp_path))
    assert np.array_equal(y, torsional.open_loop_run(r, period=31, seed=0, memory=False))
    assert np.array_equal(y, torsional.open_loop_run(r, period=31, seed=0, memory=str(tmp_path)))
    yd, drift = torsional.remove_drift(y, 31)
    assert abs(yd.mean()) < 1e-9 and np.isfinite(drift)
    K = ddmrc.qtf([0.05, -0.04], [1, -1], 0.06)
    ref = signals.prbs(5, 3, amplitude=20.0)
    y, u, nsat = torsional.loop_run(K, ref, seed=1, memory=False)
    ok, env = torsional.bounded(y, ref, 31)
    assert np.all(np.isfinite(y)) and env.shape == (3,) and isinstance(ok, bool) and nsat >= 0
    y, u, nsat = torsional.loop_run(-10 * K, ref, seed=1, memory=False, limit=100.0)     # unstable: the limit trips
    k = int(np.argmax(np.isnan(y)))
    assert k > 0 and np.all(np.isnan(y[k:])) and np.all(u[k:] == 0) and not torsional.bounded(y, ref, 31)[0]
    with pytest.raises(InputError, match="Generator"):
        torsional.open_loop_run(r, period=31, seed=np.random.default_rng(0), memory=False)
    assert torsional.MODEL_VERSION.startswith("torsional-")

"""The one closed-loop routine, the PyBullet base and the cheap ``import ddmrc.plants``."""

import subprocess
import sys

import control
import numpy as np
import pytest

import ddmrc
from ddmrc import plants, signals
from ddmrc.exceptions import InputError
from ddmrc.plants import LinearPlant, LTIFilter, StateSpaceFilter, closed_loop, open_loop


def _plant():
    return LinearPlant(ddmrc.qtf([0, 0.5, 0.2], [1, -0.9], 1.0), noise_std=0.1)


def test_closed_loop_is_the_loop_of_fig_2_2():
    G = ddmrc.qtf([0, 0.5, 0.2], [1, -0.9], 1.0)
    K = ddmrc.qtf([0.4, -0.1], [1, -0.5], 1.0)
    r = signals.prbs(6, 2)
    ref = np.sin(np.arange(r.size) / 7)
    run = closed_loop(LinearPlant(G), K, r, ref)
    # the same loop by transfer functions: y = (G S) r + T ref
    S = control.feedback(1, G * K)
    y = control.forced_response(S * G, U=r).y[0] + control.forced_response(S * G * K, U=ref).y[0]
    assert run.stopped is None and np.allclose(run.y, y, atol=1e-10)
    yy, uu, steps = run
    assert steps == r.size and np.array_equal(uu, run.u)
    assert "complete" in repr(run)


def test_closed_loop_noise_seed_and_stop():
    K = ddmrc.qtf([0.3], [1], 1.0)
    r = signals.prbs(5, 2)
    a = closed_loop(_plant(), K, r, seed=3)
    b = closed_loop(_plant(), LTIFilter.from_tf(K), r, seed=np.random.default_rng(3))
    assert np.array_equal(a.y, b.y)
    v = np.full(r.size, 0.5)
    c = closed_loop(LinearPlant(_plant().G), K, r, noise=v)
    assert c.y[0] == 0.5
    unstable = closed_loop(LinearPlant(_plant().G), ddmrc.qtf([-5.0], [1], 1.0), np.ones(200), stop=100.0)
    assert unstable.stopped is not None and unstable.y.size == unstable.stopped + 1 == unstable.u.size
    assert abs(unstable.y[-1]) > 100
    with pytest.raises(InputError, match="reference"):
        closed_loop(_plant(), K, r, np.zeros(3))
    with pytest.raises(InputError, match="`n`"):
        closed_loop(_plant(), K)
    assert closed_loop(LinearPlant(_plant().G), K, n=5).y.size == 5


class _NanAt:
    """A plant whose measurement is nan at sample ``k`` (a sensor dropout)."""
    Ts = 1.0

    def __init__(self, k):
        self.k = k

    def reset(self, seed=None):
        self.t = 0
        return 0.0

    def step(self, u):
        self.t += 1
        return float("nan") if self.t == self.k else 0.5 * u


def test_closed_loop_stops_at_a_non_finite_measurement_when_a_limit_is_given():
    K = ddmrc.qtf([0.3], [1], 1.0)
    r = np.ones(20)
    run = closed_loop(_NanAt(5), K, r, stop=np.inf)           # no limit on the error, but nan is not an error
    assert run.stopped == 5 and np.isnan(run.y[-1]) and run.y.size == 6
    free = closed_loop(_NanAt(5), K, r)                       # without `stop` the loop runs on (nan propagates)
    assert free.stopped is None and free.y.size == 20


def test_state_space_controller_and_open_loop():
    K = ddmrc.qtf([0.4, -0.1], [1, -0.5], 1.0)
    Kss = control.tf2ss(K)
    r = signals.prbs(5, 1)
    a = closed_loop(LinearPlant(_plant().G), K, r)
    b = closed_loop(LinearPlant(_plant().G), Kss, r)
    assert np.allclose(a.y, b.y, atol=1e-12)
    f = plants.linear.step_filter(Kss)
    assert isinstance(f, StateSpaceFilter)
    f.step(1.0)
    f.reset()
    assert np.all(f.x == 0)
    y = open_loop(LinearPlant(_plant().G), r)
    assert np.allclose(y, _plant().simulate(r, noise_std=0.0))


def test_montecarlo_rng_is_the_one_seeding_rule():
    g = ddmrc.montecarlo.rng(5)
    assert ddmrc.montecarlo.rng(g) is g
    assert ddmrc.montecarlo.rng(np.random.SeedSequence(5)).normal() == np.random.default_rng(5).normal()


def test_import_plants_loads_neither_pybullet_nor_the_drawing_tools():
    code = ("import sys, ddmrc.plants; "
            "print(sorted(m for m in ('pybullet', 'schemdraw', 'ddmrc.plants.fammdd_diagrams', "
            "'ddmrc.plants.fammdd') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert plants.fammdd_diagrams.__name__ == "ddmrc.plants.fammdd_diagrams"     # still a submodule


def test_missing_pybullet_names_the_extra():
    code = ("import sys; sys.modules['pybullet'] = None\n"
            "from ddmrc.plants.torsional import TorsionalPlant\n"
            "from ddmrc.plants.fammdd import FammddRobot, FammddParameters\n"
            "FammddParameters().linkage_inertia()\n"
            "for cls in (TorsionalPlant, FammddRobot):\n"
            "    try:\n"
            "        cls()\n"
            "    except ImportError as e:\n"
            "        print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.count("pip install ddmrc[robots]") == 2

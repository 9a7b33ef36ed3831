"""Tests of ddmrc.plants.benchmarks: the plants and reference models of the thesis's examples."""

import numpy as np
from helpers import tf_response

from ddmrc import systems
from ddmrc.plants import benchmarks


def test_delay_plant_and_reference():
    G = benchmarks.delay_plant(Ts=0.5)
    assert G.dt == 0.5
    np.testing.assert_allclose(tf_response(G, [0.3]), np.exp(-0.3j))
    b, a = systems.qcoeffs(benchmarks.delay_reference())
    np.testing.assert_allclose(b, [0.95, 0.05])
    b, a = systems.qcoeffs(benchmarks.delay_reference(c=0.95))
    np.testing.assert_allclose(b, [0.95, 0.0475])
    assert systems.is_proper(benchmarks.delay_reference()) and not systems.is_strictly_proper(
        benchmarks.delay_reference())


def test_flexible_transmission_plants():
    for G in (benchmarks.flexible_transmission(), benchmarks.flexible_transmission_nmp()):
        assert systems.is_stable(G)
        b, a = systems.qcoeffs(G)
        assert b[:3].tolist() == [0, 0, 0]                     # three samples of delay
        assert a.size == 5
    b, _ = systems.qcoeffs(benchmarks.flexible_transmission_nmp())
    zeros = np.roots(np.trim_zeros(b, "f"))
    assert np.any(np.abs(zeros) > 1)                           # non-minimum phase (T §5.2.2)
    b, _ = systems.qcoeffs(benchmarks.flexible_transmission())
    np.testing.assert_allclose(b, [0, 0, 0, 0.7893])
    # two lightly damped resonances: poles close to the unit circle
    poles = np.roots(systems.qcoeffs(benchmarks.flexible_transmission())[1])
    assert np.all(np.abs(poles) > 0.9) and np.all(np.abs(poles) < 1)


def test_flexible_reference_has_unit_static_gain():
    M = benchmarks.flexible_reference()
    assert np.isclose(tf_response(M, [0.0])[0], 1.0)
    b, a = systems.qcoeffs(M)
    np.testing.assert_allclose(b, [0, 0, 0, (1 - 0.606) ** 2])
    np.testing.assert_allclose(a, [1, -2 * 0.606, 0.606 ** 2])
    n, _ = systems.one_minus(b, a)
    assert systems.unit_root_multiplicity(n) == 1

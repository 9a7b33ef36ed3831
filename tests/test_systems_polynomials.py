"""ddmrc.polynomials: the q^-1 polynomial helpers in one place, re-exported by ddmrc.systems."""

import numpy as np
import pytest

from ddmrc import polynomials, systems


@pytest.mark.parametrize("name", polynomials.__all__)
def test_systems_reexports_the_same_objects(name):
    if hasattr(systems, name):
        assert getattr(systems, name) is getattr(polynomials, name)


def test_trim_polyval_roots():
    np.testing.assert_array_equal(polynomials.trim_q([1.0, -0.5, 0.0, 0.0]), [1.0, -0.5])
    np.testing.assert_array_equal(polynomials.trim_q([0.0, 0.0]), [0.0])
    np.testing.assert_allclose(polynomials.polyval_q([1.0, -0.5], [0.0, np.pi]), [0.5, 1.5])
    np.testing.assert_allclose(sorted(polynomials.roots_q([1.0, -1.5, 0.5, 0.0])), [0.5, 1.0])
    assert polynomials.roots_q([2.0]).size == 0


def test_divides():
    q = polynomials.polymul([1.0, -1.0], [1.0, -0.5])
    np.testing.assert_allclose(polynomials.divides([1.0, -1.0], q), [1.0, -0.5])
    assert polynomials.divides([1.0, -0.2], q) is None


def test_lcm():
    a, b = [1.0, -1.0], polynomials.polymul([1.0, -1.0], [1.0, -0.5])
    np.testing.assert_allclose(polynomials.lcm(a, b), b, atol=1e-12)          # a divides b
    np.testing.assert_allclose(polynomials.lcm(a, [1.0, 0.5]), polynomials.polymul(a, [1.0, 0.5]), atol=1e-12)
    assert polynomials.unit_root_multiplicity(polynomials.lcm(a, a)) == 1    # a common root counts once

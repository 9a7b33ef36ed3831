"""Test helpers shared by several test modules: hypothesis strategies and small utilities.

Everything here is independent of the code under test where that matters: frequency responses
are taken from python-control (``sys(z)``), polynomials from numpy.
"""

import control
import numpy as np
from hypothesis import strategies as st


def poly_from_roots(roots):
    """q^-1 coefficients of prod_i (1 - p_i q^-1) (real for conjugate-closed root sets)."""
    return np.real(np.poly(np.asarray(roots, dtype=complex))) if len(roots) else np.ones(1)


def tf_response(sys, w):
    """Frequency response of a discrete control.TransferFunction at w (rad/sample), by python-control."""
    return np.asarray(sys(np.exp(1j * np.asarray(w, dtype=float)), warn_infinite=False)).reshape(-1)


def lfilter_tf(sys, x):
    """Filter x with a discrete control.TransferFunction (scipy, from its z-coefficients)."""
    from scipy.signal import lfilter
    num = np.asarray(sys.num[0][0], dtype=float)
    den = np.asarray(sys.den[0][0], dtype=float)
    # z-polynomials of equal degree n are q^-1 polynomials after padding the shorter one in front
    n = max(num.size, den.size)
    num = np.pad(num, (n - num.size, 0))
    den = np.pad(den, (n - den.size, 0))
    return lfilter(num, den, x)


def max_root(p):
    """Largest root modulus of a q^-1 polynomial (0 for constants)."""
    p = np.trim_zeros(np.asarray(p, dtype=float), "b")
    return float(np.max(np.abs(np.roots(p)))) if p.size > 1 else 0.0


@st.composite
def stable_polys(draw, max_real=2, radius=0.8, allow_complex=True):
    """Monic stable q^-1 polynomial: up to ``max_real`` real roots and at most one complex pair."""
    roots = draw(st.lists(st.floats(-radius, radius), min_size=0, max_size=max_real))
    if allow_complex and draw(st.booleans()):
        rad = draw(st.floats(0.2, radius))
        th = draw(st.floats(0.3, 2.8))
        roots = list(roots) + [rad * np.exp(1j * th), rad * np.exp(-1j * th)]
    return np.trim_zeros(poly_from_roots(roots), "b")      # roots at 0 are no poles in q^-1 form


@st.composite
def coefficient_vectors(draw, min_size=1, max_size=3, low=0.2, high=2.0):
    """Coefficients with magnitudes in [low, high] and random signs (bounded away from zero)."""
    n = draw(st.integers(min_size, max_size))
    mags = draw(st.lists(st.floats(low, high), min_size=n, max_size=n))
    signs = draw(st.lists(st.sampled_from([-1.0, 1.0]), min_size=n, max_size=n))
    return np.array(mags) * np.array(signs)


@st.composite
def stable_plants(draw, Ts=1.0, max_delay=2):
    """Strictly proper stable plant ``q^-d B(q^-1) / A(q^-1)`` with its zeros away from the unit circle."""
    a = draw(stable_polys())
    d = draw(st.integers(1, max_delay))
    b = draw(coefficient_vectors(1, 2))
    z = np.roots(b) if b.size > 1 else np.zeros(0)
    if z.size and np.any(np.abs(np.abs(z) - 1) < 0.15):
        b = b[:1]                              # drop a zero too close to the unit circle
    num = np.concatenate([np.zeros(d), b])
    return control.tf(np.pad(num, (0, max(0, a.size - num.size))),
                      np.pad(a, (0, max(0, num.size - a.size))), Ts)

"""Polynomials in the backward shift q^-1: evaluate on a grid, roots, trim, products, sums, unit roots.

Every operator of the thesis is a ratio of polynomials in ``q^-1``; ddmrc stores such a polynomial as
its coefficient array in ascending powers (``[1, -0.5]`` is ``1 - 0.5 q^-1``). This module is the one
place for their arithmetic; :mod:`ddmrc.systems` builds transfer functions on it (and re-exports these
names, so ``ddmrc.systems.polymul`` keeps working).

Examples
--------
>>> from ddmrc.polynomials import polymul, roots_q, unit_root_multiplicity
>>> p = polymul([1, -1], [1, -0.5])                  # (1 - q^-1)(1 - 0.5 q^-1)
>>> p.tolist(), sorted(roots_q(p).tolist()), unit_root_multiplicity(p)
([1.0, -1.5, 0.5], [0.5, 1.0], 1)
"""

import numpy as np
from numpy.polynomial import polynomial as _P

__all__ = ["trim_q", "polyval_q", "roots_q", "polymul", "polyadd", "divides", "lcm", "unit_root_multiplicity",
           "remove_unit_roots"]


def trim_q(p):
    """Drop the trailing zero coefficients of a q^-1 polynomial.

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of q^-1.

    Returns
    -------
    ndarray
        A float copy of ``p`` up to its last nonzero coefficient (``[0.]`` for the zero polynomial).

    Notes
    -----
    Not in T: the canonical form in which ddmrc compares and stores q^-1 coefficients (T writes every
    operator as a ratio of polynomials in q^-1, e.g. the plants of §3.6).
    """
    p = np.asarray(p, dtype=float)
    nz = np.flatnonzero(p)
    return p[: nz[-1] + 1].copy() if nz.size else np.zeros(1)


def polyval_q(p, w):
    """Evaluate the q^-1 polynomial ``p`` at ``q^-1 = e^{-jw}``.

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of q^-1.
    w : array_like
        Frequencies in rad/sample.

    Returns
    -------
    ndarray of complex
        ``p(e^{-jw})``, one value per frequency.

    Notes
    -----
    The frequency responses of T (``B(e^{-jw}) / A(e^{-jw})``, e.g. ``Delta(rho)`` on the constraint
    frequencies of (3.10)) are ratios of such values.
    """
    z1 = np.exp(-1j * np.asarray(w, dtype=float))
    return np.polyval(np.asarray(p)[::-1], z1)


def roots_q(p):
    """Roots in z of the q^-1 polynomial ``p`` (``z^n p(z^-1)`` has the coefficients of ``p``, descending).

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of q^-1 (trailing zeros are dropped first).

    Returns
    -------
    ndarray
        The ``n`` roots in z (empty for a constant).

    Notes
    -----
    A system is stable when the roots of its denominator lie inside the unit circle (T §3.2).
    """
    p = trim_q(p)
    return np.roots(p) if p.size > 1 else np.zeros(0)


def polymul(*polys):
    """Product of polynomials in q^-1.

    Parameters
    ----------
    *polys : array_like
        Coefficient arrays in ascending powers of q^-1.

    Returns
    -------
    ndarray
        Coefficients of the product (``[1.]`` for no argument).

    Notes
    -----
    Not in T: polynomial arithmetic for the uncancelled closed-loop polynomials (:func:`closed_loop`).
    """
    out = np.ones(1)
    for p in polys:
        out = np.convolve(out, np.asarray(p, dtype=float))
    return out


def polyadd(p, q):
    """Sum of two polynomials in q^-1.

    Parameters
    ----------
    p, q : array_like
        Coefficient arrays in ascending powers of q^-1 (of any lengths).

    Returns
    -------
    ndarray
        Coefficients of ``p + q``, as long as the longer one.

    Notes
    -----
    Not in T: polynomial arithmetic (see :func:`polymul`).
    """
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    n = max(p.size, q.size)
    return np.pad(p, (0, n - p.size)) + np.pad(q, (0, n - q.size))


def divides(p, q, tol=1e-9):
    """Quotient ``q / p`` of q^-1 polynomials if ``p`` divides ``q`` (to ``tol``), else None.

    Parameters
    ----------
    p, q : array_like
        Coefficients in ascending powers of q^-1.
    tol : float, optional
        Largest remainder coefficient, relative to ``max(1, max|q|)``, that still counts as zero.

    Returns
    -------
    ndarray or None
        The coefficients of ``q / p``, or None when ``p`` does not divide ``q``.

    Notes
    -----
    Not in T: finds the fixed factors that a structure's denominator shares with a basis function
    (:func:`ddmrc.structures.from_basis`) or with the reference model.
    """
    quo, rem = _P.polydiv(np.asarray(q, dtype=float), np.asarray(p, dtype=float))
    if rem.size and np.abs(rem).max() > tol * max(1.0, np.abs(q).max()):
        return None
    return trim_q(quo)


def lcm(a, b):
    """Least common multiple of two monic q^-1 polynomials, from their roots (poles) matched with multiplicity.

    Parameters
    ----------
    a, b : array_like
        Monic coefficient arrays in ascending powers of q^-1.

    Returns
    -------
    ndarray
        The monic least common multiple; roots within ``1e-6`` of 1 or -1 are set to exactly 1 or -1.

    Notes
    -----
    Not in T: the common denominator of a list of basis functions (:func:`ddmrc.structures.from_basis`),
    with the integrators (roots at 1, T §3.2) kept exact.
    """
    ra, rb = list(np.roots(a)), np.roots(b)
    used = np.zeros(len(ra), bool)
    extra = []
    for p in rb:
        d = np.array([abs(p - x) if not u else np.inf for x, u in zip(ra, used)]) if ra else np.zeros(0)
        if d.size and d.min() <= 1e-6 * max(1.0, abs(p)):
            used[int(np.argmin(d))] = True
        else:
            extra.append(p)
    roots = np.array(ra + extra, dtype=complex)
    for target in (1.0, -1.0):                   # keep the roots that matter most exact
        roots[np.abs(roots - target) <= 1e-6] = target
    return np.real(np.poly(roots))


def unit_root_multiplicity(p, tol=1e-9):
    """Number of roots of the q^-1 polynomial ``p`` at q = 1 (factors ``1 - q^-1``).

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of q^-1.
    tol : float, optional
        Relative tolerance on ``|p(1)|`` (scaled by the largest coefficient and the length).

    Returns
    -------
    int
        The multiplicity of the root at 1.

    Notes
    -----
    Counts integrators.  With ``n_i`` integrators in the loop ``K G``, T §3.2 needs ``1 - M`` to
    have ``n_z >= n_i`` zeros at 1 for ``Delta(rho)`` (Theorem 3.1) to be stable; the stability
    modules compare the two counts.
    """
    p = trim_q(p)
    m = 0
    scale = max(np.abs(p).max(), 1.0)
    while p.size > 1 and abs(p.sum()) <= tol * scale * p.size:
        p, _ = _deflate(p)
        m += 1
    return m


def _deflate(p):
    """Divide ``p`` by ``1 - q^-1``; returns (quotient, remainder)."""
    # p(x) = (1 - x) c(x): c_k = sum_{i<=k} p_i
    c = np.cumsum(p)
    return c[:-1], c[-1]


def remove_unit_roots(p, m):
    """Divide the q^-1 polynomial ``p`` by ``(1 - q^-1)^m``.

    Parameters
    ----------
    p : array_like
        Coefficients in ascending powers of q^-1; it must have (at least) ``m`` roots at 1.
    m : int
        Number of factors ``1 - q^-1`` to remove.

    Returns
    -------
    ndarray
        The quotient; the remainder, zero when the roots are there, is dropped without a check.

    Notes
    -----
    Cancels integrators against the zeros at 1 of ``1 - M``, the cancellation that T §3.2 relies
    on for ``Delta(rho)`` to be stable when ``K(rho)`` has an integrator (see
    :func:`unit_root_multiplicity`).
    """
    p = trim_q(p)
    for _ in range(m):
        p, _ = _deflate(p)
    return p

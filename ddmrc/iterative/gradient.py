"""The gradient filters of IFT: ``(1/C) dC/drho`` and ``dC/drho`` applied to measured signals (B §2.1).

Filtering with exact handling of delays (``1/C`` of a strictly proper ``C`` is an advance), and the
admissibility test of an iterate (stable gradient filters, B §2.2 condition C2).
"""

import numpy as np
from scipy.signal import lfilter

from ..polynomials import polymul, roots_q, trim_q
from .parameterisations import Rational
from .runner import MARGIN

__all__ = []


def _lead_zeros(p):
    nz = np.flatnonzero(np.asarray(p) != 0)
    return int(nz[0]) if nz.size else len(p)


def filt(b, dens, x):
    """``b / prod(dens)`` applied to ``x`` from rest; a net advance shifts the result left (zeros at the end)."""
    b = trim_q(b)
    db = _lead_zeros(b)
    if db >= b.size:
        return np.zeros_like(x)
    y = lfilter(b[db:], [1.0], x)
    shift = db
    for a in dens:
        a = trim_q(a)
        da = _lead_zeros(a)
        y = lfilter([1.0], a[da:], y)
        shift -= da
    if shift > 0:
        y = np.concatenate([np.zeros(shift), y[:-shift]])
    elif shift < 0:
        y = np.concatenate([y[-shift:], np.zeros(-shift)])
    return y


def _per_parameter(n, dn, dd, x, num_term, den_term):
    """``num_term(dn_j) - den_term(dd_j)`` for every j, shape (n, len(x)); a zero row contributes nothing."""
    out = np.zeros((n, x.size))
    for j in range(n):
        if np.any(dn[j]):
            out[j] += num_term(dn[j])
        if np.any(dd[j]):
            out[j] -= den_term(dd[j])
    return out


def deriv(C, rho, x):
    """``dC/drho_j x`` for every j, shape (n, len(x))."""
    b, a = C.coeffs(rho)
    return _per_parameter(C.n_params, C.dnum(rho), C.dden(rho), x, lambda n: filt(n, [a], x),
                          lambda d: filt(polymul(b, d), [a, a], x))


def rel_deriv(C, rho, x):
    """``(1/C) dC/drho_j x = (n_j/N - d_j/D) x`` for every j (B §2.1, 1-DOF)."""
    b, a = C.coeffs(rho)
    return _per_parameter(C.n_params, C.dnum(rho), C.dden(rho), x, lambda n: filt(n, [b], x),
                          lambda d: filt(d, [a], x))


def _same_den(Cr, Cy):
    if Cr is Cy:
        return True
    return (isinstance(Cr, Rational) and isinstance(Cy, Rational) and np.array_equal(Cr.den0, Cy.den0)
            and np.array_equal(Cr.den, Cy.den))


def cross_deriv(Cr, Cy, rho, x):
    """``(1/C_r) dC_y/drho_j x`` for every j (B §2.1, 2-DOF)."""
    br, ar = Cr.coeffs(rho)
    by, ay = Cy.coeffs(rho)
    dn, dd = Cy.dnum(rho), Cy.dden(rho)
    if _same_den(Cr, Cy):              # (1/C_r) dC_y = n_yj/N_r - N_y d_j/(N_r D)
        return _per_parameter(Cr.n_params, dn, dd, x, lambda n: filt(n, [br], x),
                              lambda d: filt(polymul(by, d), [br, ay], x))
    z = filt(ar, [br], x)             # (D_r/N_r) x, then dC_y = (n_yj D_y - N_y d_yj)/D_y^2
    return _per_parameter(Cr.n_params, dn, dd, x, lambda n: filt(n, [ay], z),
                          lambda d: filt(polymul(by, d), [ay, ay], z))


def _max_root(p):
    p = trim_q(p)
    p = p[_lead_zeros(p):]
    r = roots_q(p) if p.size > 1 else np.zeros(0)
    return float(np.max(np.abs(r))) if r.size else 0.0


def admissible(C_inv, Cs, rho):
    """None if the gradient filters at ``rho`` are stable, else the reason (B §2.2, C2).

    ``C_inv`` is the controller inverted by the gradient filters (``C`` for 1-DOF, ``C_r`` for
    2-DOF): its numerator must be minimum phase, with its zeros at least ``MARGIN`` inside the unit
    circle.  Every denominator must have its roots inside the
    unit circle or at 1 (integrators).
    """
    if C_inv is not None:
        b, _ = C_inv.coeffs(rho)
        lead = b[C_inv.num_delay] if b.size > C_inv.num_delay else 0.0
        if lead == 0 or _max_root(b) >= 1 - MARGIN:
            return ("the controller has zeros on or outside the unit circle, so the gradient filter 1/C is "
                    "unstable (B §2.2, condition C2)")
    for C in Cs:
        _, a = C.coeffs(rho)
        if a[0] == 0:
            return "the controller denominator has a zero q^0 coefficient (not causal)"
        r = roots_q(trim_q(a))
        if r.size and np.any((np.abs(r) > 1 + 1e-9) | ((np.abs(r) > 1 - 1e-9) & (np.abs(r - 1) > 1e-6))):
            return "the controller has poles outside the unit circle (B §2.2, condition C2)"
    return None


# ------------------------------------------------------------------------------------------------
# experiments on a plant: u = w - C_y (y + d) ... measured y includes the output disturbance d

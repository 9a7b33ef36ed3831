"""Exact evaluation of a controller on a known linear plant.

For simulated plants the truth is known, so the achieved closed loop can be judged exactly:
internal stability, ``T`` and ``S`` on a frequency grid, the approximate criterion ``J(rho)``
(T (2.6)), the model reference criterion ``J_mr`` (T (2.1)) and the stability measure
``delta(rho) = ||Ms - K(1 - Ms) G||_inf`` of Theorem 3.1.  Products such as ``K(1 - M)`` are formed
with exact cancellation of the factors ``1 - q^-1`` (integrators against zeros at 1).
"""

from dataclasses import dataclass

import numpy as np

from .systems import (
    _roots_q,
    as_tf,
    closed_loop,
    freqresp,
    h2norm2,
    hinfnorm,
    is_stabilizing,
    one_minus,
    polyadd,
    polymul,
    qcoeffs,
    remove_unit_roots,
    unit_root_multiplicity,
)

__all__ = ["Evaluation", "evaluate", "criterion_J", "criterion_Jmr", "delta", "achieved"]


def _split_delay(p):
    """``p = q^-d p'`` with ``p'_0 != 0``: returns ``(d, p')`` (``p`` trimmed of trailing zeros)."""
    p = np.trim_zeros(np.asarray(p, dtype=float), "b")
    if p.size == 0:
        return 0, np.zeros(1)
    d = int(np.flatnonzero(p)[0])
    return d, p[d:]


def _from_roots(lead, roots):
    """``lead * prod_i (1 - r_i q^-1)`` (real coefficients; the roots come in conjugate pairs)."""
    return lead * np.real(np.poly(roots)) if len(roots) else np.array([float(lead)])


def _cancel(num, den, tol=1e-7):
    """Cancel common factors of ``num/den``: exactly at q = 1, then numerically matching roots.

    Products such as ``(1 - Ms) G`` with an unstable plant contain the unstable poles of ``G`` in
    both polynomials (T §3.3: ``(1 - Ms) G`` is stable); without the cancellation the product would
    look unstable.  Roots closer than ``tol`` (relative) are taken as common.
    """
    m = min(unit_root_multiplicity(num), unit_root_multiplicity(den))
    num, den = remove_unit_roots(num, m), remove_unit_roots(den, m)
    dn, pn = _split_delay(num)
    dd, pd = _split_delay(den)
    if not np.any(pn) or pn.size == 1 or pd.size == 1:
        return num, den
    try:
        with np.errstate(all="ignore"):
            rn = np.roots(pn / np.abs(pn).max())            # scaled: the roots do not change
            rd = np.roots(pd / np.abs(pd).max())
    except np.linalg.LinAlgError:                          # overflow (a tiny leading coefficient)
        return num, den
    if not (np.all(np.isfinite(rn)) and np.all(np.isfinite(rd))):
        return num, den
    rn, rd = list(rn), list(rd)
    keep_d = []
    for r in rd:
        if rn:
            dist = np.abs(np.asarray(rn) - r)
            i = int(np.argmin(dist))
            if dist[i] <= tol * max(1.0, abs(r)):
                rn.pop(i)
                continue
        keep_d.append(r)
    if len(keep_d) == len(rd):
        return num, den
    # rebuild; a common delay is cancelled too (q^-dn / q^-dd)
    c = min(dn, dd)
    num = np.concatenate([np.zeros(dn - c), _from_roots(pn[0], rn)])
    den = np.concatenate([np.zeros(dd - c), _from_roots(pd[0], keep_d)])
    return num, den


def _mul(*rats):
    n = polymul(*[r[0] for r in rats])
    d = polymul(*[r[1] for r in rats])
    return _cancel(n, d)


def _sub(a, b):
    n = polyadd(polymul(a[0], b[1]), -polymul(b[0], a[1]))
    return _cancel(n, polymul(a[1], b[1]))


def _stable_den(d):
    r = _roots_q(d)
    return bool(np.all(np.abs(r) < 1 - 1e-10)) if r.size else True


def _rat(sys, Ts=None, name="system"):
    return qcoeffs(as_tf(sys, Ts, name))


def _delta_tf(Ms, G, K):
    ms = _rat(Ms, name="Ms")
    one = one_minus(*ms)
    return _sub(ms, _mul(_rat(K, name="K"), one, _rat(G, name="G")))


def criterion_J(G, M, K, F=None):
    """Approximate model reference criterion (2.6) ``||F(1 - M)(M - K(1 - M)G)||_2^2``.

    ``inf`` when the error filter is unstable (e.g. an integrator in ``K`` without a zero of
    ``1 - M`` at 1).
    """
    m = _rat(M, name="M")
    one = one_minus(*m)
    err = _sub(m, _mul(_rat(K, name="K"), one, _rat(G, name="G")))
    f = (np.ones(1), np.ones(1)) if F is None else _rat(F, name="F")
    n, d = _mul(f, one, err)
    if not _stable_den(d):
        return np.inf
    return h2norm2(n, d)


def criterion_Jmr(G, M, K, F=None):
    """Model reference criterion (2.1) ``||F(M - KG/(1 + KG))||_2^2`` (``inf`` if ``K`` does not stabilise ``G``)."""
    if not is_stabilizing(G, K):
        return np.inf
    T, _ = closed_loop(as_tf(G), as_tf(K))
    f = (np.ones(1), np.ones(1)) if F is None else _rat(F, name="F")
    n, d = _mul(f, _sub(_rat(M, name="M"), qcoeffs(T)))
    return h2norm2(n, d)


def delta(Ms, G, K, n=1 << 14):
    """``delta = ||Ms - K(1 - Ms)G||_inf`` of Theorem 3.1 and the peak frequency (rad/sample).

    Returns ``(inf, nan)`` if ``Delta`` is unstable (Condition 1 of Theorem 3.1 fails).
    """
    num, den = _delta_tf(Ms, G, K)
    if not _stable_den(den):
        return np.inf, np.nan
    return hinfnorm((num, den), n)


def achieved(G, K, w):
    """Achieved ``T(e^{jw})`` and ``S(e^{jw})`` at ``w`` (rad/sample)."""
    T, S = closed_loop(as_tf(G), as_tf(K))
    return freqresp(T, w), freqresp(S, w)


@dataclass
class Evaluation:
    """Exact properties of a controller on a known plant (see :func:`evaluate`)."""

    stable: bool
    J: float
    J_mr: float
    delta: float
    delta_w: float
    w: np.ndarray
    T: np.ndarray
    S: np.ndarray

    def __repr__(self):
        return (f"Evaluation(stable={self.stable}, J={self.J:.4g}, J_mr={self.J_mr:.4g}, "
                f"delta={self.delta:.4g})")


def evaluate(G, M, K, *, Ms=None, F=None, w=None):
    """Evaluate ``K`` on the plant ``G`` against the reference model ``M``.

    Parameters
    ----------
    G, M, K : control.TransferFunction
    Ms : control.TransferFunction, optional
        Model of the stability condition (default ``M``).
    F : control.TransferFunction, optional
        Weight of the criteria.
    w : array_like, optional
        Frequencies (rad/sample) of ``T`` and ``S``; default 500 log-spaced points up to pi.
    """
    w = np.logspace(-3, np.log10(np.pi), 500) if w is None else np.asarray(w, dtype=float)
    st = is_stabilizing(as_tf(G), as_tf(K))
    T, S = achieved(G, K, w)
    d, dw = delta(M if Ms is None else Ms, G, K)
    return Evaluation(st, criterion_J(G, M, K, F), criterion_Jmr(G, M, K, F), d, dw, w, T, S)

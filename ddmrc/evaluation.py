"""Exact evaluation of a controller on a known linear plant.

For simulated plants the truth is known, so the achieved closed loop can be judged exactly:
internal stability, ``T`` and ``S`` on a frequency grid, the approximate criterion ``J(rho)``
(T (2.6)), the model reference criterion ``J_mr`` (T (2.1)) and the stability measure
``delta(rho) = ||Ms - K(1 - Ms) G||_inf`` of Theorem 3.1.  Products such as ``K(1 - M)`` are formed
with exact cancellation of the factors ``1 - q^-1`` (integrators against zeros at 1).
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .exceptions import InputError
from .plotting import mag_db, new_axes, thesis_context
from .signals import frf_periodic
from .systems import (
    as_tf,
    closed_loop,
    freqresp,
    is_stabilizing,
    one_minus,
    polyadd,
    polymul,
    polyval_q,
    qcoeffs,
    remove_unit_roots,
    roots_q,
)

__all__ = ["Evaluation", "evaluate", "cancel_common_factors", "criterion_J", "criterion_Jmr", "delta", "achieved",
           "measured_T", "jmr_hat"]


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


def _exact_unit_factors(p, tol=1e-10):
    """Number of exact factors ``1 - q^-1`` of ``p``, with a test strict enough for clustered roots.

    :func:`ddmrc.systems.unit_root_multiplicity` accepts ``|p(1)| <= 1e-9 max|p| len(p)``; a product of
    closed-loop polynomials with several poles near 1 (a slow closed loop around a double integrator)
    has a small but nonzero value at 1 that passes that test, and deflating a root that is not there
    corrupts the polynomial.  Here the remainder of each deflation must be below ``tol`` times
    ``sum |p|``, the size of ``|p(e^{jw})|`` (a structural factor ``1 - q^-1`` leaves a rounding-level
    remainder, ~1e-16 relative).
    """
    p = np.trim_zeros(np.asarray(p, dtype=float), "b")
    if p.size == 0:
        return 0
    scale = np.abs(p).sum()
    m = 0
    while p.size > 1 and abs(p.sum()) <= tol * scale:
        p = np.cumsum(p)[:-1]
        m += 1
    return m


def _divide(p, f, tol=1e-10):
    """Quotient of the q^-1 polynomial ``p`` by ``f`` (``f[0] = 1``), or None if ``f`` does not divide ``p``.

    Long division in powers of z (``np.polydiv`` on the coefficients read as descending powers of z);
    the remainder must be negligible relative to ``p``.
    """
    quo, rem = np.polydiv(p, f)
    if rem.size and np.max(np.abs(rem)) > tol * np.max(np.abs(p)):
        return None
    return quo


def cancel_common_factors(num, den, tol=1e-7, unit=True):
    """Cancel the common factors of ``num/den``: exactly at q = 1, then numerically matching roots.

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator in powers of q^-1.
    tol : float, optional
        Roots of ``num`` and ``den`` closer than ``tol`` (relative) are taken as common.
    unit : bool, optional
        First cancel the common factors ``1 - q^-1`` exactly, counted with a remainder test relative
        to ``sum |p|`` (stricter than :func:`ddmrc.systems.unit_root_multiplicity`, so that a cluster
        of roots near 1 is not taken for a root at 1).

    Returns
    -------
    num, den : ndarray
        The polynomials with the common factor (real: complex roots in conjugate pairs) and a common
        delay divided out; unchanged when nothing is common or the division is not exact.

    Notes
    -----
    Products such as ``(1 - Ms) G`` with an unstable plant contain the unstable poles of ``G`` in
    both polynomials (T §3.3: ``(1 - Ms) G`` is stable); without the cancellation the product would
    look unstable.  The common factor is divided out of both polynomials; the polynomials are not
    rebuilt from their computed roots, which for clustered roots (poles near 1, resonances) are far
    less accurate than the coefficients.  Not the validation's removal of a known number of
    integrators: this finds what is common.
    """
    if unit:
        m = min(_exact_unit_factors(num), _exact_unit_factors(den))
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
    rn = list(rn)
    common = []
    for r in rd:
        if rn:
            dist = np.abs(np.asarray(rn) - r)
            i = int(np.argmin(dist))
            if dist[i] <= tol * max(1.0, abs(r)):
                common.append(r)
                rn.pop(i)
    if not common:
        return num, den
    # a complex root is cancelled only with its conjugate, so that the common factor is real
    common = np.asarray(common)
    cplx = np.abs(common.imag) > 1e-12 * np.maximum(1.0, np.abs(common))
    real = common[~cplx].real
    upper = common[cplx & (common.imag > 0)]
    lower = common[cplx & (common.imag < 0)]
    pairs = [z for z in upper if lower.size and np.min(np.abs(lower - np.conj(z))) <= tol * max(1.0, abs(z))]
    f = np.real(np.poly(np.concatenate([real, pairs, np.conj(pairs)]))) if (real.size or pairs) else None
    if f is None:
        return num, den
    qn, qd = _divide(pn, f), _divide(pd, f)
    if qn is None or qd is None:
        return num, den
    # rebuild; a common delay is cancelled too (q^-dn / q^-dd)
    c = min(dn, dd)
    num = np.concatenate([np.zeros(dn - c), qn])
    den = np.concatenate([np.zeros(dd - c), qd])
    return num, den


def _strip_unit(p):
    """``p = (1 - q^-1)^m p'``: returns ``(p', m)``."""
    m = _exact_unit_factors(p)
    return remove_unit_roots(p, m), m


def _times_unit(p, k):
    """``p (1 - q^-1)^k``."""
    for _ in range(k):
        p = np.convolve(p, [1.0, -1.0])
    return p


def _mul(*rats):
    # the factors 1 - q^-1 are counted on each factor (low degree, well conditioned) and cancelled
    # exactly; a product of several polynomials with roots near 1 can look as if it had one at 1
    e, ns, ds = 0, [], []
    for num, den in rats:
        num, mn = _strip_unit(num)
        den, md = _strip_unit(den)
        e += mn - md
        ns.append(num)
        ds.append(den)
    n, d = cancel_common_factors(polymul(*ns), polymul(*ds), unit=False)
    return (_times_unit(n, e), d) if e >= 0 else (n, _times_unit(d, -e))


def _sub(a, b):
    a1, ka = _strip_unit(a[1])
    b1, kb = _strip_unit(b[1])
    k = max(ka, kb)
    # common denominator: the larger one when it contains the other (e.g. Ms - K(1 - Ms)G, both over the
    # closed-loop polynomial), else the product; a product of two copies of a polynomial with clustered
    # roots is ill conditioned, and numerical root matching does not find the copies' roots equal
    qb = _divide(b1, a1) if b1.size >= a1.size else None
    qa = _divide(a1, b1) if qb is None and a1.size >= b1.size else None
    if qb is not None:
        fa, fb, d = qb, np.ones(1), b1
    elif qa is not None:
        fa, fb, d = np.ones(1), qa, a1
    else:
        fa, fb, d = b1, a1, polymul(a1, b1)
    n = polyadd(polymul(a[0], _times_unit(fa, k - kb)), -polymul(b[0], _times_unit(fb, k - ka)))
    n, d = cancel_common_factors(n, d, unit=False)
    m = min(_exact_unit_factors(n), k)
    return remove_unit_roots(n, m), _times_unit(d, k - m)


def stable_den(d):
    r = roots_q(d)
    return bool(np.all(np.abs(r) < 1 - 1e-10)) if r.size else True


def _rat(sys, Ts=None, name="system"):
    return qcoeffs(as_tf(sys, Ts, name))


def delta_tf(Ms, G, K):
    ms = _rat(Ms, name="Ms")
    one = one_minus(*ms)
    return _sub(ms, _mul(_rat(K, name="K"), one, _rat(G, name="G")))


def _factor_resp(rats, w):
    """Frequency response of the product of the rational factors ``rats`` at ``w`` (rad/sample).

    Each factor is evaluated on its own (low degree, well conditioned), its factors ``1 - q^-1``
    counted and cancelled exactly across factors; the polynomial product, whose coefficients are
    ill conditioned when many roots cluster near 1 (slow closed loops around integrators, repeated
    controller poles), is never formed.  Returns ``(H, e)`` with ``e`` the net power of
    ``1 - q^-1`` (``e < 0``: a pole at 1 remains and ``H`` is infinite at DC).
    """
    w = np.asarray(w, dtype=float)
    H = np.ones(w.shape, dtype=complex)
    e = 0
    for num, den in rats:
        num, mn = _strip_unit(num)
        den, md = _strip_unit(den)
        e += mn - md
        H *= polyval_q(num, w) / polyval_q(den, w)
    if e:
        with np.errstate(divide="ignore", invalid="ignore"):
            H *= (1 - np.exp(-1j * w)) ** e
    return H, e


def _h2_fn(fun, n=1 << 16):
    """Squared H2 norm of a stable system given by its frequency-response function (rectangle rule)."""
    w = 2 * np.pi * np.arange(n) / n
    return float(np.mean(np.abs(fun(w)) ** 2))


def _hinf_fn(fun, n=1 << 14):
    """H-infinity norm and peak frequency of a stable system given by its frequency-response function."""
    w = np.linspace(0, np.pi, n)
    mag = np.abs(fun(w))
    i = int(np.argmax(mag))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, n - 1)]
    res = minimize_scalar(lambda x: -float(np.abs(fun(np.array([x])))[0]), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-12})
    if -res.fun > mag[i]:
        return float(-res.fun), float(res.x)
    return float(mag[i]), float(w[i])


def criterion_J(G, M, K, F=None):
    """Approximate model reference criterion (2.6) ``||F(1 - M)(M - K(1 - M)G)||_2^2``.

    Parameters
    ----------
    G : control.TransferFunction
        The plant.
    M : control.TransferFunction
        Reference model.
    K : control.TransferFunction
        The controller.
    F : control.TransferFunction, optional
        Weighting filter (default 1).

    Returns
    -------
    float
        ``J``; ``inf`` when the error filter is unstable (e.g. an integrator in ``K`` without a zero
        of ``1 - M`` at 1).

    Notes
    -----
    The convex approximation (2.6) of (2.1), obtained by replacing the achieved sensitivity with
    the ideal one (2.4); every data-driven criterion of T estimates it (e.g. (2.37)).  The value is
    computed from the factors' frequency responses, stability from the cancelled transfer
    function.
    """
    m = _rat(M, name="M")
    one = one_minus(*m)
    k, g = _rat(K, name="K"), _rat(G, name="G")
    err = _sub(m, _mul(k, one, g))
    f = (np.ones(1), np.ones(1)) if F is None else _rat(F, name="F")
    n, d = _mul(f, one, err)
    if not stable_den(d):
        return np.inf

    def fun(w):
        return _factor_resp([f, one, m], w)[0] - _factor_resp([f, one, one, k, g], w)[0]
    return _h2_fn(fun)


def criterion_Jmr(G, M, K, F=None):
    """Model reference criterion (2.1) ``||F(M - KG/(1 + KG))||_2^2``.

    Parameters
    ----------
    G : control.TransferFunction
        The plant.
    M : control.TransferFunction
        Reference model.
    K : control.TransferFunction
        The controller.
    F : control.TransferFunction, optional
        Weighting filter (default 1).

    Returns
    -------
    float
        ``J_mr``; ``inf`` if ``K`` does not stabilise ``G``.

    Notes
    -----
    The (non-convex) objective (2.1) that T approximates by (2.6); the measured counterpart is
    :func:`jmr_hat`.
    """
    if not is_stabilizing(G, K):
        return np.inf
    (bg, ag), (bk, ak) = _rat(G, name="G"), _rat(K, name="K")
    m = _rat(M, name="M")
    f = (np.ones(1), np.ones(1)) if F is None else _rat(F, name="F")

    def fun(w):
        L_num = polyval_q(bg, w) * polyval_q(bk, w)
        T = L_num / (polyval_q(ag, w) * polyval_q(ak, w) + L_num)
        return _factor_resp([f], w)[0] * (_factor_resp([m], w)[0] - T)
    return _h2_fn(fun)


def _delta_stable(ms, k, one, g, tol=1e-7):
    """Condition 1 of Theorem 3.1, ``Delta = Ms - K (1 - Ms) G`` stable, checked factor by factor.

    The poles of ``Delta`` are among those of ``Ms``, ``K`` and ``G``.  ``Ms`` must be stable; poles of ``K``
    and ``G`` at 1 must be cancelled by zeros of ``1 - Ms`` at 1 (counted on each factor); other poles of
    ``K`` or ``G`` on or outside the unit circle must be zeros of ``1 - Ms`` (T §3.3: ``(1 - Ms) G`` is
    stable for the closed loop of a stabilising controller).  Root finding on the product polynomial,
    whose roots cluster near 1 for slow loops around integrators or repeated controller poles, is avoided.
    """
    if not stable_den(ms[1]):
        return False
    onum, m1 = _strip_unit(one[0])
    kd, mk = _strip_unit(k[1])
    gd, mg = _strip_unit(g[1])
    if m1 < mk + mg:
        return False
    scale = np.abs(onum).sum()
    for d in (kd, gd):
        r = roots_q(d)
        for z in r[np.abs(r) >= 1 - 1e-10]:
            if abs(np.polyval(onum[::-1], 1 / z)) > tol * scale:     # 1 - Ms(q^-1 = 1/z), |1/z| <= 1
                return False
    return True


def delta(Ms, G, K, n=1 << 14):
    """``delta = ||Ms - K(1 - Ms)G||_inf`` of Theorem 3.1 and the peak frequency (rad/sample).

    Parameters
    ----------
    Ms : control.TransferFunction
        Model of the stability condition (``M`` in open loop, Lemma 3.1).
    G : control.TransferFunction
        The plant.
    K : control.TransferFunction
        The controller.
    n : int, optional
        Grid size of the H-infinity norm (see :func:`ddmrc.systems.hinfnorm`).

    Returns
    -------
    delta : float
        The norm; ``inf`` if ``Delta`` is unstable (Condition 1 of Theorem 3.1 fails).
    w_peak : float
        Where the peak is (rad/sample); ``nan`` if ``Delta`` is unstable.

    Notes
    -----
    ``delta(rho)`` of (3.4), the true value that the data estimate by (3.7) or (3.15).  Theorem 3.1
    guarantees stability when ``Delta`` is stable and ``delta < 1``.  Stability and the norm are both
    computed factor by factor, so that integrators cancel exactly against zeros of ``1 - Ms``.
    """
    ms = _rat(Ms, name="Ms")
    k, one, g = _rat(K, name="K"), one_minus(*ms), _rat(G, name="G")
    if not _delta_stable(ms, k, one, g):
        return np.inf, np.nan
    rats = [k, one, g]
    return _hinf_fn(lambda w: _factor_resp([ms], w)[0] - _factor_resp(rats, w)[0], n)


def achieved(G, K, w):
    """Achieved ``T(e^{jw})`` and ``S(e^{jw})`` at ``w`` (rad/sample).

    Parameters
    ----------
    G : control.TransferFunction
        The plant.
    K : control.TransferFunction
        The controller.
    w : array_like
        Frequencies in rad/sample.

    Returns
    -------
    T, S : ndarray of complex
        Complementary sensitivity ``KG/(1 + KG)`` and sensitivity ``1/(1 + KG)`` at ``w``.

    Notes
    -----
    ``T`` is what T's magnitude plots compare with ``M`` (e.g. Fig. 3.2), ``S`` the sensitivity that
    (2.6) approximates by ``1 - M`` (2.4).
    """
    T, S = closed_loop(as_tf(G), as_tf(K))
    return freqresp(T, w), freqresp(S, w)


@dataclass
class Evaluation:
    """Exact properties of a controller on a known plant (see :func:`evaluate`).

    Attributes
    ----------
    stable : bool
        Whether ``K`` internally stabilises ``G``.
    J : float
        Approximate criterion (2.6) (:func:`criterion_J`).
    J_mr : float
        Model reference criterion (2.1) (:func:`criterion_Jmr`).
    delta : float
        ``delta = ||Ms - K(1 - Ms)G||_inf`` (3.4) (:func:`delta`).
    delta_w : float
        Frequency of its peak (rad/sample).
    w : ndarray
        Frequencies (rad/sample) of ``T`` and ``S``.
    T, S : ndarray of complex
        Achieved complementary sensitivity and sensitivity at ``w``.

    Notes
    -----
    The model-based truth for simulated plants, against which T's examples (§3.6, §5.2.2) judge the
    data-driven designs.
    """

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
                f"delta={self.delta:.4g} at w={self.delta_w:.4g} rad/sample)")

    def plot(self, ax=None, Ts=1.0, M=None):
        """Magnitude of the achieved ``T`` and ``S`` (and of ``M``) against frequency.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.
        Ts : float, optional
            Sampling time: the frequency axis is ``w / Ts`` in rad/s (rad/sample for ``Ts = 1``).
        M : control.TransferFunction, optional
            The reference model, drawn dashed for comparison.

        Returns
        -------
        matplotlib.axes.Axes
            The axes.

        Notes
        -----
        The comparison of T Fig. 3.2 and Fig. 3.3: the achieved closed loop ``T`` against ``M``.
        """
        with thesis_context():
            ax = new_axes(ax)
            wp = self.w / Ts
            ax.semilogx(wp, mag_db(self.T), color="k", label="$T$")
            ax.semilogx(wp, mag_db(self.S), color="0.45", label="$S$")
            if M is not None:
                ax.semilogx(wp, mag_db(freqresp(as_tf(M, None, "M"), self.w)), "k--", lw=0.9, label="$M$")
            ax.set_xlabel("frequency [rad/s]" if Ts != 1.0 else "frequency [rad/sample]")
            ax.set_ylabel("magnitude [dB]")
            ax.set_title(f"{'stable' if self.stable else 'unstable'}, $\\delta$ = {self.delta:.3g}")
            ax.legend()
        return ax


def evaluate(G, M, K, *, Ms=None, F=None, w=None):
    """Evaluate ``K`` on the plant ``G`` against the reference model ``M``.

    Parameters
    ----------
    G : control.TransferFunction
        The plant.
    M : control.TransferFunction
        Reference model.
    K : control.TransferFunction
        The controller.
    Ms : control.TransferFunction, optional
        Model of the stability condition (default ``M``).
    F : control.TransferFunction, optional
        Weight of the criteria.
    w : array_like, optional
        Frequencies (rad/sample) of ``T`` and ``S``; default 500 log-spaced points up to pi.

    Returns
    -------
    Evaluation
        Stability, ``J`` (2.6), ``J_mr`` (2.1), ``delta`` (3.4) and the achieved ``T`` and ``S``.

    Notes
    -----
    What T reports for its simulated examples: achieved ``J(rho)`` (Tables 5.1-5.3), stability
    and the achieved closed loop (Fig. 3.2, Fig. 3.3).
    """
    w = np.logspace(-3, np.log10(np.pi), 500) if w is None else np.asarray(w, dtype=float)
    st = is_stabilizing(as_tf(G), as_tf(K))
    T, S = achieved(G, K, w)
    d, dw = delta(M if Ms is None else Ms, G, K)
    return Evaluation(st, criterion_J(G, M, K, F), criterion_Jmr(G, M, K, F), d, dw, w, T, S)


def measured_T(experiment, lines=None):
    """Measured complementary sensitivity ``T-hat = -U1 / R`` from periodic closed-loop data.

    With the excitation ``r`` added at the plant input (T Fig. 2.2, 2.8) and ``u1 = K(ref - y)``, the
    transfer function from ``r`` to ``-u1`` is ``KG/(1 + KG)``.  A reference between the excited lines
    (T §2.5) does not disturb it.

    Parameters
    ----------
    experiment : Experiment
        Periodic closed-loop data.
    lines : array_like of int, optional
        DFT lines; default the excited ones among ``k = 1..floor((Np-1)/2)``.

    Returns
    -------
    w : numpy.ndarray
        Frequencies in rad/sample.
    T : numpy.ndarray
        ``T-hat`` at ``w``.

    Raises
    ------
    InputError
        For open-loop or non-periodic data.

    Notes
    -----
    The measured FRF of the complementary sensitivity in T Fig. 2.11, 2.13 and 2.16.
    """
    if not getattr(experiment, "closed_loop", False) or not experiment.periodic:
        raise InputError("`experiment` must be periodic closed-loop data (declare `period`, give `u1`): the "
                         "measured T is -U1/R.")
    return frf_periodic(experiment.r, -experiment.u1, experiment.period, lines=lines)


def jmr_hat(experiment, M, lines=None):
    """Data-based model reference criterion ``J-hat_mr = sum_k |M(e^{jw_k}) - T-hat(e^{jw_k})|^2``.

    Parameters
    ----------
    experiment : Experiment
        Periodic closed-loop data taken with the controller being assessed (:func:`measured_T`).
    M : control.TransferFunction
        Reference model.
    lines : array_like of int, optional
        As in :func:`measured_T`.

    Returns
    -------
    float
        The sum over the lines.

    Notes
    -----
    T §2.5 approximates ``J_mr`` (2.1) by this sum over the lines of the measured frequency response
    (Fig. 2.16: ``J-hat_mr(K_2) = 93.9 < J-hat_mr(K_ls) = 104.2``; also the FAMMDD paper, P Fig 13).
    T writes the square of the difference; for complex values ddmrc takes the squared modulus.
    """
    w, T = measured_T(experiment, lines=lines)
    return float(np.sum(np.abs(freqresp(as_tf(M, experiment.Ts, "M"), w) - T) ** 2))


"""Prediction-error identification: Box-Jenkins models, and controller identification (T §2.3, §5.1.1, §5.1.3).

Three estimators share one Gauss-Newton engine (:func:`scipy.optimize.least_squares`, trust-region
reflective, analytic Jacobian):

* :func:`box_jenkins` fits ``y = B/F q^-nk u + C/D e`` (monic ``F``, ``C``, ``D``);
* :func:`pem` identifies the controller on the scheme of T Fig 2.4 (open-loop data, ``F = 1``,
  ``L = 1 - M``): ``s(t) = K(rho) y_c(t) + H e(t)`` with ``s = (1 - M) M r`` and
  ``y_c = (1 - M)^2 y``, either with an independent noise model ``H = C/D`` (the Box-Jenkins
  structure of T Table 5.1) or with T's tailor-made ``H = K(rho) C/D`` ((2.22));
* :func:`inverse_controller` identifies ``K^{-1}(rho)`` from the noise-free ``s`` to the noisy
  ``y_c`` (T §5.1.3, "Inv", error (5.10)).

The engine
----------
Every model is ``y = w(theta) + (C/D) e`` with a "plant part" ``w`` and a free monic ARMA noise
model, so the prediction error is ``eps = (D/C)(y - w)`` and its gradient needs only filtering:
``d eps/d theta = -(D/C) dw/d theta``, ``d eps/d c_i = -(1/C) eps(t-i)``,
``d eps/d d_i = (1/C)(y - w)(t-i)``.  For the Box-Jenkins plant part ``w = B/F u`` two filterings
(``D/(CF) u`` and ``D/(CF) w``) give all the ``b`` and ``f`` columns as shifts; for ``pem`` the
regressors ``phi = beta y_c`` are filtered once by ``D/C``; for ``K^{-1}`` one filtering by
``D/(C N(rho))`` and the FIR numerators of the structure.  A Jacobian thus costs a handful of
``lfilter`` passes, O(N n).  Stability of ``F``, ``C``, ``D`` (and of ``K^{-1}``, whose poles
are the zeros of ``K``) is enforced by *rejecting* trial steps that leave the unit disc: the
residual is then ``inf`` and the trust region shrinks (scipy's ``trf`` does this for non-finite
residuals).  The fit starts from a consistent linear estimate:

* ``box_jenkins``: ARX least squares, then two instrumental-variable passes with instruments from
  the simulated noise-free output (consistent for ``B/F`` whatever the noise); the noise model
  from the residual ``y - B/F u`` by Hannan-Rissanen (a high-order AR gives the innovations,
  then one linear regression gives ``C`` and ``D``);
* ``pem`` and ``inverse_controller``: CbT (T (2.31), instruments ``r`` lagged, consistent) or the
  least squares (2.23), with the noise model from their residual as above.

Box-Jenkins: ddmrc's implementation against sippy-unipi
-------------------------------------------------------
``sippy-unipi`` 1.0.1 installs here from the package index, with ``casadi`` 3.8.2 (IPOPT),
``sympy`` and ``tf2ss`` (evaluated from a scratch directory; it is not a ddmrc dependency).  Its
Box-Jenkins fit is a multiple-shooting NLP: the model output and the two auxiliary signals are
``3 N`` extra variables tied by ``3 N`` equality constraints, built symbolically (CasADi SX) sample
by sample, started from zero coefficients, all variables boxed to ``[-100, 100]``; stability is
an option (an infinity-norm bound on the companion matrices), off by default.  Compared by
``benchmarks/bench_identification.py`` (results in ``benchmarks/RESULTS.md``) on simulated
Box-Jenkins data, ``B = 0.6 q^-1 + 0.3 q^-2``, ``F = 1 - 1.3 q^-1 + 0.6 q^-2``,
``C = 1 + 0.5 q^-1``, ``D = 1 - 0.85 q^-1``, white unit ``u``, ``std(e) = 0.3``, on the 2-core
Xeon (load 1-2.3), whole calls:

========================================================  =====================  ============
                                                          ddmrc ``box_jenkins``  sippy ``BJ``
========================================================  =====================  ============
one fit, N = 500 [s]                                      0.0038                 0.25
one fit, N = 2000 [s]                                     0.0041                 1.17
200 fits, N = 500, new u and e each: median time [s]      0.0051                 0.26
solver converged                                          200/200                200/200
RMS parameter error                                       0.0243                 0.0245
fits with a parameter error > 0.2                         0                      0
========================================================  =====================  ============

Both programs find the same estimates up to a fraction of their statistical error (largest
parameter difference per fit: median 0.005, at most 0.06, against standard deviations of
0.013-0.044).  Scored by the zero-initial-state prediction-error loss, sippy's estimate is never
better than ddmrc's (higher by a median 9e-5 relative, at most 1e-2): it minimises a slightly
different criterion (predictions from the first ``max-order`` samples on, rescaled data) to
IPOPT's tolerance.  The empirical standard deviations of ddmrc's estimates match the asymptotic
ones it reports (``BJResult.cov``) within 12 %.  ddmrc therefore keeps its own implementation:
as accurate, as robust on this problem (no failure in 200 fits; it starts from a consistent IV
estimate instead of zero), 50-290 times faster, and without the CasADi/IPOPT dependency.

References: T (2.18)-(2.23) and §5.1; L. Ljung, *System Identification*, 2nd ed., §7.4 and
§10.2 (prediction-error methods, Gauss-Newton); E. J. Hannan and J. Rissanen, Biometrika 69,
1982 (the ARMA initialisation).
"""

import functools
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from .data import Experiment
from .exceptions import InputError, InputTypeError
from .results import tuning_result
from .solve import SolveOutcome, blas_limits
from .stability import stability_constraint
from .structures import Structure
from .systems import (
    polyval_q,
    roots_q,
    as_tf,
    check_model,
    check_one_minus,
    one_minus,
    qcoeffs,
    qtf,
    remove_unit_roots,
)

__all__ = ["BJResult", "box_jenkins", "oe", "pem", "inverse_controller"]


# ----------------------------------------------------------------------------------------------------------------
# small helpers


def _one_blas_thread(fn):
    """Run ``fn`` with one BLAS thread (:data:`ddmrc.solve.BLAS_THREADS`).

    The Gauss-Newton steps factor tall, thin Jacobians (N x n, n small); threaded OpenBLAS made one
    Box-Jenkins fit 15x slower (0.15 s against 0.01 s, N = 2000) on the 2-core machine.
    """
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with blas_limits():
            return fn(*args, **kwargs)
    return wrapper


def _order(x, name, low=0):
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)) or x < low:
        what = "a non-negative integer" if low == 0 else f"an integer >= {low}"
        raise InputError(f"`{name}` must be {what}, got {x!r}.")
    return int(x)


def _noise_orders(noise):
    if not isinstance(noise, (tuple, list)) or len(noise) != 2:
        raise InputError(f"`noise` must be a pair (nc, nd) of non-negative integers (orders of the noise model "
                         f"C/D), got {noise!r}; e.g. noise=(2, 2), or noise=(0, 0) for output error.")
    nc, nd = noise
    for v, n in ((nc, "nc"), (nd, "nd")):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"`noise` = {noise!r}: {n} must be a non-negative integer (order of the noise "
                             f"model's {'numerator C' if n == 'nc' else 'denominator D'}).")
    return int(nc), int(nd)


def _max_root(p):
    r = roots_q(p)
    return float(np.max(np.abs(r))) if r.size else 0.0


def _stable(p):
    return _max_root(p) < 1.0


def _reflect(p):
    """Monic q^-1 polynomial with the roots of ``p`` outside the unit disc mirrored inside (same spectrum shape).

    Roots on the unit circle are pulled to radius 0.99.
    """
    p = np.asarray(p, dtype=float)
    r = roots_q(p)
    if not r.size or np.all(np.abs(r) < 1):
        return p / p[0]
    a = np.abs(r)
    r = np.where(a > 1, 1 / np.conj(r), r)
    r = np.where(np.abs(np.abs(r) - 1) < 1e-2, 0.99 * r / np.abs(r), r)
    q = np.real(np.poly(r))
    return np.concatenate([q, np.zeros(p.size - q.size)])


def _shifts(z, lags, cyclic=False):
    """Rows ``z(t - k)`` for ``k`` in ``lags`` (zeros before the start, or circular), shape ``(len(lags), N)``."""
    N = z.size
    out = np.zeros((len(lags), N))
    for i, k in enumerate(lags):
        if cyclic:
            out[i] = np.roll(z, k)
        elif k < N:
            out[i, k:] = z[: N - k]
    return out


def _lf(b, a, x, cyclic=False):
    """``b/a x`` along the last axis: from rest (``lfilter``) or in periodic steady state (circular, by FFT)."""
    if not cyclic:
        return lfilter(b, a, x, axis=-1)
    N = x.shape[-1]
    w = 2 * np.pi * np.arange(N // 2 + 1) / N
    return np.fft.irfft(polyval_q(b, w) / polyval_q(a, w) * np.fft.rfft(x, axis=-1), N, axis=-1)


def _hannan_rissanen(v, nc, nd, n_ar=None):
    """Monic ``C``, ``D`` of an ARMA model ``D v = C e`` of ``v``, by Hannan-Rissanen (stable, minimum phase)."""
    if nc == 0 and nd == 0:
        return np.ones(1), np.ones(1)
    N = v.size
    if n_ar is None:
        n_ar = int(min(max(20, 3 * (nc + nd)), max(nc + nd + 1, N // 10)))
    t0 = n_ar
    if nc:
        X = _shifts(v, range(1, n_ar + 1))[:, t0:]
        a = np.linalg.lstsq(X.T, v[t0:], rcond=None)[0]
        e = v - a @ _shifts(v, range(1, n_ar + 1))
    else:
        e = v
        t0 = 0
    t1 = t0 + max(nc, nd)
    X = np.vstack([-_shifts(v, range(1, nd + 1)), _shifts(e, range(1, nc + 1))])[:, t1:]
    th = np.linalg.lstsq(X.T, v[t1:], rcond=None)[0]
    D = _reflect(np.concatenate([[1.0], th[:nd]]))
    C = _reflect(np.concatenate([[1.0], th[nd:]]))
    return C, D


# ----------------------------------------------------------------------------------------------------------------
# plant parts: w(theta) and -(D/C) dw/dtheta


class _BJPart:
    """``w = B/F q^-nk u``: parameters ``[b_0 .. b_{nb-1}, f_1 .. f_nf]``."""

    def __init__(self, u, nb, nf, nk):
        self.u, self.nb, self.nf, self.nk = u, nb, nf, nk
        self.n = nb + nf

    def polys(self, th):
        b = np.concatenate([np.zeros(self.nk), th[: self.nb]])
        f = np.concatenate([[1.0], th[self.nb:]])
        return b, f

    def w(self, th):
        b, f = self.polys(th)
        if self.nf and not _stable(f):
            return None
        return lfilter(b, f, self.u)

    def dfilt(self, th, w, C, D):
        """``(D/C) dw/dtheta``, rows per parameter."""
        _, f = self.polys(th)
        den = np.convolve(C, f)
        ub = lfilter(D, den, self.u)
        rows = [_shifts(ub, range(self.nk, self.nk + self.nb))]
        if self.nf:
            wb = lfilter(D, den, w)
            rows.append(-_shifts(wb, range(1, self.nf + 1)))
        return np.vstack(rows)


class _LinearPart:
    """``w = phi^T rho`` (T (2.19)): the controller ``K(rho)`` acting on ``y_c``."""

    def __init__(self, phi, cyclic=False):
        self.phi = phi
        self.n = phi.shape[0]
        self.cyclic = cyclic

    def w(self, th):
        return th @ self.phi

    def dfilt(self, th, w, C, D):
        return _lf(D, C, self.phi, self.cyclic)


class _InversePart:
    """``w = P / N(rho) x`` with ``N(rho) = rho^T nums``: ``K^{-1}(rho)`` (T §5.1.3), ``rho`` in the denominator."""

    def __init__(self, x, nums, P, cyclic=False):
        self.x, self.nums, self.P = x, nums, P
        self.n = nums.shape[0]
        self.cyclic = cyclic

    def w(self, th):
        Nr = th @ self.nums
        if Nr[0] == 0 or not np.isfinite(Nr).all() or not _stable(Nr):
            return None
        return _lf(self.P, Nr, self.x, self.cyclic)

    def dfilt(self, th, w, C, D):
        # dw/drho_i = -(nums_i / N) w
        Nr = th @ self.nums
        z = _lf(D, np.convolve(C, Nr), w, self.cyclic)
        if not self.cyclic:
            return -np.array([lfilter(n, [1.0], z) for n in self.nums])
        N = z.size
        w = 2 * np.pi * np.arange(N // 2 + 1) / N
        resp = np.array([polyval_q(n, w) for n in self.nums])
        return -np.fft.irfft(resp * np.fft.rfft(z), N, axis=-1)


# ----------------------------------------------------------------------------------------------------------------
# the engine


@dataclass
class _Fit:
    theta: np.ndarray
    C: np.ndarray
    D: np.ndarray
    loss: float
    converged: bool
    status: int
    message: str
    nfev: int
    njev: int
    cov: np.ndarray
    free: np.ndarray
    time: float


def _pem_core(part, y, nc, nd, th0, C0, D0, *, cyclic=False, free=None, max_nfev=200, tol=1e-10):
    """Minimise ``sum_t eps(t)^2``, ``eps = (D/C)(y - w(theta))``, over ``[theta, c, d]``.

    ``cyclic``: every filter in periodic steady state (periodic data), else from zero initial state.
    """
    t0 = time.perf_counter()
    ng = part.n
    base = np.concatenate([np.asarray(th0, dtype=float), C0[1:], D0[1:]])
    ntot = base.size
    free = np.ones(ntot, bool) if free is None else np.asarray(free, bool)
    nres = y.size
    cache = {}

    def unpack(x):
        th = base.copy()
        th[free] = x
        return th[:ng], np.concatenate([[1.0], th[ng:ng + nc]]), np.concatenate([[1.0], th[ng + nc:]])

    def evaluate(x):
        key = x.tobytes()
        if cache.get("key") == key:
            return cache["val"]
        tg, C, D = unpack(x)
        val = None
        if (nc == 0 or _stable(C)) and (nd == 0 or _stable(D)):
            w = part.w(tg)
            if w is not None:
                v = y - w
                e = _lf(D, C, v, cyclic)
                if np.all(np.isfinite(e)):
                    val = (tg, C, D, w, v, e)
        cache["key"], cache["val"] = key, val
        return val

    def fun(x):
        val = evaluate(x)
        if val is None:
            return np.full(nres, np.inf)
        return val[5]

    def jac(x):
        val = evaluate(x)
        tg, C, D, w, v, e = val
        rows = [-part.dfilt(tg, w, C, D)]
        if nc:
            rows.append(-_shifts(_lf([1.0], C, e, cyclic), range(1, nc + 1), cyclic))
        if nd:
            rows.append(_shifts(_lf([1.0], C, v, cyclic), range(1, nd + 1), cyclic))
        J = np.vstack(rows).T
        return J[:, free]

    x0 = base[free]
    if evaluate(x0) is None:
        raise InputError("the initial model is unstable or gives a non-finite prediction error; give a stable "
                         "`init`.")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = least_squares(fun, x0, jac=jac, method="trf", x_scale="jac", ftol=tol, xtol=tol, gtol=tol,
                            max_nfev=max_nfev, tr_solver="exact")
    tg, C, D = unpack(res.x)
    e = res.fun
    loss = float(np.mean(e ** 2))
    nfree = int(free.sum())
    J = res.jac
    try:
        sigma2 = float(e @ e) / max(nres - nfree, 1)
        cov = sigma2 * np.linalg.pinv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = None
    converged = bool(res.status > 0 and np.isfinite(loss))
    theta = base.copy()
    theta[free] = res.x
    return _Fit(theta=tg, C=C, D=D, loss=loss, converged=converged, status=int(res.status), message=res.message,
                nfev=int(res.nfev), njev=int(res.njev or 0), cov=cov, free=free, time=time.perf_counter() - t0)


# ----------------------------------------------------------------------------------------------------------------
# Box-Jenkins


@dataclass
class BJResult:
    """A fitted Box-Jenkins model ``y = B/F u + C/D e`` (:func:`box_jenkins`).

    Attributes
    ----------
    b : ndarray
        Numerator of ``G`` in powers of q^-1, the ``nk`` leading zeros included
        (``qtf(b, f, Ts)`` is ``G``).
    f, c, d : ndarray
        Monic ``F``, ``C``, ``D`` (q^-1 coefficients, leading 1).
    nk : int
        Input delay.
    loss : float
        ``V_N = (1/N) sum eps(t)^2``, the mean squared prediction error (an estimate of ``var(e)``).
    converged : bool
        The solver stopped on a tolerance (not on ``max_nfev``) at a finite loss.
    nfev, njev : int
        Residual and Jacobian evaluations.
    message : str
        The solver's stopping message.
    cov : ndarray or None
        Asymptotic covariance of the free parameters ``[b, f_1.., c_1.., d_1..]``,
        ``sigma^2 (J^T J)^-1`` (Ljung (9.18)).
    free : ndarray of bool
        Which entries of ``[b, f_1.., c_1.., d_1..]`` were estimated (False: fixed).
    init : dict
        The initial polynomials (``b`` without the delay zeros, ``f``, ``c``, ``d``).
    time : float
        Seconds in the nonlinear least squares (initialisation excluded).

    Notes
    -----
    Not in T as a class: a Box-Jenkins fit (Ljung §7.4).  T §5.2.2 uses the Box-Jenkins structure
    for PEM (instead of the tailor-made noise model ``K(rho) H`` of (2.22)) and for the inverse of the
    controller ("Inv"); :func:`pem` and :func:`inverse_controller` share the engine behind this fit.
    """

    b: np.ndarray
    f: np.ndarray
    c: np.ndarray
    d: np.ndarray
    nk: int
    loss: float
    converged: bool
    nfev: int
    njev: int
    message: str
    cov: np.ndarray = None
    free: np.ndarray = None
    init: dict = field(default_factory=dict, repr=False)
    time: float = 0.0

    @property
    def params(self):
        """All parameters ``[b (nb values), f_1.., c_1.., d_1..]``."""
        return np.concatenate([self.b[self.nk:], self.f[1:], self.c[1:], self.d[1:]])

    def G(self, Ts=1.0):
        """The plant model ``B/F`` as a :class:`control.TransferFunction`.

        Parameters
        ----------
        Ts : float, optional
            Sampling time.

        Returns
        -------
        control.TransferFunction
            ``B(q^-1) / F(q^-1)``, the input delay included.
        """
        return qtf(self.b, self.f, Ts)

    def H(self, Ts=1.0):
        """The noise model ``C/D`` as a :class:`control.TransferFunction`.

        Parameters
        ----------
        Ts : float, optional
            Sampling time.

        Returns
        -------
        control.TransferFunction
            ``C(q^-1) / D(q^-1)``.
        """
        return qtf(self.c, self.d, Ts)

    def __repr__(self):
        def fmt(p):
            return np.array2string(np.asarray(p), precision=4, threshold=8)
        return (f"BJResult(b={fmt(self.b)}, f={fmt(self.f)}, c={fmt(self.c)}, d={fmt(self.d)}, "
                f"loss={self.loss:.4g}, converged={self.converged}, nfev={self.nfev})")


def _bj_init_plant(u, y, nb, nf, nk):
    """``B``, ``F`` from ARX least squares and two IV passes (instruments: simulated noise-free output)."""
    t0 = nk + nb + nf
    U = _shifts(u, range(nk, nk + nb))
    if nf == 0:
        return np.linalg.lstsq(U[:, t0:].T, y[t0:], rcond=None)[0], np.ones(1)
    Phi = np.vstack([-_shifts(y, range(1, nf + 1)), U])
    th = np.linalg.lstsq(Phi[:, t0:].T, y[t0:], rcond=None)[0]
    for _ in range(2):
        f = _reflect(np.concatenate([[1.0], th[:nf]]))
        x = lfilter(np.concatenate([np.zeros(nk), th[nf:]]), f, u)
        Z = np.vstack([-_shifts(x, range(1, nf + 1)), U])[:, t0:]
        A = Z @ Phi[:, t0:].T
        if np.linalg.cond(A) > 1e12:
            break
        th = np.linalg.solve(A, Z @ y[t0:])
    f = _reflect(np.concatenate([[1.0], th[:nf]]))
    return th[nf:], f


def _poly_arg(x, n, name, monic):
    """Coefficients of a user-given polynomial for ``init``/``fixed`` (``monic``: leading 1 optional)."""
    a = np.atleast_1d(np.asarray(x, dtype=float)).ravel()
    if monic:
        if a.size == n + 1:
            if a[0] != 1:
                raise InputError(f"`{name}` must be monic (leading coefficient 1), got {a[0]!r}.")
            a = a[1:]
    if a.size != n:
        extra = f" (or {n + 1} with the leading 1)" if monic else ""
        raise InputError(f"`{name}` has {a.size} coefficients; {n}{extra} are needed.")
    return a


@_one_blas_thread
def box_jenkins(u, y, nb, nf, nc, nd, nk=0, *, fixed=None, init=None, max_nfev=200, tol=1e-10):
    """Box-Jenkins prediction-error fit ``y = B/F q^-nk u + C/D e``.

    ``B = b_0 + b_1 q^-1 + ... + b_{nb-1} q^-(nb-1)`` (delayed by ``q^-nk``), ``F = 1 + f_1 q^-1 + ... +
    f_nf q^-nf``, ``C`` and ``D`` monic of orders ``nc`` and ``nd`` (MATLAB's ``bj`` orders).  The
    prediction error ``eps = (D/C)(y - B/F q^-nk u)`` from zero initial conditions is minimised in the
    least-squares sense with :func:`scipy.optimize.least_squares` (trust-region reflective, analytic
    Jacobian by filtering), keeping ``F``, ``C`` and ``D`` stable.

    Parameters
    ----------
    u, y : array_like
        Input and output, same length.
    nb : int
        Number of ``B`` coefficients (>= 1).
    nf, nc, nd : int
        Orders of ``F``, ``C``, ``D`` (>= 0).
    nk : int
        Input delay in samples (>= 0).
    fixed : dict, optional
        Coefficients held at given values: keys among ``"b"``, ``"f"``, ``"c"``, ``"d"``, each an
        array of the polynomial's free coefficients (``nb`` for ``b``; ``nf``, ``nc``, ``nd`` for the
        monic ones, the leading 1 optional) with ``nan`` where the coefficient is estimated.
    init : dict or BJResult, optional
        Initial polynomials (keys as for ``fixed``, missing ones initialised as by default).  Default:
        ``B``, ``F`` from an ARX fit refined by two instrumental-variable passes (instruments from the
        simulated noise-free output), ``C``, ``D`` by Hannan-Rissanen on the residual ``y - B/F u``.
    max_nfev : int
        Largest number of residual evaluations.
    tol : float
        ``ftol = xtol = gtol`` of the solver.

    Returns
    -------
    BJResult

    Raises
    ------
    InputError
        Signals of different lengths, non-finite or too short for the number of parameters; orders
        that are not non-negative integers (``nb >= 1``); ``fixed``/``init`` of the wrong size, or an
        unstable initial ``F``, ``C`` or ``D``.
    InputTypeError
        ``fixed`` or ``init`` not a dict.

    Notes
    -----
    Gradients (Ljung §10.2): ``d eps/d b_i = -D/(CF) u(t-nk-i)``, ``d eps/d f_i = D/(CF) w(t-i)``
    with ``w = B/F q^-nk u``, ``d eps/d c_i = -(1/C) eps(t-i)``, ``d eps/d d_i = (1/C)(y - w)(t-i)``.
    The controller estimators of T (2.22) and (5.10) are special cases (see :func:`pem`,
    :func:`inverse_controller`).

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(2000), 0.2 * rng.standard_normal(2000)
    >>> y = lfilter([0, 0.6, 0.3], [1, -1.3, 0.6], u) + lfilter([1, 0.5], [1, -0.85], e)
    >>> fit = box_jenkins(u, y, nb=2, nf=2, nc=1, nd=1, nk=1)
    >>> np.round(fit.f, 1), fit.converged
    (array([ 1. , -1.3,  0.6]), True)
    """
    u = _signal(u, "u")
    y = _signal(y, "y")
    if u.size != y.size:
        raise InputError(f"`u` has {u.size} samples and `y` {y.size}; give signals of the same length.")
    nb = _order(nb, "nb", 1)
    nf, nc, nd, nk = (_order(v, n) for v, n in ((nf, "nf"), (nc, "nc"), (nd, "nd"), (nk, "nk")))
    ntot = nb + nf + nc + nd
    _check_length(u.size, ntot, "`u` and `y`")
    sizes = {"b": (nb, False), "f": (nf, True), "c": (nc, True), "d": (nd, True)}
    if isinstance(init, BJResult):
        init = {"b": init.b[init.nk:], "f": init.f, "c": init.c, "d": init.d}
    for arg, name in ((fixed, "fixed"), (init, "init")):
        if arg is not None and not isinstance(arg, dict):
            raise InputTypeError(f"`{name}` must be a dict with keys among 'b', 'f', 'c', 'd', got "
                                 f"{type(arg).__name__}.")
        if arg:
            bad = set(arg) - set(sizes)
            if bad:
                raise InputError(f"`{name}` has unknown keys {sorted(bad)}; use 'b', 'f', 'c', 'd'.")
    init = dict(init or {})
    fixed = dict(fixed or {})
    given = {k: _poly_arg(v, sizes[k][0], f"init['{k}']", sizes[k][1]) for k, v in init.items()}
    fix = {k: _poly_arg(v, sizes[k][0], f"fixed['{k}']", sizes[k][1]) for k, v in fixed.items()}
    # plant part
    if "b" in given and "f" in given:
        b0, f0 = given["b"], np.concatenate([[1.0], given["f"]])
    else:
        b0, f0 = _bj_init_plant(u, y, nb, nf, nk)
        b0 = given.get("b", b0)
        f0 = np.concatenate([[1.0], given["f"]]) if "f" in given else f0
    if "b" in fix:
        b0 = np.where(np.isnan(fix["b"]), b0, fix["b"])
    if "f" in fix:
        f0 = np.concatenate([[1.0], np.where(np.isnan(fix["f"]), f0[1:], fix["f"])])
    part = _BJPart(u, nb, nf, nk)
    w0 = part.w(np.concatenate([b0, f0[1:]]))
    if w0 is None:
        raise InputError(f"the initial F = {np.round(f0, 4).tolist()} is unstable; give a stable init['f'].")
    if "c" in given and "d" in given:
        C0, D0 = np.concatenate([[1.0], given["c"]]), np.concatenate([[1.0], given["d"]])
    else:
        C0, D0 = _hannan_rissanen(y - w0, nc, nd)
        if "c" in given:
            C0 = np.concatenate([[1.0], given["c"]])
        if "d" in given:
            D0 = np.concatenate([[1.0], given["d"]])
    free = np.ones(ntot, bool)
    offs = {"b": 0, "f": nb, "c": nb + nf, "d": nb + nf + nc}
    if "c" in fix:
        C0 = np.concatenate([[1.0], np.where(np.isnan(fix["c"]), C0[1:], fix["c"])])
    if "d" in fix:
        D0 = np.concatenate([[1.0], np.where(np.isnan(fix["d"]), D0[1:], fix["d"])])
    for k, v in fix.items():
        free[offs[k]:offs[k] + sizes[k][0]] &= np.isnan(v)
    for p, name in ((f0, "F"), (C0, "C"), (D0, "D")):
        if not _stable(p):
            raise InputError(f"the initial {name} = {np.round(p, 4).tolist()} is not stable; give a stable "
                             f"init['{name.lower()}'] (roots inside the unit circle).")
    if not free.any():
        raise InputError("`fixed` fixes every coefficient: nothing is left to estimate.")
    init_used = {"b": b0.copy(), "f": f0.copy(), "c": C0.copy(), "d": D0.copy()}
    fit = _pem_core(part, y, nc, nd, np.concatenate([b0, f0[1:]]), C0, D0, free=free, max_nfev=max_nfev, tol=tol)
    b, f = part.polys(fit.theta)
    return BJResult(b=b, f=f, c=fit.C, d=fit.D, nk=nk, loss=fit.loss, converged=fit.converged, nfev=fit.nfev,
                    njev=fit.njev, message=fit.message, cov=fit.cov, free=free, init=init_used, time=fit.time)


def oe(u, y, nb, nf, nk=0, *, fixed=None, init=None, max_nfev=200, tol=1e-10):
    """Output-error prediction-error fit ``y = B/F q^-nk u + e``: :func:`box_jenkins` with ``nc = nd = 0``.

    MATLAB's ``oe(data, [nb nf nk])``: the Box-Jenkins fit without a noise model (``C = D = 1``), so the
    prediction error is the simulation error ``y - B/F q^-nk u``.

    Parameters
    ----------
    u, y : array_like
        Input and output, same length.
    nb : int
        Number of ``B`` coefficients (>= 1).
    nf : int
        Order of ``F`` (>= 0).
    nk : int
        Input delay in samples (>= 0).
    fixed, init : dict or BJResult, optional
        As in :func:`box_jenkins`, with the keys ``"b"`` and ``"f"`` only.
    max_nfev : int
        Largest number of residual evaluations.
    tol : float
        ``ftol = xtol = gtol`` of the solver.

    Returns
    -------
    BJResult
        With ``c = d = [1]``.

    Raises
    ------
    InputError
        As :func:`box_jenkins`; also for ``"c"`` or ``"d"`` in ``fixed`` or ``init``.
    InputTypeError
        ``fixed`` or ``init`` not a dict.

    Notes
    -----
    The output-error structure of T §2.3.2 ("the PEM estimate with a fixed noise model, i.e. the output
    error structure with H = 1"), here for a plant model; T (2.23) is its controller counterpart.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(2000)
    >>> y = lfilter([0, 0.6, 0.3], [1, -1.3, 0.6], u) + 0.2 * rng.standard_normal(2000)
    >>> fit = oe(u, y, nb=2, nf=2, nk=1)
    >>> np.round(fit.f, 1), fit.c, fit.d
    (array([ 1. , -1.3,  0.6]), array([1.]), array([1.]))
    """
    if isinstance(init, BJResult):
        init = {"b": init.b[init.nk:], "f": init.f}
    for arg, name in ((fixed, "fixed"), (init, "init")):
        if isinstance(arg, dict) and set(arg) & {"c", "d"}:
            raise InputError(f"`{name}` has the keys {sorted(set(arg) & {'c', 'd'})}: an output-error model has no "
                             "noise model (C = D = 1); give 'b' and 'f' only, or use box_jenkins.")
    return box_jenkins(u, y, nb, nf, 0, 0, nk, fixed=fixed, init=init, max_nfev=max_nfev, tol=tol)


def _signal(x, name):
    a = np.asarray(x, dtype=float)
    if a.ndim > 1:
        a = np.squeeze(a)
    if a.ndim != 1:
        raise InputError(f"`{name}` must be a 1-D signal, got shape {np.shape(x)}.")
    if not np.all(np.isfinite(a)):
        raise InputError(f"`{name}` contains NaN or inf; remove or interpolate those samples.")
    return a


def _check_length(N, n, what):
    need = max(4 * n, n + 20)
    if N < need:
        raise InputError(f"{what} have {N} samples for {n} parameters: too few data for a prediction-error fit. "
                         f"Use at least {need} samples (more parameters need more data), or lower the orders.")


# ----------------------------------------------------------------------------------------------------------------
# controller identification on the scheme of T Fig 2.4


def _cyclic(num, den, x):
    N = x.size
    w = 2 * np.pi * np.arange(N) / N
    return np.real(np.fft.ifft(polyval_q(num, w) / polyval_q(den, w) * np.fft.fft(x)))


@dataclass
class _Scheme:
    """Signals of T Fig 2.4 for one experiment, and the model pieces."""

    exp: object
    mn: np.ndarray
    md: np.ndarray
    onum: np.ndarray
    oden: np.ndarray
    cyclic: bool


def _setup(experiment, M, structure, noise, cyclic, name):
    if not isinstance(experiment, Experiment):
        raise InputTypeError(f"`experiment` must be a ddmrc.Experiment, got {type(experiment).__name__}.")
    if not isinstance(structure, Structure):
        raise InputTypeError("`structure` must be a ddmrc.structures.Structure (e.g. structures.integral(5)), "
                             f"got {type(structure).__name__}.")
    if experiment.closed_loop:
        raise InputError(f"{name} needs open-loop data (T Fig 2.1, u = r; T §2.3 and §5.1 consider only "
                         "open-loop experiments on stable plants); the Experiment has closed-loop signals u1/u2. "
                         "Use ddmrc.cbt for closed-loop data.")
    nc, nd = _noise_orders(noise)
    mn, md = check_model(M, experiment.Ts, "M")
    check_one_minus(mn, md, "M")
    onum, oden = one_minus(mn, md)
    structure.reduce_filter(onum, "1 - M")            # raises if 1 - M lacks the zeros at 1 the integrators need
    cyc = experiment.periodic if cyclic is None else bool(cyclic)
    if cyc and not experiment.periodic:
        raise InputError("`cyclic=True` needs periodic data (declare `period` in the Experiment).")
    return _Scheme(experiment, mn, md, onum, oden, cyc), nc, nd


def _filt(sc, num, den, x):
    """``num/den x``: in periodic steady state (cyclic) or from rest."""
    return _cyclic(num, den, x) if sc.cyclic else lfilter(num, den, x)


def _s_yc(sc):
    o2n, o2d = np.convolve(sc.onum, sc.onum), np.convolve(sc.oden, sc.oden)
    s = _filt(sc, np.convolve(sc.onum, sc.mn), np.convolve(sc.oden, sc.md), sc.exp.r)
    yc = _filt(sc, o2n, o2d, sc.exp.y)
    return s, yc


def _phi(sc, structure):
    o2n, o2d = np.convolve(sc.onum, sc.onum), np.convolve(sc.oden, sc.oden)
    if not sc.cyclic:
        return structure.filter(sc.exp.y, o2n, o2d, name="(1 - M)^2")
    N = sc.exp.N
    w = 2 * np.pi * np.arange(N) / N
    P = structure.freqresp_times(w, o2n, o2d, name="(1 - M)^2")
    return np.real(np.fft.ifft(P * np.fft.fft(sc.exp.y), axis=1))


def _initial_rho(sc, M, structure, init, l1, s, phi):
    """Initial controller: CbT (consistent), least squares (2.23), or given."""
    if isinstance(init, str):
        if init == "ls":
            return np.linalg.lstsq(phi.T, s, rcond=None)[0], "least squares (2.23)"
        if init == "cbt":
            from .correlation import correlation_problem
            n = structure.n_params
            if l1 is None:
                l1 = max(25, n)
                if sc.exp.periodic:
                    l1 = min(l1, (sc.exp.period - 1) // 2)
                else:
                    l1 = min(l1, sc.exp.N // 4)
            prob, _, _ = correlation_problem(sc.exp, M, structure, l1=l1, L="1-M", instruments="two-sided")
            return np.linalg.lstsq(prob.A, prob.b, rcond=None)[0], f"CbT (2.31), l1 = {l1}"
        raise InputError(f"`init` must be 'cbt', 'ls' or an array of {structure.n_params} parameters, got {init!r}.")
    rho = np.asarray(init, dtype=float).ravel()
    if rho.size != structure.n_params or not np.all(np.isfinite(rho)):
        raise InputError(f"`init` must have {structure.n_params} finite entries (one per parameter), got "
                         f"{rho.size}.")
    return rho, "given"


def _finish(sc, M, structure, fit, rho_init, init_name, method, t0, t1, info, l2, status=None):
    exp = sc.exp
    rho = fit.theta
    ok = fit.converged
    if status is None:
        status = "optimal" if ok else f"not converged ({fit.message})"
    if not exp.periodic and l2 is None:
        # the reported Delta-hat only: a default window that the data cannot support (e.g. a repeated PRBS
        # whose windowed spectrum vanishes at some frequencies) is narrowed until the estimate exists
        l2 = max(structure.n_params, min(exp.N // 10, 100))
        while True:
            try:
                con = stability_constraint(exp, structure, delta_N=None, Ms=M, l2=l2)
                break
            except InputError:
                if l2 <= structure.n_params:
                    raise
                l2 = max(structure.n_params, l2 // 2)
        info = {**info, "l2": l2}
    else:
        con = stability_constraint(exp, structure, delta_N=None, Ms=M, l2=l2)
    t2 = time.perf_counter()
    out = SolveOutcome(rho=rho, status=status, criterion=fit.loss, active=None, iterations=fit.nfev,
                       working_set=None, solve_time=fit.time)
    extra = {"converged": ok, "nfev": fit.nfev, "njev": fit.njev, "message": fit.message, "loss": fit.loss,
             "noise_model": (fit.C, fit.D), "init": rho_init, "init_method": init_name,
             "cov": None if fit.cov is None else fit.cov[: structure.n_params, : structure.n_params],
             "cyclic": sc.cyclic}
    extra.update(info)
    return tuning_result(out, con, structure, exp.Ts, delta_N=None, method=method,
                         timings={"reduce": t1 - t0, "solve": fit.time, "total": t2 - t0}, info=extra)


@_one_blas_thread
def pem(experiment, M, structure, *, noise=(2, 2), tailor_made=False, init="cbt", l1=None, cyclic=None,
        max_nfev=200, tol=1e-10, l2=None):
    """Controller identification by a prediction-error method on the scheme of T Fig 2.4.

    With open-loop data, ``F = 1`` and ``L = 1 - M`` (T §2.3), the ideal controller maps the
    noise-free ``y_c^*`` to ``s = (1 - M) M r``; the measured ``y_c = (1 - M)^2 y`` carries the noise
    ``(1 - M)^2 v`` (2.18).  The model is ``s(t) = K(rho) y_c(t) + H e(t)`` with ``K(rho)`` in
    ``structure`` and

    * ``tailor_made=False``: ``H = C/D`` independent of ``rho``, the Box-Jenkins structure T uses in
      Table 5.1; prediction error ``eps = (D/C)(s - phi^T rho)``, ``phi = beta y_c`` (2.19)-(2.20);
    * ``tailor_made=True``: ``H(eta, rho) = K(rho) H_p(eta)``, ``H_p = C/D`` (T (2.22));
      ``eps = (D/(C K(rho)))(s - K(rho) y_c) = (D/C)(K^{-1}(rho) s - y_c)``.

    Parameters
    ----------
    experiment : Experiment
        Open-loop data of a stable plant.  Non-periodic data are filtered from zero initial state,
        as T does (§5.2.2: "the first periods, i.e. from zero initial state").  Periodic data (in
        periodic steady state) are filtered cyclically, every filter including the ``rho``-dependent
        ones and the noise model (``cyclic``).
    M : control.TransferFunction
        Reference model.
    structure : Structure
        Controller parameterisation ``K(rho) = beta^T rho`` (integrators are cancelled against the
        zeros of ``(1 - M)^2`` at 1).
    noise : (int, int)
        Orders ``(nc, nd)`` of ``C`` and ``D``.
    tailor_made : bool
        Use T's tailor-made noise model ``K(rho) C/D``.
    init : {"cbt", "ls"} or array_like
        Initial controller: CbT (2.31) with two-sided instruments ``r(t+l1) .. r(t-l1)`` and
        ``L = 1 - M`` (consistent, the default), the least squares (2.23) (biased), or given
        parameters.  The noise model starts from Hannan-Rissanen on the initial residual.
    l1 : int, optional
        Lags of the CbT initialisation (default ``max(25, n_params)``, at most ``(Np - 1)/2`` for
        periodic data or ``N/4``).
    cyclic : bool, optional
        Filter the measured signals in periodic steady state (default for periodic data).
    max_nfev : int
        Largest number of residual evaluations.
    tol : float
        Solver tolerances (``ftol = xtol = gtol``).
    l2 : int, optional
        Spectral window half-width of the reported stability estimate for non-periodic data.

    Returns
    -------
    TuningResult
        ``criterion`` is the mean squared prediction error; ``status`` is ``"optimal"`` when the solver
        converged.  ``info`` holds ``converged``, ``nfev``, ``njev``, ``message``, ``noise_model``
        ``(C, D)``, ``init`` (the initial ``rho``), ``init_method`` and ``cov`` (asymptotic covariance
        of ``rho``).  ``delta_hat`` is the estimate of the stability condition (3.7)/(3.15) at the
        default frequencies, with ``Ms = M``.

    Raises
    ------
    InputError
        Closed-loop data; ``noise`` not a pair of non-negative integers; ``M`` unstable, improper, or
        without the zeros of ``1 - M`` at 1 that the structure's integrators need; too few data for
        the number of parameters; a bad ``init``; for ``tailor_made=True``, an initial controller
        with zeros outside the unit circle that cannot be mirrored inside within the structure.
    InputTypeError
        ``experiment`` or ``structure`` of the wrong type.

    Notes
    -----
    Both criteria are non-convex in ``rho`` (T §2.3.2).  In Case C1 the Box-Jenkins variant is
    consistent only if ``C/D`` can represent ``K^* (1 - M)^2 H_v`` (T: "if the order of the noise
    model is sufficiently large"); the tailor-made one is consistent for any ``C/D`` and reaches the
    Cramér-Rao bound (5.1)-(5.3) when ``C/D = (1 - M)^2 H_v``.  Its prediction error is, sample for
    sample, the error (5.10) of :func:`inverse_controller` with ``L_i = M (1 - M)`` (and the sign
    reversed), so the two give the same estimate; ``K^{-1}(rho)`` must be stable (the zeros of
    ``K(rho)`` inside the unit circle), which the optimiser enforces.

    Examples
    --------
    Case C1 of T §5.2.2 without noise, from a perturbed initial controller:

    >>> import numpy as np
    >>> from ddmrc import plants, signals, structures
    >>> from ddmrc.systems import closed_loop
    >>> G = plants.benchmarks.flexible_transmission_nmp()
    >>> K = structures.integral(5)
    >>> rho0 = np.array([0.2045, -0.2715, 0.2931, -0.2396, 0.1643, 0.0084])
    >>> M = closed_loop(G, K.controller(rho0))[0]
    >>> exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(7, 8))
    >>> res = pem(exp, M, K, tailor_made=True, init=1.1 * rho0)
    >>> res.status, bool(np.allclose(res.rho, rho0, atol=1e-8))
    ('optimal', True)
    """
    t0 = time.perf_counter()
    name = "pem"
    sc, nc, nd = _setup(experiment, M, structure, noise, cyclic, name)
    if not isinstance(tailor_made, (bool, np.bool_)):
        raise InputTypeError(f"`tailor_made` must be True or False, got {tailor_made!r}.")
    n = structure.n_params + nc + nd
    _check_length(experiment.N, n, "the data")
    s, yc = _s_yc(sc)
    phi = _phi(sc, structure)
    rho0, iname = _initial_rho(sc, M, structure, init, l1, s, phi)
    if tailor_made:
        part, yy, rho0, info = _inverse_part(sc, structure, s, yc, rho0)
        method = "PEM (tailor-made)"
    else:
        part = _LinearPart(phi, sc.cyclic)
        yy = s
        info = {}
        method = "PEM (Box-Jenkins)"
    C0, D0 = _hannan_rissanen(yy - part.w(rho0), nc, nd)
    t1 = time.perf_counter()
    fit = _pem_core(part, yy, nc, nd, rho0, C0, D0, cyclic=sc.cyclic, max_nfev=max_nfev, tol=tol)
    status = None
    if tailor_made:
        status = _inverse_status(fit, structure, info)
    return _finish(sc, M, structure, fit, rho0, iname, method, t0, t1, info, l2, status)


def _common_delay(nums):
    d = 0
    while d < nums.shape[1] and np.all(nums[:, d] == 0):
        d += 1
    return d


def _mirror_numerator(rho, nums):
    """Parameters whose numerator has the zeros of ``rho^T nums`` outside the unit circle mirrored inside.

    ``|N(e^{jw})|`` is kept (each mirrored zero ``z`` scales the gain by ``|z|``); the result is
    projected on the structure's span.  Returns ``(rho, changed)``.
    """
    Nr = rho @ nums
    r = roots_q(Nr)
    if not r.size or np.all(np.abs(r) < 1):
        return rho, False
    out = np.abs(r) >= 1
    gain = Nr[0] * np.prod(np.abs(r[out]))
    r2 = np.where(out, 1 / np.conj(r), r)
    r2 = np.where(np.abs(r2) > 0.99, 0.99 * r2 / np.abs(r2), r2)
    Nn = gain * np.real(np.poly(r2))
    Nn = np.concatenate([Nn, np.zeros(nums.shape[1] - Nn.size)])
    rho2 = np.linalg.lstsq(nums.T, Nn, rcond=None)[0]
    return rho2, True


def _inverse_part(sc, structure, x, yout, rho0, P=None):
    """Plant part ``w = P/N(rho) x(t + d)`` for the output ``yout`` (and the possibly mirrored initial rho)."""
    nums = structure.nums
    d = _common_delay(nums)
    nums = nums[:, d:]
    if P is None:
        P = structure.full_den()
    if d and sc.cyclic:
        x = np.roll(x, -d)                               # K^{-1} = P q^d / N'(rho): advance the known input
    elif d:
        x = x[d:]
        yout = yout[: yout.size - d]
    info = {"inverse_delay": d}
    rho_m, changed = _mirror_numerator(rho0, nums)
    if changed:
        if _max_root(rho_m @ nums) >= 1:
            raise InputError("the initial controller has zeros outside the unit circle, so K^{-1}(rho) is unstable "
                             "(T §5.1.3: the inverse of the controller needs to be stable), and mirroring them "
                             "inside leaves the structure's span. Give `init` with a minimum-phase controller, or "
                             "use ddmrc.cbt / ddmrc.vrft.")
        info["init_mirrored"] = True
        info["init_unmirrored"] = rho0
        rho0 = rho_m
    part = _InversePart(x, nums, P, sc.cyclic)
    return part, yout, rho0, info


def _inverse_status(fit, structure, info):
    nums = structure.nums[:, info["inverse_delay"]:]
    mr = _max_root(fit.theta @ nums)
    info["inverse_max_pole"] = mr
    info["inverse_stable"] = bool(mr < 1 - 1e-6)
    if not fit.converged:
        return f"not converged ({fit.message})"
    if mr > 1 - 1e-4:
        return "stopped at the stability boundary of K^-1 (zeros of K on the unit circle)"
    return "optimal"


@_one_blas_thread
def inverse_controller(experiment, M, structure, *, noise=(2, 2), L=None, init="cbt", l1=None, cyclic=None,
                       max_nfev=200, tol=1e-10, l2=None):
    """Identify the inverse of the controller, ``K^{-1}(rho)``, by a Box-Jenkins PEM (T §5.1.3, "Inv").

    The input ``s = (1 - M) M r`` is noise-free and the output ``y_c = (1 - M)^2 y`` noisy, so
    ``y_c = K^{-1}(rho) s + (C/D) e`` is a standard open-loop identification problem.  With
    ``K(rho) = rho^T n(q^-1) / (d(q^-1)(1 - q^-1)^m)`` (the structure's numerators over its full
    denominator), ``K^{-1}(rho) = d (1 - q^-1)^m / (rho^T n)``: ``rho`` enters the denominator, and the
    prediction error is ``eps = (D/C) L (y_c - K^{-1}(rho) s)``, the error (5.10) up to its sign.

    Parameters
    ----------
    experiment : Experiment
        Open-loop data (filtered from zero initial state unless periodic, as in :func:`pem`).
    M : control.TransferFunction
        Reference model.
    structure : Structure
        Controller parameterisation; if all its numerators start with ``k`` zero coefficients
        (a delay), ``K^{-1}`` contains ``q^k``, applied by advancing the known ``s``.
    noise : (int, int)
        Orders ``(nc, nd)`` of the noise model ``C/D``.
    L : None, "plant" or control.TransferFunction
        Filter of the error, ``eps = L (K^{-1} s - y_c)``: T's ``L_i / (M (1 - M))`` in (5.10).
        ``None``: ``L = 1``, i.e. ``L_i = M (1 - M)``.  ``"plant"``: ``L = 1/(1 - M)^2``, i.e.
        ``L_i = M/(1 - M)``: the directly parameterised plant model ``G(rho) = M/((1 - M) K(rho))``
        of the remark in T §5.1.3, ``eps = G(rho) r - y``, whose noise model is ``H_v`` itself (so
        ``noise=(0, 0)`` is efficient for white output noise); it needs ``1 - M`` to have no other
        zeros on or outside the unit circle than the ones at 1 that the integrators cancel.  A
        transfer function (stable) filters ``s`` and ``y_c``.
    init, l1, cyclic, max_nfev, tol, l2
        As in :func:`pem`.  An initial controller with zeros outside the unit circle is replaced by
        the one with those zeros mirrored inside (same ``|K(e^{jw})|``), noted in ``info``.

    Returns
    -------
    TuningResult
        ``status`` is ``"optimal"``, ``"not converged (...)"`` or
        ``"stopped at the stability boundary of K^-1 ..."`` (the estimate's numerator has zeros on
        the unit circle: the data ask for a non-minimum-phase controller, whose inverse this method
        cannot represent; use CbT or EIV then, T §5.2.1).  ``info`` holds ``inverse_stable``,
        ``inverse_max_pole`` (largest zero modulus of ``K``) and the items of :func:`pem`.

    Raises
    ------
    InputError
        As :func:`pem`; also an unstable ``L``, ``L="plant"`` with ``1 - M`` non-minimum-phase, or an
        initial controller whose non-minimum-phase zeros cannot be mirrored within the structure.
    InputTypeError
        ``experiment``, ``structure`` or ``L`` of the wrong type.

    Notes
    -----
    In Case C1 the estimate is consistent whatever the noise model (the input ``s`` is noise-free),
    and efficient, with the covariance ``P_i = P_p`` (5.13)-(5.14) of the Cramér-Rao bound, when
    ``C/D`` matches the noise filter ``H_i^* = L_i H_ytilde/(M (1 - M))`` (5.11).  The criterion is
    non-convex (T §5.1.3, remarks); in Case C2 the estimate does not converge to ``rho_0`` (5.16).
    """
    t0 = time.perf_counter()
    sc, nc, nd = _setup(experiment, M, structure, noise, cyclic, "inverse_controller")
    n = structure.n_params + nc + nd
    _check_length(experiment.N, n, "the data")
    s, yc = _s_yc(sc)
    P = None
    lname = "1 (L_i = M(1 - M))"
    if L is None:
        x, yout = s, yc
    elif isinstance(L, str):
        if L != "plant":
            raise InputError(f"`L` must be None, 'plant' or a transfer function, got {L!r}.")
        m = structure.n_int
        ored = remove_unit_roots(sc.onum, m)
        if ored.size > 1 and _max_root(ored) >= 1:
            raise InputError("L='plant' needs 1 - M without zeros on or outside the unit circle other than the "
                             f"{m} at 1 that the integrators cancel (its other zeros have modulus up to "
                             f"{_max_root(ored):.4g}); use L=None.")
        # G(rho) r = d (1 - q^-1)^m / N(rho) * M/(1 - M) r = d / N(rho) * mn / ored r
        x = _filt(sc, sc.mn, ored, sc.exp.r)
        yout = sc.exp.y
        P = structure.den
        lname = "1/(1 - M)^2 (L_i = M/(1 - M), direct plant model)"
    else:
        ln, ld = qcoeffs(as_tf(L, experiment.Ts, "L"))
        if ld.size > 1 and _max_root(ld) >= 1:
            raise InputError("`L` must be stable (poles inside the unit circle).")
        x, yout = _filt(sc, ln, ld, s), _filt(sc, ln, ld, yc)
        lname = "given"
    phi = _phi(sc, structure) if (isinstance(init, str) and init == "ls") else None
    rho0, iname = _initial_rho(sc, M, structure, init, l1, s, phi)
    part, yy, rho0, info = _inverse_part(sc, structure, x, yout, rho0, P=P)
    info["L"] = lname
    C0, D0 = _hannan_rissanen(yy - part.w(rho0), nc, nd)
    t1 = time.perf_counter()
    fit = _pem_core(part, yy, nc, nd, rho0, C0, D0, cyclic=sc.cyclic, max_nfev=max_nfev, tol=tol)
    status = _inverse_status(fit, structure, info)
    if not info["inverse_stable"]:
        warnings.warn("inverse_controller: the estimate's numerator has zeros on the unit circle (K^-1 at its "
                      "stability limit); see result.status.", RuntimeWarning, stacklevel=2)
    return _finish(sc, M, structure, fit, rho0, iname, "Inverse controller (Box-Jenkins)", t0, t1, info, l2, status)


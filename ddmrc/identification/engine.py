"""The prediction-error engine of :mod:`ddmrc.identification` (T §2.3, §5.1.1, §5.1.3).

Every model of the subpackage is ``y = w(theta) + (C/D) e``, a plant part ``w`` and a free monic
ARMA noise model; :func:`pem_fit` minimises the prediction error ``eps = (D/C)(y - w)`` by Gauss-Newton
(:func:`scipy.optimize.least_squares`, trust-region reflective, analytic Jacobian) for any plant
part that gives ``w(theta)`` and ``(D/C) dw/dtheta`` (see the package docstring, "The engine").
Beside it the small helpers the fits share: argument checks, shifts and filters (from rest or in
periodic steady state), the Hannan-Rissanen ARMA initialisation.  These names serve the modules
of :mod:`ddmrc.identification`; they are not re-exported by it.
"""

import functools
import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from ..exceptions import InputError
from ..solve import blas_limits
from ..systems import polyval_q, roots_q

__all__ = []


# ----------------------------------------------------------------------------------------------------------------
# small helpers


def one_blas_thread(fn):
    """Run ``fn`` with one BLAS thread (:data:`ddmrc.solve.problem.BLAS_THREADS`).

    The Gauss-Newton steps factor tall, thin Jacobians (N x n, n small); threaded OpenBLAS made one
    Box-Jenkins fit 15x slower (0.15 s against 0.01 s, N = 2000) on the 2-core machine.
    """
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with blas_limits():
            return fn(*args, **kwargs)
    return wrapper


def check_order(x, name, low=0):
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)) or x < low:
        what = "a non-negative integer" if low == 0 else f"an integer >= {low}"
        raise InputError(f"`{name}` must be {what}, got {x!r}.")
    return int(x)


def check_noise_orders(noise):
    if not isinstance(noise, (tuple, list)) or len(noise) != 2:
        raise InputError(f"`noise` must be a pair (nc, nd) of non-negative integers (orders of the noise model "
                         f"C/D), got {noise!r}; e.g. noise=(2, 2), or noise=(0, 0) for output error.")
    nc, nd = noise
    for v, n in ((nc, "nc"), (nd, "nd")):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"`noise` = {noise!r}: {n} must be a non-negative integer (order of the noise "
                             f"model's {'numerator C' if n == 'nc' else 'denominator D'}).")
    return int(nc), int(nd)


def max_root(p):
    r = roots_q(p)
    return float(np.max(np.abs(r))) if r.size else 0.0


def is_stable_q(p):
    return max_root(p) < 1.0


def reflect_inside(p):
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


def shifts(z, lags, cyclic=False):
    """Rows ``z(t - k)`` for ``k`` in ``lags`` (zeros before the start, or circular), shape ``(len(lags), N)``."""
    N = z.size
    out = np.zeros((len(lags), N))
    for i, k in enumerate(lags):
        if cyclic:
            out[i] = np.roll(z, k)
        elif k < N:
            out[i, k:] = z[: N - k]
    return out


def filter_q(b, a, x, cyclic=False):
    """``b/a x`` along the last axis: from rest (``lfilter``) or in periodic steady state (circular, by FFT)."""
    if not cyclic:
        return lfilter(b, a, x, axis=-1)
    N = x.shape[-1]
    w = 2 * np.pi * np.arange(N // 2 + 1) / N
    return np.fft.irfft(polyval_q(b, w) / polyval_q(a, w) * np.fft.rfft(x, axis=-1), N, axis=-1)


def hannan_rissanen(v, nc, nd, n_ar=None):
    """Monic ``C``, ``D`` of an ARMA model ``D v = C e`` of ``v``, by Hannan-Rissanen (stable, minimum phase)."""
    if nc == 0 and nd == 0:
        return np.ones(1), np.ones(1)
    N = v.size
    if n_ar is None:
        n_ar = int(min(max(20, 3 * (nc + nd)), max(nc + nd + 1, N // 10)))
    t0 = n_ar
    if nc:
        X = shifts(v, range(1, n_ar + 1))[:, t0:]
        a = np.linalg.lstsq(X.T, v[t0:], rcond=None)[0]
        e = v - a @ shifts(v, range(1, n_ar + 1))
    else:
        e = v
        t0 = 0
    t1 = t0 + max(nc, nd)
    X = np.vstack([-shifts(v, range(1, nd + 1)), shifts(e, range(1, nc + 1))])[:, t1:]
    th = np.linalg.lstsq(X.T, v[t1:], rcond=None)[0]
    D = reflect_inside(np.concatenate([[1.0], th[:nd]]))
    C = reflect_inside(np.concatenate([[1.0], th[nd:]]))
    return C, D



# ----------------------------------------------------------------------------------------------------------------
# the engine


@dataclass
class PEMFit:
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


def pem_fit(part, y, nc, nd, th0, C0, D0, *, cyclic=False, free=None, max_nfev=200, tol=1e-10):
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
        if (nc == 0 or is_stable_q(C)) and (nd == 0 or is_stable_q(D)):
            w = part.w(tg)
            if w is not None:
                v = y - w
                e = filter_q(D, C, v, cyclic)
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
            rows.append(-shifts(filter_q([1.0], C, e, cyclic), range(1, nc + 1), cyclic))
        if nd:
            rows.append(shifts(filter_q([1.0], C, v, cyclic), range(1, nd + 1), cyclic))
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
    return PEMFit(theta=tg, C=C, D=D, loss=loss, converged=converged, status=int(res.status), message=res.message,
                nfev=int(res.nfev), njev=int(res.njev or 0), cov=cov, free=free, time=time.perf_counter() - t0)



def check_signal(x, name):
    a = np.asarray(x, dtype=float)
    if a.ndim > 1:
        a = np.squeeze(a)
    if a.ndim != 1:
        raise InputError(f"`{name}` must be a 1-D signal, got shape {np.shape(x)}.")
    if not np.all(np.isfinite(a)):
        raise InputError(f"`{name}` contains NaN or inf; remove or interpolate those samples.")
    return a


def check_length(N, n, what):
    need = max(4 * n, n + 20)
    if N < need:
        raise InputError(f"{what} have {N} samples for {n} parameters: too few data for a prediction-error fit. "
                         f"Use at least {need} samples (more parameters need more data), or lower the orders.")


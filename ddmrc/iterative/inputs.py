"""Checks of the arguments shared by the IFT entry points (signals, weights, steps, filters, parameters)."""

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError
from ..systems import as_tf, check_model, qcoeffs
from .runner import check_plant

__all__ = []

_DIRECTIONS = ("gauss-newton", "gradient", "bfgs")


def check_signal(x, name, n=None):
    """``x`` as a finite 1-D float signal (of ``n`` samples if given)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise InputError(f"`{name}` must be a 1-D signal with at least 2 samples.")
    if not np.all(np.isfinite(x)):
        raise InputError(f"`{name}` contains NaN or inf.")
    if n is not None and x.size != n:
        raise InputError(f"`{name}` has {x.size} samples but `r` has {n}: give one value per sample of `r`.")
    return x


def desired_output(r, M, yd, Ts):
    """``y^d``: ``M r`` (B (3)) or the given ``yd``; exactly one of them."""
    if (M is None) == (yd is None):
        raise InputError("give the desired output either as a reference model `M` (y^d = M r, B (3)) or as a "
                         "signal `yd`, not both and not neither.")
    if yd is not None:
        return check_signal(yd, "yd", r.size)
    b, a = check_model(M, Ts, "M")
    return lfilter(b, a, r)


def check_scale(scale, N):
    """The factor ``s`` of ``J = s sum(...)`` from ``'mean'``, ``'half-mean'``, ``'sum'`` or a number."""
    if isinstance(scale, str):
        table = {"mean": 1.0 / N, "half-mean": 0.5 / N, "sum": 1.0}
        if scale not in table:
            raise InputError(f"`scale` must be 'mean' (1/N), 'half-mean' (1/(2N), B (4)), 'sum' or a positive number, "
                             f"got {scale!r}.")
        return table[scale]
    if isinstance(scale, bool) or not np.isfinite(scale) or scale <= 0:
        raise InputError(f"`scale` must be 'mean', 'half-mean', 'sum' or a positive number, got {scale!r}.")
    return float(scale)


def time_weights(weights, N, name):
    """``i -> w(i)``: the time weights of iteration ``i`` (B §4.1), None for none."""
    if weights is None:
        return lambda i: None
    if callable(weights):
        def get(i):
            return weight_array(weights(i), N, name)
        return get
    w = weight_array(weights, N, name)
    return lambda i: w


def weight_array(w, N, name):
    """One finite, non-negative weight per sample (or None)."""
    if w is None:
        return None
    w = np.asarray(w, dtype=float)
    if w.shape != (N,):
        raise InputError(f"`{name}` must have one weight per sample ({N}), got shape {w.shape}.")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InputError(f"`{name}` must be finite and non-negative (B §4.1).")
    return w


def step_sizes(step, iterations):
    """``i -> gamma_i`` from a number, a sequence or a callable (B (7))."""
    if callable(step):
        return step
    if np.ndim(step) == 0:
        if isinstance(step, bool) or not np.isfinite(step) or step <= 0:
            raise InputError(f"`step` must be a positive number, a sequence or a callable i -> gamma_i, got {step!r}.")
        return lambda i: float(step)
    s = np.asarray(step, dtype=float).ravel()
    if s.size < iterations or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise InputError(f"`step` as a sequence needs {iterations} positive values (one per iteration), got {s.size}.")
    return lambda i: float(s[i])


def filter_coeffs(L, Ts, name):
    """q^-1 coefficients ``(num, den)`` of a frequency weight, or None."""
    if L is None:
        return None
    return qcoeffs(as_tf(L, Ts, name))


def check_common(iterations, direction, lam, hessian, max_halvings):
    """Check the arguments shared by every IFT scheme."""
    if isinstance(iterations, bool) or int(iterations) != iterations or iterations < 0:
        raise InputError(f"`iterations` must be a non-negative integer, got {iterations!r}.")
    if direction not in _DIRECTIONS:
        raise InputError(f"`direction` must be one of {_DIRECTIONS}, got {direction!r}.")
    if not np.isfinite(lam) or lam < 0:
        raise InputError(f"`lam` must be a non-negative weight of the control effort, got {lam!r}.")
    if hessian not in ("biased", "unbiased"):
        raise InputError(f"`hessian` must be 'biased' (B (8), one gradient experiment) or 'unbiased' (two "
                         f"independent gradient experiments), got {hessian!r}.")
    if int(max_halvings) != max_halvings or max_halvings < 0:
        raise InputError(f"`max_halvings` must be a non-negative integer, got {max_halvings!r}.")


def check_rho(rho0, n, name="rho0"):
    """``rho0`` as a finite float vector of ``n`` parameters."""
    rho = np.asarray(rho0, dtype=float).ravel()
    if rho.size != n:
        raise InputError(f"`{name}` has {rho.size} entries; the controller has {n} parameters.")
    if not np.all(np.isfinite(rho)):
        raise InputError(f"`{name}` contains NaN or inf.")
    return rho


def prepare_run(plant, r, M, yd, weights, weights_u, Ly, Lu, scale, y_limit):
    """The checked signals, weights, filters and divergence bound of a run on ``plant``."""
    check_plant(plant)
    Ts = float(plant.Ts)
    r = check_signal(r, "r")
    ydes = desired_output(r, M, yd, Ts)
    N = r.size
    lim = y_limit
    if lim is None:
        lim = 1e3 * max(np.abs(r).max(), np.abs(ydes).max(), 1e-12)
    return (Ts, r, ydes, N, check_scale(scale, N), time_weights(weights, N, "weights"),
            time_weights(weights_u, N, "weights_u"), filter_coeffs(Ly, Ts, "Ly"), filter_coeffs(Lu, Ts, "Lu"), lim)

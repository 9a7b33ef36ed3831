"""The Hamamoto-Fukuda-Sugie IFT scheme: feedback, then feedforward tuning (B §4.3): :func:`hfs`."""

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError
from ..montecarlo import seed_sequence
from ..polynomials import trim_q
from .descent import Problem, descend
from .gradient import admissible, deriv
from .inputs import check_common, check_rho, check_scale, check_signal, desired_output, time_weights
from .parameterisations import as_rational
from .results import HFSResult
from .runner import Runner, check_plant

__all__ = ["hfs"]


class _HFSFeedback(Problem):
    """Experiments A (test signal d at the output) and B (y_A injected at the plant input)."""

    def __init__(self, runner, K, d):
        self.runner, self.K, self.d = runner, K, d
        self.zero = np.zeros(d.size)

    def admissible(self, rho):
        return admissible(None, [self.K], rho)

    def normal(self, rho, i):
        out = self.runner.run(self.zero, self.K.coeffs(rho), d=self.d)
        if out is None:
            return None
        return {"e": out[0], "u": out[1]}

    def nominal(self, rho):
        out = self.runner.run(self.zero, self.K.coeffs(rho), d=self.d, nominal=True)
        return (np.full(self.d.size, np.inf),) * 2 if out is None else out

    def gradient(self, rho, st):
        out = self.runner.run(st["e"], self.K.coeffs(rho))          # Experiment B: u_f = y(rho_a)
        if out is None:
            raise InputError("Experiment B diverged; reduce the step size.")
        fy, fu = out
        return -deriv(self.K, rho, fy), -deriv(self.K, rho, fu)


class _HFSFeedforward(Problem):
    """Experiment C (the 2-DOF loop with F(rho_b) and fixed K) and D (r injected at the plant input)."""

    def __init__(self, runner, K_coeffs, F, r, yd, repeat_D):
        self.runner, self.kc, self.F, self.r, self.yd = runner, K_coeffs, F, r, yd
        self.kyd = lfilter(*K_coeffs, yd)
        self.repeat = repeat_D
        self.D = None

    def admissible(self, rho):
        return admissible(None, [self.F], rho)

    def _w(self, rho):
        b, a = self.F.coeffs(rho)
        return lfilter(trim_q(b), trim_q(a), self.r) + self.kyd

    def normal(self, rho, i):
        out = self.runner.run(self._w(rho), self.kc)
        if out is None:
            return None
        return {"e": out[0] - self.yd, "u": out[1]}

    def nominal(self, rho):
        out = self.runner.run(self._w(rho), self.kc, nominal=True)
        return (np.full(self.r.size, np.inf),) * 2 if out is None else (out[0] - self.yd, out[1])

    def gradient(self, rho, st):
        if self.D is None or self.repeat:
            out = self.runner.run(self.r, self.kc)                     # Experiment D: u_f = r
            if out is None:
                raise InputError("Experiment D diverged.")
            self.D = out
        ry, ru = self.D
        return deriv(self.F, rho, ry), deriv(self.F, rho, ru)


def hfs(plant, K, F, rho_K, rho_F, *, r, d, M=None, yd=None, iterations=(13, 10), step=0.2,
        direction="gauss-newton", lam=(0.0, 0.0), scale="mean", seed=None, tol=None, repeat_D=False,
        bfgs_init="identity", max_halvings=10, y_limit=None, nominal=True, progress=False):
    """The Hamamoto-Fukuda-Sugie IFT scheme: feedback, then feedforward tuning (B §4.3, B Fig. 4.13).

    The loop is ``u = F(rho_b) r + K(rho_a)(y^d - y)``, ``y^d = T_d r``: with ``F = T_d/P`` the
    tracking does not depend on ``K`` (conditional feedback), so ``K`` is tuned for low sensitivity
    and ``F`` for tracking, separately.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
    K, F : Structure or Rational
        Feedback and feedforward parameterisations.
    rho_K, rho_F : array_like
        Initial parameters (``K(rho_K)`` must stabilise the plant).
    r : array_like
        Reference of the feedforward experiments (C, D).
    d : array_like
        Test signal added at the plant output in Experiment A (``d = W n``, ``n`` white), any length.
    M : control.TransferFunction, optional
        ``T_d``, the desired closed loop (``y^d = T_d r``).
    yd : array_like, optional
        ``y^d`` given directly instead of ``M``.
    iterations : (int, int)
        Iterations of the feedback and of the feedforward phase.
    step : float, sequence or callable, or a tuple of two of them
        Step sizes (one for both phases, or a tuple ``(feedback, feedforward)``).
    direction : str or (str, str)
        As in :func:`ift`.
    lam : (float, float)
        ``lambda_a`` and ``lambda_b``.
    scale : str or float
        ``s`` of both criteria; ``||x||^2 = int_0^tf x^2`` is ``scale=Ts`` with the rectangle rule.
    seed : int, SeedSequence or Generator, optional
    tol : float, optional
        Stopping rule of B §4.3: stop a phase when ``J_k - J_{k+1} < tol``.
    repeat_D : bool
        Rerun Experiment D every iteration.  ``r_u = S r`` and ``r_y = P S r`` do not depend on
        ``rho_b`` (``K`` is fixed), so by default it runs once.
    bfgs_init, max_halvings, y_limit, nominal, progress
        As in :func:`ift`.

    Returns
    -------
    HFSResult

    Notes
    -----
    Not in T: B §4.3.  Feedback phase, ``J_fb(rho_a) = s (sum y^2 + lambda_a sum u^2)``.  Experiment A: ``u_f = 0``,
    ``y^d = 0``, the test signal ``d`` at the output, so ``y = S d``, ``u = -K y``.  Experiment B:
    ``d = 0``, ``u_f = y(rho_a)`` injected at the plant input gives ``f_y = P S y`` and ``f_u = S y``,
    and ``dy/drho_j = -K'_j f_y``, ``du/drho_j = -K'_j f_u`` (B uses ``u = K y``; the signs follow the
    negative feedback of B Fig. 4.13).  Feedforward phase with ``K`` fixed,
    ``J_ff(rho_b) = s (sum (y - y^d)^2 + lambda_b sum u^2)``: Experiment C runs the loop with
    ``F(rho_b)``, Experiment D injects ``u_f = r`` with ``d = y^d = 0`` and gives ``r_y = P S r``,
    ``r_u = S r``, so ``dy/drho_j = F'_j r_y``, ``du/drho_j = F'_j r_u``.  No ``1/K`` or ``1/F`` is
    needed, so neither must be minimum phase.  The plant's own noise acts in every experiment.
    """
    check_plant(plant)
    Ts = float(plant.Ts)
    Kr, Fr = as_rational(K, "K"), as_rational(F, "F")
    rho_K = check_rho(rho_K, Kr.n_params, "rho_K")
    rho_F = check_rho(rho_F, Fr.n_params, "rho_F")
    r = check_signal(r, "r")
    d = check_signal(d, "d")
    ydes = desired_output(r, M, yd, Ts)
    def pair(x):
        return tuple(x) if isinstance(x, (tuple, list)) and len(x) == 2 else (x, x)
    its, dirs, lams = pair(iterations), pair(direction), pair(lam)
    steps = pair(step) if isinstance(step, tuple) else (step, step)   # a tuple: one step per phase
    for k in range(2):
        check_common(its[k], dirs[k], lams[k], "biased", max_halvings)
    ss = seed_sequence(seed)
    s_fb, s_ff = ss.spawn(2)
    lim_fb = y_limit if y_limit is not None else 1e3 * max(np.abs(d).max(), 1e-12)
    runner = Runner(plant, s_fb, lim_fb)
    none = time_weights(None, d.size, "weights")
    fb = descend(_HFSFeedback(runner, Kr, d), rho_K, iterations=int(its[0]), step=steps[0], direction=dirs[0],
                  lam=lams[0], wy_of=none, wu_of=none, Ly=None, Lu=None, s=check_scale(scale, d.size), hessian="biased",
                  max_halvings=int(max_halvings), tol=tol, nominal=nominal, progress=progress, bfgs_init=bfgs_init,
                  method="HFS feedback (J_fb)", make_controller=lambda rho: Kr.controller(rho, Ts),
                  settings=dict(phase="feedback"), runner=runner, desc="HFS feedback")
    lim_ff = y_limit if y_limit is not None else 1e3 * max(np.abs(r).max(), np.abs(ydes).max(), 1e-12)
    runner2 = Runner(plant, s_ff, lim_ff)
    kc = Kr.coeffs(fb.rho)
    kc = (trim_q(kc[0]), trim_q(kc[1]))
    none2 = time_weights(None, r.size, "weights")
    ff = descend(_HFSFeedforward(runner2, kc, Fr, r, ydes, repeat_D), rho_F, iterations=int(its[1]), step=steps[1],
                  direction=dirs[1], lam=lams[1], wy_of=none2, wu_of=none2, Ly=None, Lu=None,
                  s=check_scale(scale, r.size),
                  hessian="biased", max_halvings=int(max_halvings), tol=tol, nominal=nominal, progress=progress,
                  bfgs_init=bfgs_init, method="HFS feedforward (J_ff)",
                  make_controller=lambda rho: Fr.controller(rho, Ts), settings=dict(phase="feedforward"),
                  runner=runner2, desc="HFS feedforward")
    return HFSResult(feedback=fb, feedforward=ff, K=fb.controller, F=ff.controller,
                     experiments=fb.experiments + ff.experiments)

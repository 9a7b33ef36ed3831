"""The finite-data designs of T §3.5 as convex problems: line bounds and H-infinity bounds by cutting planes.

Both minimise the least-squares criterion ``||A rho - b||^2`` of a :class:`~ddmrc.solve.LinearProblem` over
``rho`` and a bound ``t >= 0`` on an H-infinity norm ``||H(rho)||_inf`` of a realisation affine in ``rho``
(:func:`~ddmrc.solve.lmi.norm_constraints`), subject to

* :func:`solve_line_bound`: ``|c_k - D_k rho| <= b_k - c2 t`` at given frequencies (Theorem 3.6);
* :func:`solve_fir_bound`: ``||sum_s theta_j(rho, t)_s q^-s||_inf <= delta0 - c2 t`` for FIR models ``theta_j``
  affine in ``(rho, t)`` (Theorem 3.7, (3.32)), either by the bounded real lemma (one LMI per model) or by
  cutting planes: the semi-infinite constraint imposed at a working set of frequencies (first the DFT
  lines) that grows by the violated local maxima of ``|theta_j(e^{jw})|`` until none is violated.

A solve that fails numerically (as interior-point solvers may on infeasible problems) is followed by a
relaxation (the norm on a grid, the constraints at fewer frequencies): if the relaxation is infeasible, so
is the problem.  Statuses become :class:`~ddmrc.InfeasibleError` / :class:`~ddmrc.SolverError` through
:mod:`ddmrc.solve.conic`.  This module knows nothing about control.
"""

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from scipy.optimize import minimize_scalar

from ..exceptions import InfeasibleError, SolverError
from .conic import CLARABEL_DESIGN, check_status, run_conic
from .lmi import fir_brl_constraints, norm_constraints

__all__ = ["BoundOutcome", "solve_line_bound", "solve_fir_bound", "fir_violations", "RELAXATION_NOTE"]

#: Appended to the message of an :class:`~ddmrc.InfeasibleError` certified by a relaxation.
RELAXATION_NOTE = (" (Certified by a relaxation (the grid norm, the constraints at fewer frequencies), which is "
                   "infeasible; the solver failed on the problem itself.)")


@dataclass
class BoundOutcome:
    """What :func:`solve_line_bound` and :func:`solve_fir_bound` return.

    Attributes
    ----------
    rho : ndarray
        The optimum.
    t : float
        The bound ``t`` at the optimum (NaN when the problem has none).
    status : str
        The solver's status, ``"optimal"`` or ``"optimal_inaccurate"``.
    solve_time : float
        Seconds in the solver(s).
    iterations : int
        Cutting-plane iterations (1 for one solve).
    n_cuts : list of int or None
        Size of each model's working set at the end (None without cutting planes).

    Notes
    -----
    The solution of the designs T §3.5 proposes after Theorems 3.6 and 3.7.
    """

    rho: np.ndarray
    t: float
    status: str
    solve_time: float = 0.0
    iterations: int = 1
    n_cuts: list = None


def _options(solver, options):
    return {**(CLARABEL_DESIGN if solver == "CLARABEL" else {}), **(options or {})}


def _objective(prob, rho):
    scale = 1.0 / max(float(prob.b @ prob.b), float(np.linalg.norm(prob.A, 2)) ** 2 * 1e-6, 1e-300)
    return cp.Minimize(scale * cp.sum_squares(prob.A @ rho - prob.b))


def _attempt(pr, solver, options, what):
    """Solve; ``(status, seconds, failure)`` with ``failure`` the SolverError of a crash, or None."""
    try:
        status, sec = run_conic(pr, solver, _options(solver, options), what=what)
    except SolverError as e:
        return "error", 0.0, e
    return status, sec, None


def _relaxation_infeasible(pr, solver, options, what):
    status, sec, fail = _attempt(pr, solver, options, what)
    return fail is None and status == "infeasible", sec


def solve_line_bound(prob, c, D, b0, c2, km, *, norm, n_grid, solver, solver_options, infeasible):
    """``min ||A rho - b||^2`` s.t. ``|c_k - D_k rho| <= b0_k - c2 t`` and ``t >= ||H(rho)||_inf`` (Theorem 3.6).

    Parameters
    ----------
    prob : LinearProblem
        The criterion.
    c : ndarray of complex, shape (n_freq,)
        Affine part of the line constraints.
    D : ndarray of complex, shape (n_freq, n_params)
        Their linear part.
    b0 : ndarray, shape (n_freq,)
        Constant part of the bound at each line.
    c2 : float
        Coefficient of ``t`` in the bound.
    km : AffineStateSpace
        The realisation of ``H(rho)`` (:func:`~ddmrc.solve.lmi.norm_constraints`).
    norm : {"lmi", "grid"}
        How ``t >= ||H(rho)||_inf`` is imposed.
    n_grid : int
        Frequencies of ``norm="grid"``.
    solver : str
        cvxpy solver.
    solver_options : dict or None
        Passed to ``cvxpy.Problem.solve`` (over ddmrc's Clarabel tolerances, 1e-9).
    infeasible : str
        Message of the :class:`~ddmrc.InfeasibleError`.

    Returns
    -------
    BoundOutcome
        The optimum.

    Raises
    ------
    InfeasibleError
        When the solver certifies infeasibility, or, after an LMI solve failed, the grid relaxation does.
    SolverError
        When the solver fails otherwise.

    Notes
    -----
    The design T §3.5 proposes after Theorem 3.6: (3.16) with the bound of the theorem, convex because
    ``||(1 - M)K(rho)||_inf`` enters through an LMI.
    """
    what = "the Theorem 3.6 design"

    def build(nrm):
        rho = cp.Variable(D.shape[1])
        t = cp.Variable(nonneg=True)
        g = c - D @ rho
        cons = [cp.SOC(b0 - c2 * t, cp.vstack([cp.real(g), cp.imag(g)]), axis=0)]
        cons += norm_constraints(km, rho, t, nrm, n_grid if nrm == "grid" else 256)
        return cp.Problem(_objective(prob, rho), cons), rho, t

    pr, rho, t = build(norm)
    status, st, fail = _attempt(pr, solver, solver_options, what)
    if fail is not None or status not in ("optimal", "optimal_inaccurate", "infeasible"):
        if norm == "lmi":
            pr2, _, _ = build("grid")
            relaxed, _ = _relaxation_infeasible(pr2, solver, solver_options, what)
            if relaxed:
                raise InfeasibleError(infeasible + " (Certified by the relaxation with the grid norm, which is "
                                      f"infeasible; {solver} failed on the LMI problem itself.)")
        raise SolverError(f"the solver {solver} failed on the Theorem 3.6 design (status {pr.status!r}"
                          f"{'; ' + str(fail.__cause__ or fail) if fail else ''}); try solver='SCS' or norm='grid'.")
    check_status(status, solver, what=what, infeasible=infeasible)
    return BoundOutcome(np.asarray(rho.value, dtype=float), float(t.value), status, st, 1, None)


def solve_fir_bound(prob, Np, models, delta0, c2, km, *, norm, n_grid, hinf, solver, solver_options, tol, max_iter,
                    oversample, infeasible, what="the FIR design"):
    """``min ||A rho - b||^2`` s.t. ``||Gamma^T theta_j||_inf <= delta0 - c2 t`` for every FIR model
    ``theta_j = a_j + B_j rho + e_j t`` (and ``t >= ||H(rho)||_inf`` if ``km`` is given).

    Parameters
    ----------
    prob : LinearProblem
        The criterion.
    Np : int
        Length of the FIR models.
    models : list of (ndarray, ndarray, ndarray)
        ``(a_j, B_j, e_j)`` of each model, shapes ``(Np,)``, ``(Np, n_params)``, ``(Np,)``.
    delta0, c2 : float
        The bound ``delta0 - c2 t``.
    km : AffineStateSpace or None
        The realisation of ``H(rho)``; None: no ``t`` term (``t`` stays free and is reported as found).
    norm : {"lmi", "grid"}
        How ``t >= ||H(rho)||_inf`` is imposed (:func:`~ddmrc.solve.lmi.norm_constraints`).
    n_grid : int
        Frequencies of ``norm="grid"``.
    hinf : {"cutting-plane", "lmi"}
        Cutting planes on the frequencies, or the bounded real lemma (one LMI of size ``Np + 1`` per model).
    solver : str
        cvxpy solver.
    solver_options : dict or None
        Passed to ``cvxpy.Problem.solve``.
    tol : float
        Relative tolerance of the cutting planes.
    max_iter : int
        Cutting-plane iterations.
    oversample : int
        FFT oversampling of the frequency check.
    infeasible : str
        Message of the :class:`~ddmrc.InfeasibleError`.
    what : str
        The design's name in the message of a :class:`~ddmrc.SolverError`.

    Returns
    -------
    BoundOutcome
        ``t`` is NaN when the solver left it undetermined.

    Raises
    ------
    InfeasibleError
        When the solver (or a relaxation after a failed solve, :data:`RELAXATION_NOTE`) certifies infeasibility.
    SolverError
        When the solver fails, or the cutting planes do not converge.

    Notes
    -----
    T (3.32) with the bound of Theorem 3.7 (or a fixed bound): the LMI "based on a state-space
    representation of the FIR model", or the same optimum by second-order cones at the frequencies that bind.
    """
    n = prob.A.shape[1]
    lines = [2 * np.pi * np.arange(Np // 2 + 1) / Np for _ in models]

    def build(mode, W=None, nrm=norm):
        rho = cp.Variable(n)
        t = cp.Variable(nonneg=True)
        delta = delta0 - c2 * t
        cons = [] if km is None else norm_constraints(km, rho, t, nrm, n_grid if nrm == "grid" else 256)
        for j, (a, B, e) in enumerate(models):
            if mode == "lmi":
                cons += fir_brl_constraints(a + B @ rho + e * t, delta)[0]
            else:
                E = np.exp(-1j * np.outer(W[j], np.arange(Np)))
                h = E @ a + (E @ B) @ rho + (E @ e) * t
                cons.append(cp.SOC(delta * np.ones(W[j].size), cp.vstack([cp.real(h), cp.imag(h)]), axis=0))
        return cp.Problem(_objective(prob, rho), cons), rho, t

    def fail_msg(status, fail):
        return (f"the solver {solver} failed on {what} ({str(fail.__cause__ or fail) if fail else status}); "
                "try solver='SCS' or hinf='cutting-plane'.")

    def done(rho, t, status, sec, it, cuts):
        tv = float(t.value) if t.value is not None else np.nan
        return BoundOutcome(np.asarray(rho.value, dtype=float), tv, status, sec, it, cuts)

    if hinf == "lmi":
        pr, rho, t = build("lmi")
        status, sec, fail = _attempt(pr, solver, solver_options, what)
        if fail is None and status in ("optimal", "optimal_inaccurate", "infeasible"):
            check_status(status, solver, what=what, infeasible=infeasible)
            if rho.value is None:
                raise SolverError(fail_msg(status, None))
            return done(rho, t, status, sec, 1, None)
        # relaxation: the constraints at the DFT lines only, grid norm; infeasible there => infeasible
        relaxed, _ = _relaxation_infeasible(build("cuts", lines, "grid")[0], solver, solver_options, what)
        if relaxed:
            raise InfeasibleError(infeasible + RELAXATION_NOTE)
        raise SolverError(fail_msg(f"status {pr.status!r}", fail))
    nfft = 1 << int(np.ceil(np.log2(max(int(oversample), 2) * Np)))
    W = [w.copy() for w in lines]
    sec = 0.0
    it = 0
    while True:
        it += 1
        if it > max_iter:
            raise SolverError(fail_msg(f"the cutting-plane scheme did not converge in {max_iter} iterations", None))
        pr, rho, t = build("cuts", W)
        status, s, fail = _attempt(pr, solver, solver_options, what)
        sec += s
        if fail is not None or status not in ("optimal", "optimal_inaccurate", "infeasible"):
            if norm == "lmi" and km is not None:       # a relaxation can still certify infeasibility
                relaxed, s2 = _relaxation_infeasible(build("cuts", W, "grid")[0], solver, solver_options, what)
                sec += s2
                if relaxed:
                    raise InfeasibleError(infeasible + RELAXATION_NOTE)
            raise SolverError(fail_msg(pr.status, fail))
        check_status(status, solver, what=what, infeasible=infeasible)
        if rho.value is None:
            raise SolverError(fail_msg(status, None))
        r = np.asarray(rho.value, dtype=float)
        tv = float(t.value) if t.value is not None else 0.0
        dv = delta0 - c2 * tv
        added = False
        for j, (a, B, e) in enumerate(models):
            new = fir_violations(a + B @ r + e * tv, dv, nfft, tol)
            if new.size:
                W[j] = np.concatenate([W[j], new])
                added = True
        if not added:
            return BoundOutcome(r, tv, status, sec, it, [w.size for w in W])


def fir_violations(theta, bound, nfft, tol):
    """Local maxima of ``|sum_s theta_s e^{-jws}|`` in ``[0, pi]`` above ``bound (1 + tol)``, refined.

    Parameters
    ----------
    theta : ndarray, shape (Np,)
        FIR coefficients.
    bound : float
        The bound.
    nfft : int
        Size of the FFT grid on which the maxima are sought (then refined by a bounded scalar search).
    tol : float
        Relative tolerance.

    Returns
    -------
    ndarray
        The frequencies (rad/sample) of the violated maxima: the cuts the scheme adds.

    Notes
    -----
    The separation step of the cutting planes on T (3.32).  Every local maximum of the grid within 5 % of the
    bound is refined: near a maximum the grid (>= 16 points per degree of the trigonometric polynomial) is
    within (pi/16)^2/2 < 2 % of the true peak (Bernstein on ``|H|''``).
    """
    H = np.abs(np.fft.fft(theta, nfft))[: nfft // 2 + 1]
    wg = 2 * np.pi * np.arange(H.size) / nfft
    Hp = np.concatenate([[H[1]], H, [H[-2]]])               # |H| is even about 0 and pi
    cand = np.flatnonzero((Hp[1:-1] >= Hp[:-2]) & (Hp[1:-1] >= Hp[2:]) & (H > 0.95 * bound))
    out = []
    k = np.arange(theta.size)
    for i in cand:
        lo, hi = wg[max(i - 1, 0)], wg[min(i + 1, H.size - 1)]
        res = minimize_scalar(lambda x: -abs(np.exp(-1j * x * k) @ theta), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        x, v = (res.x, -res.fun) if -res.fun > H[i] else (wg[i], H[i])
        if v > bound * (1 + tol):
            out.append(x)
    return np.asarray(out, dtype=float)

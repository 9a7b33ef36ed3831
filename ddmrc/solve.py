"""Solvers for the linear-in-rho problems of ddmrc.

Every estimator reduces its data to

* a least-squares criterion ``||A rho - b||^2`` (:class:`LinearProblem`), optionally with linear
  equality constraints ``A_eq rho = b_eq``;
* optionally a set of second-order-cone stability constraints
  ``|c_k - d_k^T rho| <= bound_k`` at frequencies ``w_k`` (:class:`StabilityConstraint`,
  T (3.10), (3.16)).

:func:`solve_problem` finds the global optimum.  Unconstrained problems are solved in closed
form (QR).  Constrained problems are solved by an exact active-set (cutting-plane) scheme: in
the coordinates ``z = R (rho - rho_ls)`` the criterion is ``||z||^2 + const``; the SOCP is solved
through cvxpy with Clarabel on a working set of frequencies, the most violated frequencies are
added, and the loop ends when the solution satisfies the constraints at *every* frequency.  The
optimum of a relaxation that is feasible for the full problem is the optimum of the full
problem, so the result is the true optimum, at a fraction of the cost of the full SOCP when few
constraints are active.  ``method="direct"`` solves the full SOCP in one cvxpy call instead.
This module knows nothing about control.
"""

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .exceptions import InfeasibleError, InputError, SolverError

__all__ = ["LinearProblem", "StabilityConstraint", "SolveOutcome", "solve_problem"]


@dataclass
class LinearProblem:
    """The criterion ``||A rho - b||^2`` with optional equalities ``A_eq rho = b_eq``."""

    A: np.ndarray
    b: np.ndarray
    A_eq: np.ndarray = None
    b_eq: np.ndarray = None

    def criterion(self, rho):
        """Value of ``||A rho - b||^2``."""
        r = self.A @ rho - self.b
        return float(r @ r)


@dataclass
class StabilityConstraint:
    """Constraints ``|c_k - D_k rho| <= bound_k`` at the frequencies ``w`` (rad/sample).

    ``c - D rho`` is the estimate ``Delta-hat(e^{j w_k}, rho)`` of the transfer function
    ``Delta(rho) = Ms - K(rho)(1 - Ms)G`` of Theorem 3.1, and ``bound = delta_N``.
    """

    c: np.ndarray
    D: np.ndarray
    bound: np.ndarray
    w: np.ndarray
    description: str = ""
    info: dict = field(default_factory=dict)

    def values(self, rho):
        """``Delta-hat(e^{j w_k}, rho)`` at every constraint frequency."""
        return self.c - self.D @ np.asarray(rho, dtype=float)

    def delta_hat(self, rho):
        """``max_k |Delta-hat(e^{j w_k}, rho)|`` (T (3.7), (3.15))."""
        return float(np.max(np.abs(self.values(rho))))

    def violation(self, rho):
        """``|Delta-hat_k| - bound_k`` at every frequency (positive where violated)."""
        return np.abs(self.values(rho)) - self.bound


@dataclass
class SolveOutcome:
    """What :func:`solve_problem` returns."""

    rho: np.ndarray
    status: str
    criterion: float
    active: np.ndarray = None
    iterations: int = 0
    working_set: np.ndarray = None
    solve_time: float = 0.0


def _nullspace_param(problem):
    """rho = rho_p + N zeta for the equality constraints (or identity)."""
    n = problem.A.shape[1]
    if problem.A_eq is None:
        return np.zeros(n), np.eye(n)
    Aeq = np.atleast_2d(np.asarray(problem.A_eq, dtype=float))
    beq = np.atleast_1d(np.asarray(problem.b_eq, dtype=float))
    rho_p, *_ = np.linalg.lstsq(Aeq, beq, rcond=None)
    if np.linalg.norm(Aeq @ rho_p - beq) > 1e-9 * max(1.0, np.linalg.norm(beq)):
        raise InfeasibleError("the equality constraints A_eq rho = b_eq are inconsistent.")
    N = sla.null_space(Aeq)
    return rho_p, N


def _qr_ls(A, b):
    Q, R = sla.qr(A, mode="economic", check_finite=False)
    d = np.abs(np.diag(R))
    scale = max(d.max() if d.size else 0.0, np.linalg.norm(b), 1e-300)
    if d.size == 0 or d.min() <= 1e-10 * scale:
        raise InputError(
            "the criterion matrix is rank deficient: the data do not determine all controller parameters. "
            "Increase `l1` (more correlation lags than parameters are needed), use a richer excitation, "
            "or reduce the number of parameters.")
    qb = Q.T @ b
    x = sla.solve_triangular(R, qb, check_finite=False)
    res0 = float(b @ b - qb @ qb)
    return x, R, max(res0, 0.0)


def _socp_z(g, H, bound, n, solver):
    """min ||z||^2 s.t. |g_k - H_k z| <= bound_k, complex g, H; returns (z, status)."""
    import cvxpy as cp

    z = cp.Variable(n)
    re = np.real(g) - np.real(H) @ z
    im = np.imag(g) - np.imag(H) @ z
    cons = [cp.SOC(bound, cp.vstack([re, im]), axis=0)]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(z)), cons)
    try:
        prob.solve(solver=solver)
    except cp.error.SolverError as e:
        raise SolverError(f"the conic solver {solver} failed on the stability-constrained problem ({e}). "
                          "Try another solver (solver='SCS' or 'ECOS'), or rescale the data.") from e
    return z.value, prob.status


def solve_problem(problem, constraint=None, *, method="active-set", solver=None, tol=1e-6,
                  max_iter=100, batch=20):
    """Global optimum of ``||A rho - b||^2`` subject to the stability constraints.

    Parameters
    ----------
    problem : LinearProblem
    constraint : StabilityConstraint, optional
        ``None``: unconstrained (closed form).
    method : {"active-set", "direct"}
        Exact active-set scheme (default), or the full SOCP in one cvxpy call.
    solver : str, optional
        cvxpy solver name, default ``"CLARABEL"``.
    tol : float
        Relative feasibility tolerance: a constraint counts as satisfied when
        ``|Delta-hat_k| <= bound_k (1 + tol)``; it is reported active when within ``tol`` of the bound.
    max_iter : int
        Maximum number of active-set iterations.
    batch : int
        Maximum number of violated frequencies added per iteration (besides local maxima).

    Returns
    -------
    SolveOutcome

    Raises
    ------
    InfeasibleError
        When no parameter vector satisfies the constraints.
    SolverError
        When the conic solver fails.
    """
    t0 = time.perf_counter()
    solver = solver or "CLARABEL"
    A = np.asarray(problem.A, dtype=float)
    b = np.asarray(problem.b, dtype=float)
    rho_p, Nsp = _nullspace_param(problem)
    Az = A @ Nsp
    bz = b - A @ rho_p
    x_ls, R, res0 = _qr_ls(Az, bz)
    rho_ls = rho_p + Nsp @ x_ls
    if constraint is None:
        return SolveOutcome(rho_ls, "optimal", problem.criterion(rho_ls), None, 0, None,
                            time.perf_counter() - t0)

    c = np.asarray(constraint.c, dtype=complex)
    D = np.asarray(constraint.D, dtype=complex)
    bound = np.broadcast_to(np.asarray(constraint.bound, dtype=float), c.shape).copy()
    Dz = D @ Nsp
    g_all = c - D @ rho_ls                     # Delta-hat at the LS solution
    n = Az.shape[1]

    def viol(z):
        v = g_all - (Dz @ sla.solve_triangular(R, z, check_finite=False) if z is not None else 0)
        return np.abs(v) - bound

    if method == "direct":
        Hz = sla.solve_triangular(R, Dz.T, trans="T", check_finite=False).T
        z, status = _socp_z(g_all, Hz, bound, n, solver)
        it, W = 1, np.arange(c.size)
    elif method == "active-set":
        z = np.zeros(n)
        v = viol(None)
        W = np.zeros(0, dtype=int)
        it = 0
        status = "optimal"
        while True:
            bad = np.flatnonzero(v > tol * bound)
            if bad.size == 0:
                break
            it += 1
            if it > max_iter:
                raise SolverError(f"the active-set scheme did not converge in {max_iter} iterations "
                                  "(max violation {:.3g}); try method='direct'.".format(v.max()))
            # local maxima of the violation first, then the worst ones
            vm = np.pad(v, 1, constant_values=-np.inf)
            locmax = bad[(vm[bad + 1] >= vm[bad]) & (vm[bad + 1] >= vm[bad + 2])]
            worst = bad[np.argsort(v[bad])[::-1][:batch]]
            new = np.setdiff1d(np.union1d(locmax, worst), W)
            if new.size == 0:
                raise SolverError("the active-set scheme stalled: the conic solver returned a point that "
                                  "violates constraints already in its working set; try method='direct' "
                                  "or a looser `tol`.")
            W = np.union1d(W, new)
            Hz = sla.solve_triangular(R, Dz[W].T, trans="T", check_finite=False).T
            z, status = _socp_z(g_all[W], Hz, bound[W], n, solver)
            if status in ("infeasible", "infeasible_inaccurate"):
                break
            if z is None:
                break
            v = viol(z)
    else:
        raise InputError(f"`method` must be 'active-set' or 'direct', got {method!r}.")

    if status in ("infeasible", "infeasible_inaccurate"):
        raise InfeasibleError(
            f"no controller in the structure satisfies the stability constraints {constraint.description} "
            f"|Delta-hat(w_k)| <= {bound.min():.4g} at the {c.size} constraint frequencies "
            "(infeasible already for a subset of them). The stability condition delta(rho) < 1 cannot be met: "
            "reconsider the reference model (or Ms) as in T §3.6.1, the controller structure, or delta_N.")
    if z is None or status not in ("optimal", "optimal_inaccurate"):
        raise SolverError(f"the conic solver {solver} returned status {status!r} on the stability-constrained "
                          "problem; try solver='SCS', method='direct', or rescale the data.")
    x = x_ls + sla.solve_triangular(R, z, check_finite=False)
    rho = rho_p + Nsp @ x
    v = np.abs(c - D @ rho) - bound
    if np.max(v) > 10 * tol * bound.max():
        raise SolverError(f"the solver's answer violates the stability constraints by {np.max(v):.3g}; "
                          "try a tighter solver tolerance or method='direct'.")
    active = v > -tol * bound
    status = "optimal" if not active.any() else "optimal (constraints active)"
    return SolveOutcome(rho, status, problem.criterion(rho), active, it, W, time.perf_counter() - t0)

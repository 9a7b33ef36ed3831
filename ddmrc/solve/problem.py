"""Solvers for the linear-in-rho problems of ddmrc.

Every estimator reduces its data to

* a least-squares criterion ``||A rho - b||^2`` (:class:`LinearProblem`), optionally with linear
  equality constraints ``A_eq rho = b_eq``;
* optionally a set of second-order-cone stability constraints
  ``|c_k - d_k^T rho| <= bound_k`` at frequencies ``w_k`` (:class:`StabilityConstraint`,
  T (3.10), (3.16)).

:func:`solve_problem` finds the global optimum.  Unconstrained problems are solved in closed
form: Cholesky factor ``R`` of ``A^T A`` and the corrected semi-normal equations (Householder QR
when ``A`` is ill-conditioned).  Constrained problems are solved by an exact active-set
(cutting-plane) scheme: in the coordinates ``z = R (rho - rho_ls)`` the criterion is
``||z||^2 + const``; the SOCP is solved through cvxpy with Clarabel on a working set ``W`` of
frequencies, the most violated frequencies are added, and the loop ends when the solution
satisfies the constraints at *every* frequency.  The optimum of a relaxation that is feasible for
the full problem is the optimum of the full problem, so the result is the true optimum, at a
fraction of the cost of the full SOCP when few constraints are active.  Each working-set SOCP is
solved in the span of its constraint rows (``2 |W|`` variables instead of ``n_params``; the
minimum-norm solution lies there, so this is exact).  ``method="direct"`` solves the full SOCP in
one cvxpy call instead.
This module knows nothing about control.
"""

import time
from contextlib import nullcontext
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from ..exceptions import InfeasibleError, InputError, SolverError
from .conic import CLARABEL_TIGHT, OK, check_status, other_solver, run_conic
from .minmax import nullspace_param, relaxed_bound, smallest_bound

try:
    from threadpoolctl import threadpool_limits as _threadpool_limits
except ImportError:                                   # optional: without it the BLAS default is kept
    _threadpool_limits = None

__all__ = ["LinearProblem", "StabilityConstraint", "SolveOutcome", "solve_problem", "solver_tolerance", "blas_limits",
           "BLAS_THREADS", "RANK_TOL", "set_blas_threads"]


@dataclass
class LinearProblem:
    """The criterion ``||A rho - b||^2`` with optional equalities ``A_eq rho = b_eq``.

    Attributes
    ----------
    A : ndarray, shape (m, n_params)
        Criterion matrix.
    b : ndarray, shape (m,)
        Criterion vector.
    A_eq : ndarray, shape (p, n_params), optional
        Equality constraints (None: none).
    b_eq : ndarray, shape (p,), optional
        Their right-hand side.

    Notes
    -----
    The estimators of ddmrc that are linear in ``rho`` reduce their data to this criterion: CbT with
    ``f(rho) = b - A rho`` in ``J_{N,l1} = f^T f`` (2.30)-(2.31), EIV with
    ``J_eiv = ||r-hat - R-hat rho||^2`` (5.26), the model-based design with the least squares (5.46),
    VRFT with least squares or instrumental variables (5.4).  No estimator sets the equalities at
    present; :func:`solve_problem` supports them.
    """

    A: np.ndarray
    b: np.ndarray
    A_eq: np.ndarray = None
    b_eq: np.ndarray = None

    def criterion(self, rho):
        """Value of ``||A rho - b||^2``.

        Parameters
        ----------
        rho : ndarray
            Parameters.

        Returns
        -------
        float
            The criterion (equalities are not checked).
        """
        r = self.A @ rho - self.b
        return float(r @ r)


@dataclass
class StabilityConstraint:
    """Constraints ``|c_k - D_k rho| <= bound_k`` at the frequencies ``w`` (rad/sample).

    ``c - D rho`` is the estimate ``Delta-hat(e^{j w_k}, rho)`` of the transfer function
    ``Delta(rho) = Ms - K(rho)(1 - Ms)G`` of Theorem 3.1, and ``bound = delta_N``.

    Attributes
    ----------
    c : ndarray of complex, shape (n_freq,)
        Affine part of ``Delta-hat`` at each frequency.
    D : ndarray of complex, shape (n_freq, n_params)
        Linear part.
    bound : ndarray, shape (n_freq,)
        Bound at each frequency (``delta_N``, or a frequency-dependent bound).
    w : ndarray, shape (n_freq,)
        Frequencies in rad/sample.
    description : str
        Which estimate this is (for reports).
    info : dict
        Estimator-specific details (lines, windows, ...).

    Notes
    -----
    One second-order cone per frequency: the constraints of T (3.10) (windowed spectra, divided by
    ``|Phi_r-hat|``) and (3.16) (periodic data).
    """

    c: np.ndarray
    D: np.ndarray
    bound: np.ndarray
    w: np.ndarray
    description: str = ""
    info: dict = field(default_factory=dict)

    def values(self, rho):
        """``Delta-hat(e^{j w_k}, rho)`` at every constraint frequency.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray of complex
            ``c - D rho``.
        """
        return self.c - self.D @ np.asarray(rho, dtype=float)

    def delta_hat(self, rho):
        """``max_k |Delta-hat(e^{j w_k}, rho)|``.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        float
            The estimate ``delta-hat(rho)`` of T (3.7) or (3.15).
        """
        return float(np.max(np.abs(self.values(rho))))

    def violation(self, rho):
        """``|Delta-hat_k| - bound_k`` at every frequency (positive where violated).

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray
            One value per frequency.
        """
        return np.abs(self.values(rho)) - self.bound


@dataclass
class SolveOutcome:
    """What :func:`solve_problem` returns.

    Attributes
    ----------
    rho : ndarray
        The optimum.
    status : str
        ``"optimal"``, ``"optimal (constraints active)"``, possibly followed by
        ``", solver accuracy reduced (cvxpy status 'optimal_inaccurate')"``.
    criterion : float
        ``||A rho - b||^2`` at the optimum.
    active : ndarray of bool or None
        Which constraint frequencies are active (None when unconstrained).
    iterations : int
        Active-set iterations (0 when unconstrained).
    working_set : ndarray or None
        The constraint indices of the last SOCP (sorted).
    solve_time : float
        Seconds in the solver.
    multipliers : ndarray or None
        Cone multipliers of the working set, when the solver reports them (zero up to solver
        accuracy where inactive).

    Notes
    -----
    The solution ``rho-hat`` of T (3.10) or (3.16) (or of the unconstrained (2.32)).
    """

    rho: np.ndarray
    status: str
    criterion: float
    active: np.ndarray = None
    iterations: int = 0
    working_set: np.ndarray = None
    solve_time: float = 0.0
    multipliers: np.ndarray = None


def _nullspace_param(problem):
    """rho = rho_p + N zeta for the equality constraints (``(None, None)`` without them)."""
    if problem.A_eq is None:
        return None, None
    rho_p, N = nullspace_param(problem.A_eq, problem.b_eq, np.shape(problem.A_eq)[-1])
    Aeq = np.atleast_2d(np.asarray(problem.A_eq, dtype=float))
    beq = np.atleast_1d(np.asarray(problem.b_eq, dtype=float))
    if np.linalg.norm(Aeq @ rho_p - beq) > 1e-9 * max(1.0, np.linalg.norm(beq)):
        raise InfeasibleError("the equality constraints A_eq rho = b_eq are inconsistent.")
    return rho_p, N


#: Number of BLAS threads for the dense linear algebra of :func:`solve_problem` (``None``: the BLAS
#: default).  Threaded OpenBLAS stalls when the cores are shared with other jobs: at the FAMMDD scale on
#: the 2-core benchmark machine the solve took 3-4 s with 2 threads next to other jobs, 0.2-0.3 s with
#: one (benchmarks/README.md).  Needs threadpoolctl; without it the BLAS default is kept.
BLAS_THREADS = 1


def set_blas_threads(n):
    """Set how many BLAS threads :func:`solve_problem` uses for its dense linear algebra.

    Parameters
    ----------
    n : int or None
        A positive number of threads, or None for the BLAS default.

    Returns
    -------
    int or None
        The previous setting, so that a caller can restore it.

    Notes
    -----
    Not in T: a speed setting (see :data:`BLAS_THREADS`, which this sets).
    """
    global BLAS_THREADS
    if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1):
        raise InputError(f"n must be a positive integer number of BLAS threads or None, got {n!r}.")
    old, BLAS_THREADS = BLAS_THREADS, None if n is None else int(n)
    return old


def blas_limits():
    """Context manager that runs dense linear algebra on :data:`BLAS_THREADS` BLAS threads.

    Returns
    -------
    contextlib.AbstractContextManager
        ``threadpoolctl.threadpool_limits`` for the BLAS, or a no-op when :data:`BLAS_THREADS` is None or
        threadpoolctl is not installed.

    Notes
    -----
    Not in T: a speed setting of :func:`solve_problem` (see :data:`BLAS_THREADS`).
    """
    if BLAS_THREADS is None or _threadpool_limits is None:
        return nullcontext()
    return _threadpool_limits(limits=BLAS_THREADS, user_api="blas")


_RANK_MSG = ("the criterion matrix is rank deficient: the data do not determine all controller parameters{which}. "
             "Increase `l1` (more correlation lags than parameters are needed), use a richer excitation, "
             "or reduce the number of parameters.")

#: Rank threshold of :func:`solve_problem`: a column of ``A`` whose distance to the span of the columns before it
#: is below this fraction of its norm, or whose norm is below this fraction of the largest column norm, makes
#: ``A`` rank deficient.  Both are ratios within ``A``, so the decision does not depend on the units of the
#: signals (scaling ``y`` scales every column alike).
RANK_TOL = 1e-10


def _rank_check(R, A):
    """Refuse a rank-deficient ``A`` (``R`` its triangular factor), judged on the column-equilibrated factor."""
    norms = np.linalg.norm(A, axis=0)
    if norms.size == 0 or not np.any(norms):
        raise InputError(_RANK_MSG.format(which=" (the criterion matrix is zero)"))
    with np.errstate(divide="ignore", invalid="ignore"):
        sine = np.abs(np.diag(R)) / norms           # diag of the factor of A with unit columns
    bad = (norms <= RANK_TOL * norms.max()) | ~(sine > RANK_TOL)
    if bad.any():
        idx = np.flatnonzero(bad)
        which = ", ".join(f"rho[{i}]" for i in idx[:5]) + (f", ... ({idx.size} in all)" if idx.size > 5 else "")
        raise InputError(_RANK_MSG.format(which=f" (not determined: {which})"))


def _qr_ls(A, b):
    """Least squares by one Householder QR of ``[A b]`` (R only, Q never formed).

    Returns ``(x, R, res0)``: the minimiser of ``||A x - b||``, the triangular factor ``R`` of ``A``
    and the residual ``||A x - b||^2``, so that ``||A x - b||^2 = ||R (x - x_ls)||^2 + res0``.
    """
    m, n = A.shape
    # numpy's QR (LAPACK geqrf with the optimal block size) on the augmented matrix: its last column
    # carries Q^T b and the residual norm, so Q is not needed.
    Rb = np.linalg.qr(np.column_stack([A, b]), mode="r")
    R = np.ascontiguousarray(Rb[:n, :n])            # upper triangular already
    _rank_check(R, A)
    x = sla.solve_triangular(R, Rb[:n, n], check_finite=False)
    res0 = float(Rb[n, n] ** 2) if m > n else 0.0
    return x, R, res0


def _ls_factor(A, b, rcond_min=1e-6):
    """Least-squares solution and triangular factor: ``(x_ls, R, res0)`` with ``R^T R = A^T A`` and
    ``||A x - b||^2 = ||R (x - x_ls)||^2 + res0``.

    Well-conditioned problems (the usual case) use the Cholesky factor of ``A^T A`` (one matrix
    product, BLAS 3) and the corrected semi-normal equations (two refinement steps with ``A``
    itself), which give the least-squares solution to the accuracy of a QR solution when
    ``cond(A) <= 1/rcond_min``; ``R`` represents the quadratic form to ``eps ||A||^2``, as a Householder
    ``R`` does.  Worse-conditioned problems fall back to Householder QR of ``[A b]``.  (At the
    FAMMDD scale, A of 2048 x 1500, LAPACK's Householder QR through threaded OpenBLAS took 0.2 s to
    over 10 s on a 2-core machine shared with other jobs, the product and Cholesky 0.1-0.5 s.)
    """
    m, n = A.shape
    if m < n:
        raise InputError(
            f"the criterion has {m} equations for {n} parameters: the data do not determine all controller "
            "parameters. Increase `l1` (more correlation lags than parameters are needed) or reduce the number "
            "of parameters.")
    R, info = lapack.dpotrf(A.T @ A, lower=0, clean=1)
    if info != 0 or lapack.dtrcon(R, norm="1", uplo="U")[0] < rcond_min:
        return _qr_ls(A, b)
    _rank_check(R, A)

    def normal_solve(rhs):
        y = sla.solve_triangular(R, rhs, trans="T", check_finite=False)
        return sla.solve_triangular(R, y, check_finite=False)

    x = normal_solve(A.T @ b)
    for _ in range(2):                              # corrected semi-normal equations
        r = b - A @ x
        x = x + normal_solve(A.T @ r)
    r = b - A @ x
    return x, R, float(r @ r)


def solver_tolerance(solver=None, solver_options=None):
    """Relative accuracy to which a conic solver meets the stability constraints.

    Parameters
    ----------
    solver : str, optional
        cvxpy solver name (default ``"CLARABEL"``).
    solver_options : dict, optional
        The options it is called with (e.g. ``{"eps_abs": 1e-9}`` for SCS).

    Returns
    -------
    float
        ``1e-6`` for Clarabel with ddmrc's tolerances (1e-10); for SCS ten times its ``eps_abs``/``eps_rel``
        (cvxpy's default 1e-5: ``1e-4``); ``1e-6`` for other solvers, or ten times a looser ``tol_feas`` /
        ``tol_gap_rel`` / ``eps`` given in ``solver_options``.

    Notes
    -----
    Not in T: T states the SOCPs (3.10), (3.16) and the LMI (3.26), not how accurately a solver meets them.
    :func:`solve_problem` accepts a constraint as satisfied within this tolerance and reports it active
    when it is within this tolerance of its bound, so that a first-order solver such as SCS, whose answer
    lies up to its accuracy inside the bound, still reports the constraints that bind.
    """
    name = str(solver or "CLARABEL").upper()
    opts = dict(solver_options or {})
    if name == "SCS":
        eps = opts.get("eps", max(opts.get("eps_abs", 1e-5), opts.get("eps_rel", 1e-5)))
        return max(1e-6, 10 * float(eps))
    loose = [float(opts[k]) for k in ("tol_feas", "tol_gap_rel", "tol_gap_abs", "feastol", "reltol", "abstol", "eps")
             if k in opts and np.isscalar(opts[k])]
    return max([1e-6] + [10 * v for v in loose])


def _socp_z(g, H, bound, n, solver, options=None):
    """min ||z||^2 s.t. |g_k - H_k z| <= bound_k, complex g, H.

    Returns ``(z, status, lam)`` with ``lam`` the multipliers of the cones (None if unavailable).
    """
    z = cp.Variable(n)
    re = np.real(g) - np.real(H) @ z
    im = np.imag(g) - np.imag(H) @ z
    cons = [cp.SOC(bound, cp.vstack([re, im]), axis=0)]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(z)), cons)
    opts = {**(CLARABEL_TIGHT if solver == "CLARABEL" else {}), **(options or {})}
    run_conic(prob, solver, opts, what="the stability-constrained problem")
    lam = None
    try:
        dv = cons[0].dual_value
        lam = np.abs(np.asarray(dv[0], dtype=float).ravel())
        if lam.size != g.size:
            lam = None
    except (TypeError, IndexError, ValueError):
        pass
    return z.value, prob.status, lam


def _socp_range(g, H, bound, n, solver, options=None):
    """:func:`_socp_z` solved in the row space of ``H`` (exact, fewer variables when ``2 |W| < n``).

    The minimum-norm solution lies in the span of the rows of ``[Re H; Im H]``: with the thin QR
    ``[Re H; Im H]^T = Q T`` and ``z = Q u`` the problem becomes ``min ||u||^2`` s.t.
    ``|g_k - (T^T u)_k| <= bound_k``, with ``2 |W|`` variables instead of ``n`` (a component of ``z``
    orthogonal to the rows changes no constraint and only increases ``||z||``).
    """
    w = g.size
    if 2 * w >= n:
        return _socp_z(g, H, bound, n, solver, options)
    Q, T = np.linalg.qr(np.vstack([H.real, H.imag]).T)          # n x 2w, 2w x 2w
    Hu = T.T[:w] + 1j * T.T[w:]
    u, status, lam = _socp_z(g, Hu, bound, 2 * w, solver, options)
    return (None if u is None else Q @ u), status, lam


def solve_problem(problem, constraint=None, *, method="active-set", solver=None, tol=None,
                  max_iter=100, batch=20, solver_options=None):
    """Global optimum of ``||A rho - b||^2`` subject to the stability constraints.

    Parameters
    ----------
    problem : LinearProblem
        The criterion and optional equalities.
    constraint : StabilityConstraint, optional
        ``None``: unconstrained (closed form).
    method : {"active-set", "direct"}
        Exact active-set scheme (default), or the full SOCP in one cvxpy call.
    solver : str, optional
        cvxpy solver name, default ``"CLARABEL"``.
    tol : float, optional
        Relative feasibility tolerance: a constraint counts as satisfied when
        ``|Delta-hat_k| <= bound_k (1 + tol)``; it is reported active when within ``tol`` of the bound.
        Default: the solver's accuracy, :func:`solver_tolerance` (``1e-6`` for Clarabel, ``1e-4`` for
        SCS with its default options).
    max_iter : int
        Maximum number of active-set iterations.
    batch : int
        Maximum number of violated frequencies added per iteration (besides local maxima).
    solver_options : dict, optional
        Passed to the conic solver (through ``cvxpy.Problem.solve``), e.g. ``{"eps_abs": 1e-9,
        "eps_rel": 1e-9}`` for SCS; they override ddmrc's Clarabel tolerances.

    Returns
    -------
    SolveOutcome
        The optimum, its status and the active constraints.

    Raises
    ------
    InfeasibleError
        When the solver certifies that no parameter vector satisfies the constraints (status
        ``"infeasible"``).
    SolverError
        When the conic solver fails, or reports a status it could not certify (``"infeasible_inaccurate"``:
        the message names the status and what to try), or returns a non-finite answer.
    InputError
        When ``A`` or ``b`` is not finite, the data do not determine all parameters (rank-deficient
        ``A``, judged on its columns scaled to unit norm, so not on the units of the signals), or
        ``method`` is unknown.

    Notes
    -----
    Solves the convex problems (3.10) and (3.16) of T (unconstrained: (2.32)).  T states them as
    SOCPs; the active-set scheme (module docstring) is ours and returns the same global optimum.
    """
    with blas_limits():
        return _solve_problem(problem, constraint, method=method, solver=solver, tol=tol, max_iter=max_iter,
                              batch=batch, options=solver_options)


def _finite(x, what):
    bad = ~np.isfinite(x)
    if bad.any():
        raise InputError(f"{what} contains NaN or inf ({int(bad.sum())} entries): the data or a filter overflowed. "
                         "Check that every filter is stable and that the signals are in sensible units.")


def _solve_problem(problem, constraint, *, method, solver, tol, max_iter, batch, options):
    t0 = time.perf_counter()
    solver = solver or "CLARABEL"
    if method not in ("active-set", "direct"):
        raise InputError(f"`method` must be 'active-set' or 'direct', got {method!r}.")
    if tol is None:
        tol = solver_tolerance(solver, options)
    A = np.asarray(problem.A, dtype=float)
    b = np.asarray(problem.b, dtype=float)
    _finite(A, "the criterion matrix `A`")
    _finite(b, "the criterion vector `b`")
    rho_p, Nsp = _nullspace_param(problem)
    if Nsp is None:                               # no equalities: rho = x
        Az, bz = A, b
    else:
        Az, bz = A @ Nsp, b - A @ rho_p
    x_ls, R, res0 = _ls_factor(Az, bz)
    rho_ls = x_ls if Nsp is None else rho_p + Nsp @ x_ls
    if not np.all(np.isfinite(rho_ls)):
        raise InputError("the least-squares solution is not finite: the criterion matrix is too ill-conditioned for "
                         "the data to determine the parameters. Reduce the number of parameters or use a richer "
                         "excitation.")
    if constraint is None:
        return SolveOutcome(rho_ls, "optimal", problem.criterion(rho_ls), None, 0, None,
                            time.perf_counter() - t0)

    c = np.asarray(constraint.c, dtype=complex)
    D = np.asarray(constraint.D, dtype=complex)
    bound = np.broadcast_to(np.asarray(constraint.bound, dtype=float), c.shape).copy()
    if c.size == 0:
        raise InputError("the stability constraint has no frequencies: give at least one (or leave `frequencies` "
                         "out for the default set).")
    _finite(c, "the stability constraint (its affine part `c`)")
    _finite(D, "the stability constraint (its linear part `D`)")
    Dz = D if Nsp is None else D @ Nsp
    g_all = c - D @ rho_ls                     # Delta-hat at the LS solution
    n = Az.shape[1]

    def viol(z):
        v = g_all - (Dz @ sla.solve_triangular(R, z, check_finite=False) if z is not None else 0)
        return np.abs(v) - bound

    def rows(k):
        """Rows ``D_k R^-1`` of the constraint matrix in z coordinates."""
        return sla.solve_triangular(R, Dz[k].T, trans="T", check_finite=False).T

    lam = None
    if method == "direct":
        W = np.arange(c.size)
        z, status, lam = _socp_z(g_all, rows(W), bound, n, solver, options)
        it = 1
    else:
        z = np.zeros(n)
        v = viol(None)
        W = np.zeros(0, dtype=int)
        HW = np.zeros((0, n), dtype=complex)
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
            W = np.concatenate([W, new])          # rows of H are computed once per frequency
            HW = np.vstack([HW, rows(new)])
            z, status, lam = _socp_range(g_all[W], HW, bound[W], n, solver, options)
            if status in ("infeasible", "infeasible_inaccurate"):
                break
            if z is None:
                break
            v = viol(z)
        order = np.argsort(W)
        W = W[order]
        lam = None if lam is None else lam[order]

    if status in ("infeasible", "infeasible_inaccurate"):
        best = ""
        if c.size * D.shape[1] <= 200_000:      # cheap enough: say how far from feasible the data are
            try:
                t_best, _ = smallest_bound(constraint, solver=solver)
                best = f" The smallest max_k |Delta-hat(w_k)| this structure reaches on these data is {t_best:.4g}."
            except Exception:  # noqa: BLE001 - the diagnosis is optional, the infeasibility is not
                best = ""
        if status == "infeasible_inaccurate":
            # no certificate: decide from the smallest bound the working set allows (a relaxation, always feasible)
            t = relaxed_bound(g_all[W] / bound[W], rows(W) / bound[W, None], solver)
            if t is None or t <= 1 + 10 * tol:
                raise SolverError(
                    f"the conic solver {solver} returned status 'infeasible_inaccurate' on the stability-constrained "
                    f"problem {constraint.description} (|Delta-hat(w_k)| <= {bound.min():.4g} at {c.size} "
                    "frequencies): it found the constraints infeasible only to reduced accuracy, which is no "
                    f"certificate, and the problem is at best barely feasible.{best} Try another solver "
                    f"(solver={other_solver(solver)!r}) or tighter tolerances (solver_options, e.g. "
                    "{'eps_abs': 1e-9, 'eps_rel': 1e-9} for SCS), or method='direct'; if it is infeasible, "
                    "reconsider the reference model (or Ms) as in T §3.6.1, the controller structure, or delta_N.")
        raise InfeasibleError(
            f"no controller in the structure satisfies the stability constraints {constraint.description} "
            f"|Delta-hat(w_k)| <= {bound.min():.4g} at the {c.size} constraint frequencies "
            f"(infeasible already for a subset of them).{best} The stability condition delta(rho) < 1 cannot be met: "
            "reconsider the reference model (or Ms) as in T §3.6.1, the controller structure, or delta_N.")
    check_status(status if z is not None or status not in OK else "no solution", solver,
                 what="the stability-constrained problem",
                 hint=f"try solver={other_solver(solver)!r}, method='direct', or rescale the data.")
    x = x_ls + sla.solve_triangular(R, z, check_finite=False)
    rho = x if Nsp is None else rho_p + Nsp @ x
    if not np.all(np.isfinite(rho)):
        raise SolverError(f"the conic solver {solver} returned a non-finite solution (status {status!r}); try "
                          f"solver={other_solver(solver)!r} or method='direct'.")
    v = np.abs(c - D @ rho) - bound
    if np.max(v) > 10 * tol * bound.max():
        raise SolverError(f"the solver's answer violates the stability constraints by {np.max(v):.3g} (status "
                          f"{status!r}); try tighter solver tolerances (solver_options), "
                          f"solver={other_solver(solver)!r} or method='direct'.")
    active = v > -tol * bound
    if not active.any() and np.any(np.abs(g_all) - bound > tol * bound):
        # the least-squares optimum violates the constraints, so the constrained optimum lies on the boundary:
        # at least one constraint binds, the closest ones, however far inside the solver stopped
        ratio = np.abs(c - D @ rho) / bound
        active = ratio >= ratio.max() - tol
    inaccurate = status == "optimal_inaccurate"
    status = "optimal" if not active.any() else "optimal (constraints active)"
    if inaccurate:   # feasibility was checked above at every frequency; optimality only to the solver's accuracy
        status += ", solver accuracy reduced (cvxpy status 'optimal_inaccurate')"
    return SolveOutcome(rho, status, problem.criterion(rho), active, it, W, time.perf_counter() - t0, lam)

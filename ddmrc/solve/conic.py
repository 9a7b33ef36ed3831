"""The one place where ddmrc calls a conic solver and reads its status.

Every convex problem of ddmrc (the working-set SOCPs of :func:`~ddmrc.solve.solve_problem`, the min-max
problem of validation, the LMIs, the finite-data designs of T §3.5) is a ``cvxpy.Problem`` solved by
:func:`run_conic`, and its status becomes an answer or an exception here:

* ``"optimal"``, ``"optimal_inaccurate"``: an answer (:data:`OK`);
* ``"infeasible"``: a certificate that no point satisfies the constraints, :class:`~ddmrc.InfeasibleError`;
* anything else (``"infeasible_inaccurate"``, which certifies nothing, ``"unbounded"``, a solver crash):
  :class:`~ddmrc.SolverError`, whose ``status`` attribute names the status (``"error"`` for a crash).

The callers add what the problem means (which constraint, what to reconsider) to the messages.
This module knows nothing about control.
"""

import time

import cvxpy as cp

from ..exceptions import InfeasibleError, SolverError

__all__ = ["OK", "INFEASIBLE", "CLARABEL_TIGHT", "CLARABEL_DESIGN", "other_solver", "run_conic", "check_status",
           "solve_conic"]

#: Statuses that carry an answer.
OK = ("optimal", "optimal_inaccurate")
#: Statuses that certify infeasibility ("infeasible_inaccurate" certifies nothing).
INFEASIBLE = ("infeasible",)

#: Clarabel options of the active-set SOCPs: tighter than its defaults (1e-8), so that the active constraints
#: lie within ~1e-9 of their bound and are recognised as active (the working-set problems are small).
CLARABEL_TIGHT = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "tol_ktratio": 1e-8}
#: Clarabel options of the finite-data designs (dense LMIs): 1e-9, without chordal decomposition (which fails
#: numerically on these dense LMIs).
CLARABEL_DESIGN = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9, "chordal_decomposition_enable": False}


def other_solver(solver):
    """A conic solver to try instead of ``solver``.

    Parameters
    ----------
    solver : str
        cvxpy solver name.

    Returns
    -------
    str
        ``"SCS"`` for Clarabel, ``"CLARABEL"`` otherwise.

    Notes
    -----
    Not in T: named in the messages of :class:`~ddmrc.SolverError`.
    """
    return "SCS" if str(solver).upper() == "CLARABEL" else "CLARABEL"


def _error(message, status):
    err = SolverError(message)
    err.status = status
    return err


def run_conic(problem, solver, options=None, *, what="the convex problem"):
    """Solve a cvxpy problem; return its status and the seconds the solver took.

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem.
    solver : str
        cvxpy solver name.
    options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    what : str
        What the problem is, for the message of a crash.

    Returns
    -------
    status : str
        cvxpy's status of the problem (not checked: see :func:`check_status`).
    seconds : float
        Wall time of the solve.

    Raises
    ------
    SolverError
        When the solver crashes (cvxpy raises ``cvxpy.error.SolverError``); its ``status`` is ``"error"``.

    Notes
    -----
    Not in T: T states the SOCPs (3.10), (3.16) and the LMIs (3.26), (3.32), not how they are solved.
    """
    t0 = time.perf_counter()
    try:
        problem.solve(solver=solver, **(options or {}))
    except cp.error.SolverError as e:
        raise _error(f"the conic solver {solver} failed on {what} ({e}). Try another solver "
                     f"(solver={other_solver(solver)!r}), or rescale the data.", "error") from e
    return problem.status, time.perf_counter() - t0


def check_status(status, solver, *, what="the convex problem", infeasible=None, hint=""):
    """Turn a solver status into an answer (nothing), an :class:`~ddmrc.InfeasibleError` or a ``SolverError``.

    Parameters
    ----------
    status : str
        cvxpy's status.
    solver : str
        cvxpy solver name (for the message).
    what : str
        What the problem is.
    infeasible : str, optional
        Message of the :class:`~ddmrc.InfeasibleError` (default: a generic one naming ``what``).
    hint : str
        What to try, appended to the message of a :class:`~ddmrc.SolverError`.

    Returns
    -------
    None
        When ``status`` is in :data:`OK`.

    Raises
    ------
    InfeasibleError
        When ``status`` is ``"infeasible"`` (its ``status`` attribute is ``"infeasible"``).
    SolverError
        For any other status (``status`` attribute: the status).

    Notes
    -----
    Not in T: a library convention (``"infeasible_inaccurate"`` is no certificate of infeasibility).
    """
    if status in OK:
        return
    if status in INFEASIBLE:
        err = InfeasibleError(infeasible or f"{what} is infeasible (certified by the solver {solver}).")
        err.status = status
        raise err
    raise _error(f"the conic solver {solver} returned status {status!r} on {what}"
                 + ("; " + hint if hint else f"; try solver={other_solver(solver)!r} or rescale the data."), status)


def solve_conic(problem, solver, options=None, *, what="the convex problem", infeasible=None, hint=""):
    """:func:`run_conic` followed by :func:`check_status`.

    Parameters
    ----------
    problem : cvxpy.Problem
        The problem.
    solver : str
        cvxpy solver name.
    options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    what, infeasible, hint : str
        As in :func:`check_status`.

    Returns
    -------
    float
        Seconds in the solver.

    Raises
    ------
    InfeasibleError
        When the solver certifies infeasibility.
    SolverError
        When it crashes or returns any status other than an answer.

    Notes
    -----
    Not in T: see :func:`run_conic`.
    """
    status, seconds = run_conic(problem, solver, options, what=what)
    check_status(status, solver, what=what, infeasible=infeasible, hint=hint)
    return seconds

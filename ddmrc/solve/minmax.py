"""Min-max problems: the smallest bound ``min_rho max_k |c_k - D_k rho|`` (T (4.5)), and the equality elimination.

:func:`minmax_bound` is the validation problem (4.5) of T §4.3 and tells whether the constraints (3.10),
(3.16) can be met at all (:func:`smallest_bound`); :func:`nullspace_param` writes the solutions of linear
equalities ``A_eq rho = b_eq`` as ``rho_p + N z``, the step every equality-constrained problem of ddmrc
starts with.  This module knows nothing about control.
"""

import cvxpy as cp
import numpy as np
from scipy.linalg import null_space
from scipy.optimize import minimize_scalar

from ..exceptions import InputError, SolverError
from .conic import OK, check_status, run_conic

__all__ = ["minmax_bound", "smallest_bound", "relaxed_bound", "nullspace_param", "orthonormal_minmax",
           "minmax_cutting_planes"]


def nullspace_param(A_eq, b_eq, n):
    """Every solution of ``A_eq rho = b_eq`` as ``rho = rho_p + N z``.

    Parameters
    ----------
    A_eq : array_like, shape (p, n), or None
        Equality constraints (None: none).
    b_eq : array_like, shape (p,), or None
        Their right-hand side.
    n : int
        Number of parameters.

    Returns
    -------
    rho_p : ndarray, shape (n,)
        The least-squares (minimum-norm) solution of ``A_eq rho = b_eq`` (zeros without equalities).
    N : ndarray, shape (n, n - rank(A_eq))
        An orthonormal basis of the null space of ``A_eq`` (the identity without equalities).

    Notes
    -----
    Not in T: how the DC conditions on ``X`` of T §4.2 and the equalities of :class:`LinearProblem` are
    eliminated.  Consistency is not checked: compare ``A_eq @ rho_p`` with ``b_eq``.
    """
    if A_eq is None:
        return np.zeros(n), np.eye(n)
    A = np.atleast_2d(np.asarray(A_eq, dtype=float))
    b = np.atleast_1d(np.asarray(b_eq, dtype=float))
    return np.linalg.lstsq(A, b, rcond=None)[0], null_space(A)


def relaxed_bound(g, H, solver=None):
    """``min_z max_k |g_k - H_k z|``, or None when the solver fails.

    Parameters
    ----------
    g : array_like of complex, shape (n_freq,)
        Affine part.
    H : array_like of complex, shape (n_freq, n)
        Linear part.
    solver : str, optional
        cvxpy solver name, default ``"CLARABEL"``.

    Returns
    -------
    float or None
        The minimum (above 1, ``|g_k - H_k z| <= 1`` is infeasible), or None if it could not be computed.

    Notes
    -----
    Decides infeasibility of (3.10) or (3.16) when a solver reports ``"infeasible_inaccurate"``, which is
    no certificate (T §3.6.1 asks what to reconsider then).
    """
    try:
        t, _ = minmax_bound(g, H, solver=solver)
    except Exception:  # noqa: BLE001 - a failed diagnosis leaves the question open, reported as such
        return None
    return t


def smallest_bound(constraint, solver=None):
    """The smallest ``t`` such that some ``rho`` gives ``|c_k - D_k rho| <= t`` at every frequency.

    ``min_rho max_k |Delta-hat(w_k, rho)|``: the smallest ``delta_N`` for which the stability
    constraint is feasible on these data (one SOCP, :func:`minmax_bound`).

    Parameters
    ----------
    constraint : StabilityConstraint
        The constraint data (its ``bound`` is not used).
    solver : str, optional
        cvxpy solver name, default ``"CLARABEL"``.

    Returns
    -------
    t : float
        The smallest feasible bound.
    rho : ndarray
        A minimiser.

    Notes
    -----
    Tells whether (3.10) or (3.16) is feasible for a given ``delta_N`` (it is iff ``t <= delta_N``),
    the question behind an :class:`~ddmrc.exceptions.InfeasibleError` (T §3.6.1).
    """
    return minmax_bound(constraint.c, constraint.D, solver=solver)


def minmax_bound(c, D, A_eq=None, b_eq=None, solver=None):
    """``min_rho max_k |c_k - D_k rho|`` subject to ``A_eq rho = b_eq`` (one SOCP via cvxpy).

    The equality is eliminated first (``rho = rho_p + N z`` with ``N`` a basis of the null space of
    ``A_eq``), and the columns are scaled to unit norm: both keep the conic solver well conditioned for
    long filters.

    Parameters
    ----------
    c : array_like of complex, shape (n_freq,)
        Affine part.
    D : array_like of complex, shape (n_freq, n_params)
        Linear part.
    A_eq, b_eq : array_like, optional
        Equality constraints.
    solver : str, optional
        cvxpy solver name, default ``"CLARABEL"``.

    Returns
    -------
    t : float
        The minimum.
    rho : ndarray
        A minimiser.

    Raises
    ------
    InputError
        If the equalities are inconsistent.
    SolverError
        If the conic solver fails.

    Notes
    -----
    The validation problem (4.5) of T §4.3, ``gamma-hat = min gamma`` subject to
    ``delta-hat(rho) <= gamma``, and :func:`smallest_bound`.
    """
    c = np.asarray(c, dtype=complex)
    D = np.atleast_2d(np.asarray(D, dtype=complex))
    n = D.shape[1]
    rho_p, Nz = nullspace_param(A_eq, b_eq, n)
    if A_eq is not None and not np.allclose(np.atleast_2d(np.asarray(A_eq, dtype=float)) @ rho_p,
                                            np.atleast_1d(np.asarray(b_eq, dtype=float)),
                                            atol=1e-9 * max(1.0, np.abs(np.asarray(b_eq, dtype=float)).max())):
        raise InputError("the DC conditions on X cannot be met by this structure (A_eq rho = b_eq is "
                         "inconsistent).")
    c1 = c - D @ rho_p
    D1 = D @ Nz
    scale = np.linalg.norm(D1, axis=0)
    scale[scale == 0] = 1.0
    D1 = D1 / scale
    if D1.shape[1] == 0:
        return float(np.abs(c1).max()), rho_p
    z = cp.Variable(D1.shape[1])
    t = cp.Variable()
    re = np.real(c1) - np.real(D1) @ z
    im = np.imag(c1) - np.imag(D1) @ z
    prob = cp.Problem(cp.Minimize(t), [cp.SOC(cp.hstack([t] * c.size), cp.vstack([re, im]), axis=0)])
    solver = solver or "CLARABEL"
    status, _ = run_conic(prob, solver, what="min max |Delta-hat|")
    if t.value is None:
        status = status if status not in OK else "no value"
    check_status(status, solver, what="min max |Delta-hat|", hint="try solver='SCS', or fewer parameters in X.")
    return float(t.value), rho_p + Nz @ (np.asarray(z.value, dtype=float) / scale)


def orthonormal_minmax(c, D, A_eq=None, b_eq=None, solver=None):
    """:func:`minmax_bound` on orthonormal coordinates of the problem.

    The cutting planes of :func:`minmax_cutting_planes` add frequencies close to each other, and many
    parameters for few conditions make the problem degenerate: in the original coordinates an
    interior-point solver can fail on it.  The equalities are eliminated and the real stacked matrix
    ``[Re D; Im D]`` replaced by its orthonormal factor from the SVD (directions it does not see dropped),
    which changes nothing in the minimum and keeps the solver well conditioned.

    Parameters
    ----------
    c : ndarray of complex, shape (n_freq,)
        Affine part.
    D : ndarray of complex, shape (n_freq, n_params)
        Linear part.
    A_eq, b_eq : ndarray, optional
        Equality constraints (consistency is not checked).
    solver : str, optional
        cvxpy solver name, default ``"CLARABEL"``.

    Returns
    -------
    t : float
        The minimum.
    rho : ndarray
        A minimiser.

    Notes
    -----
    The validation problem (4.5) of T §4.3 with the DC conditions on ``X`` as equalities.
    """
    rho_p, Nz = nullspace_param(A_eq, b_eq, D.shape[1])
    c1, D1 = c - D @ rho_p, D @ Nz
    if D1.shape[1] == 0:
        return float(np.abs(c1).max()), rho_p
    _, sv, Vt = np.linalg.svd(np.vstack([D1.real, D1.imag]), full_matrices=False)
    keep = sv > sv[0] * 1e-12
    T = Vt[keep].T / sv[keep]                              # D1 T has orthonormal real columns
    t, y = minmax_bound(c1, D1 @ T, solver=solver)
    return t, rho_p + Nz @ (T @ y)


def minmax_cutting_planes(affine, w0, dense, A_eq=None, b_eq=None, *, solver=None, max_rounds=50, what="the cutting "
                          "planes", hint=""):
    """``min_z max_w |c(w) - D(w) z|`` over every frequency: solve on a set, add the frequencies that exceed it.

    Parameters
    ----------
    affine : callable
        ``affine(w) -> (c, D)``: the affine function at the frequencies ``w`` (rad/sample).
    w0 : array_like
        The first set of frequencies.
    dense : ndarray
        The check grid; its local maxima above the bound are refined by a bounded scalar search and added.
    A_eq, b_eq : ndarray, optional
        Equality constraints on ``z``.
    solver : str, optional
        cvxpy solver name.
    max_rounds : int
        Rounds of cutting planes before giving up.
    what : str
        The problem's name in the message of the :class:`~ddmrc.SolverError`.
    hint : str
        What to try, appended to that message.

    Returns
    -------
    t : float
        The minimum over the last set.
    z : ndarray
        The minimiser.
    W : ndarray
        The last set of frequencies.
    rounds : int
        Rounds used.

    Raises
    ------
    SolverError
        If the scheme does not converge in ``max_rounds`` rounds.

    Notes
    -----
    T's test (4.5) checked at every frequency, not only at the DFT lines (:func:`orthonormal_minmax` each round).
    """
    W = np.asarray(w0, dtype=float)
    cd, Dd = affine(dense)
    for rounds in range(1, max_rounds + 1):
        c, D = affine(W)
        t, z = orthonormal_minmax(c, D, A_eq, b_eq, solver)
        vals = np.abs(cd - Dd @ z)
        tol = t * (1 + 1e-6) + 1e-10
        n = vals.size
        peaks = [i for i in range(n) if vals[i] > tol and (i == 0 or vals[i] >= vals[i - 1])
                 and (i == n - 1 or vals[i] >= vals[i + 1])]
        if not peaks:
            return t, z, W, rounds
        new = []
        for i in sorted(peaks, key=lambda i: -vals[i])[:8]:
            lo, hi = dense[max(i - 1, 0)], dense[min(i + 1, n - 1)]

            def f(x):
                cc, DD = affine(np.array([x]))
                return -float(np.abs(cc[0] - DD[0] @ z))

            res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * np.pi}) \
                if hi > lo else None
            new.append(float(res.x) if res is not None and -res.fun >= vals[i] else float(dense[i]))
        W = np.unique(np.r_[W, new])
    raise SolverError(f"{what} did not converge in {max_rounds} rounds of cutting planes ({W.size} frequencies): "
                      f"|c(w) - D(w) z| keeps exceeding the bound between the frequencies added.{hint}")

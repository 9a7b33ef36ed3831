"""Linear matrix inequalities: the bounded real lemma (T §3.5), the FIR model's LMI (3.32), the circulant LMI (3.26).

The constraint builders return cvxpy constraints affine in the decision variables, so that the
finite-data designs (:mod:`ddmrc.solve.cuts`) compose them; :func:`circulant_lmi_problem` solves
Theorem 3.5's LMI design whole.  This module knows nothing about control.
"""

import cvxpy as cp
import numpy as np

from ..exceptions import SolverError
from .conic import OK, check_status, run_conic

__all__ = ["brl_constraints", "fir_brl_constraints", "norm_constraints", "circulant_lmi_problem"]


def _col(x, n):
    return cp.reshape(x, (n, 1), order="F")


def _brl_lmi(APA, APB, BPB, P, C, D, bound, n):
    """``[[A'PA - P, A'PB, C'], [B'PA, B'PB - g, D], [C, D, -g]] <= 0`` as a cvxpy constraint."""
    g = _col(bound, 1)
    Cc = _col(C, n)
    Dc = _col(D, 1)
    F = cp.bmat([[APA - P, APB, Cc],
                 [APB.T, _col(BPB, 1) - g, Dc],
                 [Cc.T, Dc.T, -g]])
    return -(F + F.T) / 2 >> 0


def brl_constraints(A, B, C, D, bound):
    """Bounded real lemma: cvxpy constraints that impose ``||D + C (qI - A)^-1 B||_inf <= bound``.

    For ``A`` stable, ``||H||_inf <= g`` if and only if there is ``P = P^T`` with::

        [[A'PA - P, A'PB, C'], [B'PA, B'PB - g, D'], [C, D, -g]] <= 0

    (Boyd et al. 1994, §2.7.3; the form with ``g`` instead of ``g^2`` keeps it linear in ``g``).
    The LMI is affine in ``(P, C, D, g)``, so ``C``, ``D`` and ``bound`` may be affine cvxpy
    expressions (of ``rho`` and ``t``).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Stable state matrix (constant).
    B : ndarray, shape (n,)
        Input vector (constant).
    C : cvxpy expression or ndarray, shape (n,)
        Output row.
    D : cvxpy expression or float
        Feedthrough.
    bound : cvxpy expression or float
        The bound ``g``.

    Returns
    -------
    constraints : list
        One PSD constraint of size ``n + 2``.
    P : cvxpy.Variable
        The ``n x n`` Lyapunov matrix (``n (n + 1)/2`` unknowns); None for ``n = 0``.

    Notes
    -----
    T §3.5 (after (3.32)) implements H-infinity constraints with "the bounded real lemma" of its
    reference [8], chapter 2; here for ``t >= ||(1 - M)K(rho)||_inf`` in the bounds of Theorems 3.6 and
    3.7.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, 1)
    if n == 0:
        return [cp.abs(D) <= bound], None
    P = cp.Variable((n, n), symmetric=True)
    APA = A.T @ P @ A
    APB = A.T @ P @ B
    BPB = B.T @ P @ B
    return [_brl_lmi(APA, APB, BPB, P, C, D, bound, n)], P


def fir_brl_constraints(theta, bound):
    """Bounded real lemma for the FIR model ``sum_t theta_t q^-t`` (T (3.32), Theorem 3.7).

    Shift-register realisation of length ``Np``: ``Np - 1`` states, ``A`` the down-shift, ``B = e_1``,
    ``C = theta[1:]``, ``D = theta[0]``; ``A'PA`` and ``A'PB`` are sub-blocks of ``P``.  One LMI of size
    ``Np + 1`` with ``Np (Np - 1)/2`` unknowns besides ``theta``'s.

    Parameters
    ----------
    theta : cvxpy expression, shape (Np,)
        FIR coefficients, affine in the decision variables.
    bound : cvxpy expression or float
        The bound on ``||sum_t theta_t q^-t||_inf``.

    Returns
    -------
    constraints : list
        One PSD constraint (a plain modulus constraint for ``Np = 1``).
    P : cvxpy.Variable or None
        The Lyapunov matrix.

    Notes
    -----
    T §3.5: "The constraint ``||Delta-hat||_inf < 1`` can be implemented using an LMI based on a
    state-space representation of the FIR model"; "a large LMI, for which the computational load is
    considerable": an interior-point solver needs ``O(Np^6)`` operations.
    """
    Np = theta.shape[0]
    n = Np - 1
    if n == 0:
        return [cp.abs(theta[0]) <= bound], None
    P = cp.Variable((n, n), symmetric=True)
    if n > 1:
        APA = cp.bmat([[P[1:, 1:], np.zeros((n - 1, 1))], [np.zeros((1, n - 1)), np.zeros((1, 1))]])
        APB = cp.vstack([_col(P[1:, 0], n - 1), np.zeros((1, 1))])
    else:
        APA = np.zeros((1, 1))
        APB = np.zeros((1, 1))
    return [_brl_lmi(APA, APB, P[0, 0], P, theta[1:], theta[0], bound, n)], P


def norm_constraints(km, rho, t, norm, n_grid):
    """cvxpy constraints ``t >= ||D(rho) + C(rho)(qI - A)^-1 B||_inf`` for a realisation affine in ``rho``.

    Parameters
    ----------
    km : AffineStateSpace
        ``A, B`` fixed, ``C = C0 + C1^T rho``, ``D = D0 + D1 rho``, and ``freqresp_basis(w)``
        (:class:`ddmrc.bounds.AffineStateSpace`).
    rho : cvxpy.Variable
        The parameters.
    t : cvxpy expression
        The bound.
    norm : {"lmi", "grid"}
        Bounded real lemma (:func:`brl_constraints`, exact), or ``|H(e^{jw}, rho)| <= t`` on ``n_grid``
        frequencies in ``[0, pi]`` (second-order cones, slightly optimistic between the grid points).
    n_grid : int
        Number of frequencies of ``norm="grid"``.

    Returns
    -------
    list
        The constraints.

    Notes
    -----
    ``t >= ||(1 - M)K(rho)||_inf`` in the finite-data bounds of Theorems 3.6 and 3.7 (T §3.5).
    """
    if norm == "lmi":
        cons, _ = brl_constraints(km.A, km.B, km.C0 + km.C1.T @ rho, km.D0 + km.D1 @ rho, t)
        return cons
    w = np.linspace(0, np.pi, int(n_grid))
    H = km.freqresp_basis(w)
    h = H[:, 0] + H[:, 1:] @ rho
    return [cp.SOC(t * np.ones(w.size), cp.vstack([cp.real(h), cp.imag(h)]), axis=0)]


def circulant_lmi_problem(A, b, Crr, C0, Ccols, delta_N, *, solver=None, solver_options=None):
    """Minimise ``||A rho - b||^2`` subject to the circulant LMI (3.26).

    Parameters
    ----------
    A, b : ndarray
        The criterion.
    Crr : ndarray, shape (Np, Np)
        ``C(R_r)``.
    C0 : ndarray, shape (Np, Np)
        Constant part of ``C_{r eps_s}(rho) = C0 - sum_i rho_i Ccols[i]``.
    Ccols : ndarray, shape (n_params, Np, Np)
        Its linear part.
    delta_N : float
        The bound.
    solver : str, optional
        cvxpy SDP solver (default ``"CLARABEL"``, without chordal decomposition, which fails numerically
        on this dense LMI).
    solver_options : dict, optional
        Passed to ``cvxpy.Problem.solve``.

    Returns
    -------
    rho : ndarray
        The optimum.
    status : str
        ``"optimal"`` or ``"optimal_inaccurate"``.

    Raises
    ------
    InfeasibleError
        When the solver certifies infeasibility.
    SolverError
        When it fails or returns another status (``"infeasible_inaccurate"`` among them: the error's
        ``status`` attribute names it), or a non-finite answer.

    Notes
    -----
    ``[[delta_N^2 C_rr C_rr, C_{r eps}(rho)], [C_{r eps}(rho)^T, I]] >= 0``, T (3.26) of Theorem 3.5
    (built by :func:`ddmrc.stability.circulant_lmi`).
    """
    solver = solver or "CLARABEL"
    Np = Crr.shape[0]
    n = Ccols.shape[0]
    rho = cp.Variable(n)
    Ce = C0 - sum(rho[i] * Ccols[i] for i in range(n))
    Z = cp.bmat([[delta_N ** 2 * (Crr @ Crr), Ce], [Ce.T, np.eye(Np)]])
    p = cp.Problem(cp.Minimize(cp.sum_squares(A @ rho - b)), [(Z + Z.T) / 2 >> 0])
    opts = dict(solver_options or {})
    if solver == "CLARABEL":
        opts.setdefault("chordal_decomposition_enable", False)
    status, _ = run_conic(p, solver, opts, what="the circulant LMI (3.26)")
    if rho.value is None and status in OK:
        status = "no value"
    check_status(status, solver, what="the circulant LMI (3.26)",
                 hint="try another solver, tighter tolerances (solver_options), or the DFT form (form='dft').")
    r = np.asarray(rho.value, dtype=float)
    if not np.all(np.isfinite(r)):
        raise SolverError(f"the SDP solver {solver} returned a non-finite solution on the circulant LMI (3.26).")
    return r, status

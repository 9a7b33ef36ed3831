"""Tests of ddmrc.solve: closed-form least squares and the stability-constrained SOCP."""

import pathlib
import re

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ddmrc.solve as solve_pkg
from ddmrc import InfeasibleError, InputError, SolverError
from ddmrc.solve import LinearProblem, StabilityConstraint, nullspace_param, problem, solve_problem


def _random_problem(seed, m=30, n=4, K=40, active=True):
    """Random LS problem and complex cones, feasible by construction at a random point rho_f."""
    g = np.random.default_rng(seed)
    A = g.standard_normal((m, n))
    b = g.standard_normal(m)
    D = g.standard_normal((K, n)) + 1j * g.standard_normal((K, n))
    rho_f = g.standard_normal(n) * 0.3
    c = D @ rho_f + 0.3 * (g.standard_normal(K) + 1j * g.standard_normal(K))
    bound = np.abs(c - D @ rho_f) + (0.05 if active else 100.0)
    w = np.linspace(0, np.pi, K)
    con = StabilityConstraint(c, D, bound, w, "test cones", {"rho_f": rho_f})
    return LinearProblem(A, b), con


def _reference(prob, con, Aeq=None, beq=None):
    """The same problem written directly in rho for cvxpy (an independent formulation)."""
    n = prob.A.shape[1]
    rho = cp.Variable(n)
    cons = [cp.abs(con.c - con.D @ rho) <= con.bound] if con is not None else []
    if Aeq is not None:
        cons.append(Aeq @ rho == beq)
    cp.Problem(cp.Minimize(cp.sum_squares(prob.A @ rho - prob.b)), cons).solve(solver="CLARABEL")
    return rho.value


def test_unconstrained_is_lstsq(rng):
    A = rng.standard_normal((50, 6))
    b = rng.standard_normal(50)
    out = solve_problem(LinearProblem(A, b))
    ref, *_ = np.linalg.lstsq(A, b, rcond=None)
    np.testing.assert_allclose(out.rho, ref, rtol=1e-12, atol=1e-13)
    assert out.status == "optimal" and out.active is None
    assert np.isclose(out.criterion, np.sum((A @ ref - b) ** 2))
    assert np.isclose(LinearProblem(A, b).criterion(ref), out.criterion)


def test_rank_deficient_problem_is_an_input_error(rng):
    A = rng.standard_normal((20, 3))
    A[:, 2] = A[:, 0] + A[:, 1]
    with pytest.raises(InputError, match="rank deficient.*`l1`"):
        solve_problem(LinearProblem(A, rng.standard_normal(20)))


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 5))
def test_active_set_equals_direct_and_reference(seed, n):
    prob, con = _random_problem(seed, n=n)
    a = solve_problem(prob, con, method="active-set")
    d = solve_problem(prob, con, method="direct")
    ref = _reference(prob, con)
    scale = 1 + np.linalg.norm(ref)
    # The criterion decides: it is flat along an active cone, where rho itself is determined only to
    # about sqrt(solver tolerance) (seed=24189, n=2: rho differs by 1.6e-5 while J agrees to 1e-9).
    assert a.criterion <= prob.criterion(ref) * (1 + 1e-7) + 1e-9
    assert np.linalg.norm(a.rho - d.rho) <= 1e-4 * scale
    assert np.linalg.norm(a.rho - ref) <= 1e-4 * scale
    # feasible at every frequency, not only in the working set
    assert np.all(con.violation(a.rho) <= 1e-5 * con.bound)
    assert a.criterion <= d.criterion * (1 + 1e-6) + 1e-9
    assert a.active.shape == con.c.shape
    if a.active.any():
        # Clarabel may end a random problem at 'optimal_inaccurate' (seed=2097150, n=3): the status says so after
        # the active-set verdict, feasibility having been checked at every frequency above
        assert a.status.split(", solver accuracy reduced")[0] == "optimal (constraints active)"
        np.testing.assert_allclose(np.abs(con.values(a.rho))[a.active], con.bound[a.active], rtol=1e-5)


def test_inactive_constraints_give_least_squares(rng):
    prob, con = _random_problem(7, active=False)
    out = solve_problem(prob, con)
    ref, *_ = np.linalg.lstsq(prob.A, prob.b, rcond=None)
    np.testing.assert_allclose(out.rho, ref, rtol=1e-10)
    assert out.status == "optimal" and not out.active.any()
    assert out.iterations == 0                       # the LS solution was feasible: no conic solve


def test_active_set_works_on_a_few_frequencies_when_few_are_active():
    prob, con = _random_problem(3, n=3, K=400)
    out = solve_problem(prob, con)
    assert out.working_set.size < con.c.size
    np.testing.assert_allclose(out.rho, _reference(prob, con), atol=1e-5)


@pytest.mark.parametrize("method", ["active-set", "direct"])
def test_infeasible_cones_raise(method):
    # |rho - 2| <= 0.5 and |rho + 2| <= 0.5 cannot both hold
    prob = LinearProblem(np.ones((3, 1)), np.zeros(3))
    con = StabilityConstraint(np.array([2.0, -2.0]), np.array([[1.0], [1.0]]), np.array([0.5, 0.5]),
                              np.array([0.1, 0.2]), "two disjoint discs")
    with pytest.raises(InfeasibleError, match="two disjoint discs.*reconsider the reference model"):
        solve_problem(prob, con, method=method)


def test_equality_constraints(rng):
    A = rng.standard_normal((30, 4))
    b = rng.standard_normal(30)
    Aeq = np.array([[1.0, 1.0, 1.0, 1.0]])
    beq = np.array([1.0])
    out = solve_problem(LinearProblem(A, b, Aeq, beq))
    # KKT system of the equality-constrained least squares
    KKT = np.block([[2 * A.T @ A, Aeq.T], [Aeq, np.zeros((1, 1))]])
    ref = np.linalg.solve(KKT, np.r_[2 * A.T @ b, beq])[:4]
    np.testing.assert_allclose(out.rho, ref, rtol=1e-10)
    assert np.isclose(out.rho.sum(), 1.0)
    # with the cones as well
    prob, con = _random_problem(11, n=4)
    beq = Aeq @ con.info["rho_f"]                     # the cones are feasible at rho_f
    prob.A_eq, prob.b_eq = Aeq, beq
    r2 = solve_problem(prob, con)
    np.testing.assert_allclose(r2.rho, _reference(prob, con, Aeq, beq), atol=1e-5)
    assert np.isclose(r2.rho.sum(), beq[0])
    assert np.all(con.violation(r2.rho) <= 1e-5 * con.bound)


def test_inconsistent_equalities_raise():
    prob = LinearProblem(np.eye(2), np.ones(2), A_eq=np.array([[1.0, 0.0], [1.0, 0.0]]),
                         b_eq=np.array([0.0, 1.0]))
    with pytest.raises(InfeasibleError, match="equality constraints"):
        solve_problem(prob)


def test_unknown_method():
    prob, con = _random_problem(0)
    with pytest.raises(InputError, match="`method`"):
        solve_problem(prob, con, method="interior")


@pytest.mark.parametrize("method", ["active-set", "direct"])
def test_solver_failure_is_reported(monkeypatch, method):
    prob, con = _random_problem(1)

    def fail(self, *args, **kwargs):
        raise cp.error.SolverError("simulated solver crash")

    monkeypatch.setattr(cp.Problem, "solve", fail)
    with pytest.raises(SolverError, match="simulated solver crash.*solver="):
        solve_problem(prob, con, method=method)


def test_solver_returning_garbage_status_is_reported(monkeypatch):
    prob, con = _random_problem(2)

    def unbounded(self, *args, **kwargs):
        self._status = "unbounded"
        return None

    monkeypatch.setattr(cp.Problem, "solve", unbounded)
    monkeypatch.setattr(cp.Problem, "status", property(lambda self: getattr(self, "_status", None)))
    with pytest.raises(SolverError, match="status 'unbounded'"):
        solve_problem(prob, con)


def test_other_solver_gives_the_same_answer():
    prob, con = _random_problem(5, n=3)
    a = solve_problem(prob, con)
    s = solve_problem(prob, con, solver="SCS")
    np.testing.assert_allclose(s.rho, a.rho, atol=1e-3)


def test_smallest_bound_and_infeasible_message():
    from ddmrc.solve import smallest_bound
    # |rho - 2| <= t and |rho + 2| <= t: smallest t = 2 at rho = 0
    prob = LinearProblem(np.ones((3, 1)), np.zeros(3))
    con = StabilityConstraint(np.array([2.0, -2.0]), np.array([[1.0], [1.0]]), np.array([0.5, 0.5]),
                              np.array([0.1, 0.2]), "two disjoint discs")
    t, rho = smallest_bound(con)
    assert abs(t - 2.0) < 1e-6 and abs(rho[0]) < 1e-5
    with pytest.raises(InfeasibleError, match="smallest max_k .* is 2"):
        solve_problem(prob, con)


# --- rank decisions, non-finite data, solver tolerances and statuses (issue 15) ---------------------------------

def test_rank_decision_does_not_depend_on_column_scales(rng):
    A = rng.standard_normal((40, 3))
    b = rng.standard_normal(40)
    ref = solve_problem(LinearProblem(A, b)).rho
    for s in (1e-12, 1e-10, 1e12):                       # the units of y scale every column alike
        np.testing.assert_allclose(solve_problem(LinearProblem(A * s, b)).rho * s, ref, rtol=1e-10)
    scales = np.array([1e-4, 1.0, 1e4])                 # columns of very different sizes, independent
    np.testing.assert_allclose(solve_problem(LinearProblem(A * scales, b)).rho * scales, ref, rtol=1e-8)


def test_rank_deficiency_names_the_parameters(rng):
    A = rng.standard_normal((20, 4))
    A[:, 2] = 0.0
    with pytest.raises(InputError, match=r"rank deficient.*not determined: rho\[2\]"):
        solve_problem(LinearProblem(A, rng.standard_normal(20)))
    A[:, 2] = 1e-14 * A[:, 0]                           # negligible next to the other columns
    with pytest.raises(InputError, match=r"not determined: rho\[2\]"):
        solve_problem(LinearProblem(A, rng.standard_normal(20)))
    with pytest.raises(InputError, match=r"the criterion matrix is zero"):
        solve_problem(LinearProblem(np.zeros((20, 2)), rng.standard_normal(20)))


@pytest.mark.parametrize("where", ["A", "b", "c"])
def test_non_finite_problem_data_are_refused(where):
    prob, con = _random_problem(3)
    if where == "A":
        prob.A[1, 1] = np.nan
    elif where == "b":
        prob.b[0] = np.inf
    else:
        con.c[2] = np.nan
    with pytest.raises(InputError, match=r"contains NaN or inf"):
        solve_problem(prob, con)


def test_constraint_without_frequencies_is_refused():
    prob, con = _random_problem(3)
    empty = StabilityConstraint(con.c[:0], con.D[:0], con.bound[:0], con.w[:0])
    with pytest.raises(InputError, match=r"no frequencies"):
        solve_problem(prob, empty)


def test_solver_tolerance():
    from ddmrc.solve import solver_tolerance
    assert solver_tolerance() == solver_tolerance("CLARABEL") == 1e-6
    assert solver_tolerance("SCS") == pytest.approx(1e-4)
    assert solver_tolerance("SCS", {"eps_abs": 1e-9, "eps_rel": 1e-9}) == 1e-6
    assert solver_tolerance("SCS", {"eps_abs": 1e-3}) == pytest.approx(1e-2)
    assert solver_tolerance("CLARABEL", {"tol_feas": 1e-5}) == pytest.approx(1e-4)


def test_solver_options_reach_the_solver(monkeypatch):
    prob, con = _random_problem(4)
    seen = {}
    real = cp.Problem.solve

    def spy(self, *args, **kwargs):
        seen.update(kwargs)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(cp.Problem, "solve", spy)
    solve_problem(prob, con, solver="SCS", solver_options={"eps_abs": 1e-8, "eps_rel": 1e-8})
    assert seen["solver"] == "SCS" and seen["eps_abs"] == 1e-8


def test_infeasible_inaccurate_but_clearly_infeasible_is_an_infeasible_error(monkeypatch):
    # two disjoint discs |rho - 2| <= 0.5 and |rho + 2| <= 0.5: the minimax bound (2) decides without a certificate
    prob = LinearProblem(np.ones((3, 1)), np.zeros(3))
    con = StabilityConstraint(np.array([2.0, -2.0]), np.array([[1.0], [1.0]]), np.array([0.5, 0.5]),
                              np.array([0.1, 0.2]), "two disjoint discs")
    monkeypatch.setattr(problem, "_socp_z", lambda *a, **k: (None, "infeasible_inaccurate", None))
    with pytest.raises(InfeasibleError, match="smallest max_k .* is 2"):
        solve_problem(prob, con)


def test_solver_layer_is_the_only_cvxpy_importer():
    # one solver layer: every convex problem of ddmrc is posed through ddmrc.solve, the only package importing cvxpy
    root = pathlib.Path(__file__).resolve().parents[1] / "ddmrc"
    importers = {p.relative_to(root).as_posix() for p in root.rglob("*.py")
                 if re.search(r"^\s*(import cvxpy|from cvxpy)", p.read_text(encoding="utf-8"), re.M)}
    assert importers and all(p.startswith("solve/") for p in importers), sorted(importers)


def test_set_blas_threads():
    old = solve_pkg.set_blas_threads(None)
    try:
        assert problem.BLAS_THREADS is None
        assert solve_pkg.set_blas_threads(2) is None and problem.BLAS_THREADS == 2
        for bad in (0, -1, 1.5, True, "2"):
            with pytest.raises(InputError, match="positive integer"):
                solve_pkg.set_blas_threads(bad)
    finally:
        solve_pkg.set_blas_threads(old)
    assert problem.BLAS_THREADS == old


def test_nullspace_param():
    rho_p, N = nullspace_param(None, None, 3)
    np.testing.assert_array_equal(rho_p, np.zeros(3))
    np.testing.assert_array_equal(N, np.eye(3))
    A = np.array([[1.0, 1.0, 0.0]])
    rho_p, N = nullspace_param(A, [2.0], 3)
    np.testing.assert_allclose(A @ rho_p, [2.0])
    assert N.shape == (3, 2)
    np.testing.assert_allclose(A @ N, 0, atol=1e-15)
    np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-15)

"""Library helpers that the notebooks used to define themselves (issue 16, item 6)."""

import control
import numpy as np
import pytest

import ddmrc
from ddmrc import accuracy, evaluation, structures, systems
from ddmrc.exceptions import InputError
from ddmrc.plants import benchmarks as bm
from ddmrc.solve import LinearProblem, solve_problem


def _notebook_problem(G, M, K, n):
    """The criterion problem exactly as ch02_identification and ch05_accuracy defined it."""
    on, od = systems.one_minus(*systems.qcoeffs(M))
    f2 = np.convolve(on, on), np.convolve(od, od)
    w = 2 * np.pi * np.arange(n) / n
    Bw = K.freqresp_times(w, *f2) * systems.freqresp(G, w)
    aw = (1 - systems.freqresp(M, w)) * systems.freqresp(M, w)
    A = np.vstack([Bw.real.T, Bw.imag.T]) / np.sqrt(n)
    return A, np.concatenate([aw.real, aw.imag]) / np.sqrt(n)


def test_one_minus_squared():
    M = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    num, den = accuracy.one_minus_squared(M)
    w = np.linspace(0.1, 3, 7)
    np.testing.assert_allclose(systems.freqresp((num, den), w), (1 - systems.freqresp(M, w)) ** 2, rtol=1e-13)


def test_criterion_ls_is_the_notebooks_problem_bit_for_bit():
    G, K = bm.flexible_transmission_nmp(), structures.integral(5)
    M = bm.flexible_reference(0.606)
    A, b = accuracy.criterion_ls(G, M, K, n_grid=1 << 12)
    A0, b0 = _notebook_problem(G, M, K, 1 << 12)
    assert np.array_equal(A, A0) and np.array_equal(b, b0)


def test_criterion_ls_gives_J_and_rho0():
    G, K = bm.flexible_transmission_nmp(), structures.integral(5)
    rho_T = np.array([0.2045, -0.2715, 0.2931, -0.2396, 0.1643, 0.0084])          # T (5.33)
    M1 = control.minreal(control.feedback(K.controller(rho_T) * G, 1), verbose=False)
    P = LinearProblem(*accuracy.criterion_ls(G, M1, K))
    rho0 = solve_problem(P).rho
    np.testing.assert_allclose(rho0, rho_T, atol=1e-8)                              # Case C1: K(rho0) = K*
    assert P.criterion(rho0) < 1e-20
    M2 = bm.flexible_reference(0.606)                                              # Case C2
    P2 = LinearProblem(*accuracy.criterion_ls(G, M2, K))
    x = solve_problem(P2).rho + 0.03
    J_exact = evaluation.criterion_J(G, M2, K.controller(x))
    assert abs(P2.criterion(x) - J_exact) < 1e-10 * J_exact


def test_criterion_ls_refuses_bad_input():
    G, K = bm.flexible_transmission_nmp(), structures.integral(5)
    with pytest.raises(InputError, match="n_grid"):
        accuracy.criterion_ls(G, bm.flexible_reference(0.606), K, n_grid=10)
    with pytest.raises(InputError):                                                 # 1 - M without a zero at 1
        accuracy.criterion_ls(G, ddmrc.qtf([0, 0.5], [1, -0.2], 1), K)

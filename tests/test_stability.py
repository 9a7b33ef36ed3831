"""Tests of ddmrc.stability: the data-driven estimates of Delta(rho) and the circulant LMI."""

import numpy as np
import pytest
from helpers import stable_plants, tf_response
from hypothesis import assume, given
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P

import ddmrc
from ddmrc import Experiment, plants, signals, stability, structures
from ddmrc.exceptions import InputError
from ddmrc.plants import benchmarks


def _delta_response(Ms, G, K, w):
    """Delta = Ms - K (1 - Ms) G at w, from python-control."""
    Msw = tf_response(Ms, w)
    return Msw - tf_response(K, w) * (1 - Msw) * tf_response(G, w)


def _ol(G, nbits=5, periods=2, **kw):
    Np = 2 ** nbits - 1
    return plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(nbits, periods), period=Np, **kw)


# --- default lines ----------------------------------------------------------------------------

def test_default_lines_prbs_drops_dc_only():
    X = np.fft.fft(signals.prbs(6))
    k = stability.default_lines(X)
    np.testing.assert_array_equal(k, np.arange(1, 32))
    np.testing.assert_array_equal(stability.default_lines(X, min_excitation=0.0), np.arange(0, 32))


def test_default_lines_multisine_keeps_excited_lines():
    X = np.fft.fft(signals.multisine(40, lines=[0, 2, 5, 9], amplitudes=[1.0, 1.0, 1.0, 0.01]))
    # the weak line 9 (power 1e-4 of the others) is left out although most lines are not excited at all
    np.testing.assert_array_equal(stability.default_lines(X), [0, 2, 5])
    np.testing.assert_array_equal(stability.default_lines(X, n_int_excluded=True), [2, 5])
    amps = np.ones(19)
    amps[6] = 0.2                                          # line 7 at 4 % of the median power
    X = np.fft.fft(signals.multisine(40, amplitudes=amps))
    np.testing.assert_array_equal(stability.default_lines(X), np.setdiff1d(np.arange(1, 20), [7]))
    np.testing.assert_array_equal(stability.default_lines(X, min_excitation=0.01), np.arange(1, 20))


# --- periodic constraint (3.16): exact for noise-free periodic data ---------------------------

@given(G=stable_plants(), rho=st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_periodic_open_loop_constraint_is_delta(G, rho):
    exp = _ol(G)
    M = benchmarks.flexible_reference(a=0.5)
    s = structures.fir(2)
    con = stability.periodic_constraint(exp, s, delta_N=0.9, Ms=M)
    w = 2 * np.pi * np.arange(1, 16) / 31
    np.testing.assert_allclose(con.w, w)
    np.testing.assert_allclose(con.bound, 0.9)
    ref = _delta_response(M, G, s.controller(rho), w)
    np.testing.assert_allclose(con.values(rho), ref, rtol=1e-9, atol=1e-10)
    assert np.isclose(con.delta_hat(rho), np.abs(ref).max(), rtol=1e-9)
    np.testing.assert_allclose(con.violation(rho), np.abs(ref) - 0.9, atol=1e-9)


def test_periodic_open_loop_constraint_integral_structure_at_dc():
    G = benchmarks.flexible_transmission()
    M = benchmarks.flexible_reference()
    exp = _ol(G, nbits=6)
    s = structures.integral(1)
    w = 2 * np.pi * np.arange(0, 32) / 63
    con = stability.periodic_constraint(exp, s, Ms=M, frequencies=w)
    rho = np.array([0.3, -0.2])
    ref = _delta_response(M, G, s.controller(rho), w[1:])
    np.testing.assert_allclose(con.values(rho)[1:], ref, rtol=1e-8, atol=1e-10)
    # at DC the integrator cancels against the zero of 1 - M = (1 - q^-1) q(q^-1) / md(q^-1):
    # Delta(1) = M(1) - (rho_0 + rho_1) q(1) / md(1) G(1)
    mn, md = ddmrc.systems.qcoeffs(M)
    q, rem = P.polydiv(P.polysub(md, mn), [1.0, -1.0])
    assert np.allclose(rem, 0, atol=1e-12)
    dc = 1.0 - rho.sum() * q.sum() / md.sum() * tf_response(G, [0.0])[0]
    assert np.isclose(con.values(rho)[0], dc, rtol=1e-9)
    np.testing.assert_allclose(con.bound, 1.0)               # delta_N=None: estimate only


@given(G=stable_plants(), ks=st.floats(0.05, 0.3), rho=st.lists(st.floats(-1, 1), min_size=2, max_size=2))
def test_periodic_closed_loop_constraint_is_delta(G, ks, rho):
    Ks = ddmrc.qtf([ks], [1.0], 1)
    assume(ddmrc.systems.is_stabilizing(G, Ks))
    r = signals.prbs(5, 2)
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, r, period=31)
    s = structures.fir(1)
    K = s.controller(rho)
    w = 2 * np.pi * np.arange(1, 16) / 31
    # (3.19): Ms is the closed loop of the experiment
    con = stability.periodic_constraint(exp, s)
    Ms, _ = ddmrc.systems.closed_loop(G, Ks)
    np.testing.assert_allclose(con.values(rho), _delta_response(Ms, G, K, con.w), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(con.w, w)
    # a given Ms: Ms u2 - K (1 - Ms) y against u2
    Mg = benchmarks.flexible_reference(a=0.5)
    con2 = stability.periodic_constraint(exp, s, Ms=Mg)
    np.testing.assert_allclose(con2.values(rho), _delta_response(Mg, G, K, con2.w), rtol=1e-8, atol=1e-10)


def test_periodic_closed_loop_integral_structure_drops_dc():
    G = ddmrc.qtf([0, 0.5], [1, -0.6], 1)
    Ks = ddmrc.qtf([0.2], [1, -1], 1)
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, signals.prbs(5, 2), period=31)
    con = stability.periodic_constraint(exp, structures.integral(0))
    assert np.all(con.w > 0)
    with pytest.raises(InputError, match="DC line.*`frequencies`"):
        stability.periodic_constraint(exp, structures.integral(0), frequencies=[0.0, 2 * np.pi / 31])


def test_periodic_constraint_bad_input():
    exp = _ol(benchmarks.flexible_transmission())
    s = structures.fir(1)
    with pytest.raises(InputError, match="`Ms`"):
        stability.periodic_constraint(exp, s)
    M = benchmarks.flexible_reference()
    with pytest.raises(InputError, match="`frequencies` must be DFT lines"):
        stability.periodic_constraint(exp, s, Ms=M, frequencies=[0.1])
    with pytest.raises(InputError, match="`frequencies` must be DFT lines"):
        stability.periodic_constraint(exp, s, Ms=M, frequencies=[-2 * np.pi / 31])
    with pytest.raises(InputError, match="`Ms` is not stable"):
        stability.periodic_constraint(exp, s, Ms=ddmrc.qtf([0, 1], [1, -1.1], 1))
    ms = signals.multisine(31, lines=[1, 2, 3], periods=2)
    expm = plants.open_loop_experiment(plants.LinearPlant(benchmarks.flexible_transmission()), ms, period=31)
    with pytest.raises(InputError, match="not excited"):
        stability.periodic_constraint(expm, s, Ms=M, frequencies=2 * np.pi * np.array([1, 5]) / 31)
    # by default only the excited lines are used
    np.testing.assert_allclose(stability.periodic_constraint(expm, s, Ms=M).w,
                               2 * np.pi * np.arange(1, 4) / 31)


# --- non-periodic constraint (3.10) -----------------------------------------------------------

def test_nonperiodic_open_loop_constraint_approximates_delta(rng):
    G = ddmrc.qtf([0, 0.5, 0.3], [1, -0.5], 1)
    M = ddmrc.qtf([0, 0.6], [1, -0.4], 1)
    r = rng.standard_normal(100_000)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), r)
    s = structures.fir(1)
    rho = np.array([0.5, -0.2])
    con = stability.nonperiodic_constraint(exp, s, Ms=M, l2=25, delta_N=0.8)
    np.testing.assert_allclose(con.w, 2 * np.pi * np.arange(1, 26) / 51)    # M(1) = 1: DC left out
    np.testing.assert_allclose(con.values(rho), _delta_response(M, G, s.controller(rho), con.w), atol=0.03)
    assert con.info["l2"] == 25


def test_nonperiodic_closed_loop_integral_structure(rng):
    # (3.19) with an integral structure: K y is formed with the integrator, DC is left out
    G = ddmrc.qtf([0, 0.5], [1, -0.6], 1)
    Ks = ddmrc.qtf([0.2], [1, -1], 1)
    r = rng.standard_normal(100_000)
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, r)
    s = structures.integral(0)
    con = stability.nonperiodic_constraint(exp, s, l2=20)
    np.testing.assert_allclose(con.w, 2 * np.pi * np.arange(1, 21) / 41)
    Ms, _ = ddmrc.systems.closed_loop(G, Ks)
    rho = np.array([0.15])
    np.testing.assert_allclose(con.values(rho), _delta_response(Ms, G, s.controller(rho), con.w), atol=0.05)
    with pytest.raises(InputError, match="DC line"):
        stability.nonperiodic_constraint(exp, s, l2=20, frequencies=[0.0, 0.5])


def test_nonperiodic_constraint_bad_input(rng):
    r = rng.standard_normal(200)
    exp = Experiment(r, r)
    s = structures.fir(0)
    M = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    for l2 in (0, 100, 2.5):
        with pytest.raises(InputError, match="`l2`"):
            stability.nonperiodic_constraint(exp, s, Ms=M, l2=l2)
    with pytest.raises(InputError, match="`Ms`"):
        stability.nonperiodic_constraint(exp, s, l2=5)
    with pytest.raises(InputError, match="`l2`"):
        stability.stability_constraint(exp, s, Ms=M)


# --- circulant LMI (3.26) ---------------------------------------------------------------------

def test_circulant_matrix_layout():
    C = stability._circulant(np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(C, [[1, 2, 3], [3, 1, 2], [2, 3, 1]])


@given(seed=st.integers(0, 2**32 - 1), dN=st.floats(0.3, 0.95))
def test_circulant_lmi_is_equivalent_to_dft_constraints(seed, dN):
    g = np.random.default_rng(seed)
    G = ddmrc.qtf([0, 0.8, 0.3], [1, -0.5], 1)
    M = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(4, 2), period=15,
                                      noise_std=0.2, seed=g)
    s = structures.fir(1)
    Crr, C0, Cc = stability.circulant_lmi(exp, s, Ms=M)
    assert Crr.shape == C0.shape == (15, 15) and Cc.shape == (2, 15, 15)
    rho = g.uniform(-1, 1, 2)
    Ce = C0 - np.tensordot(rho, Cc, axes=1)
    # eigenvalues: Phi_r and Phi_{r eps_s} at every line (3.28)-(3.29)
    w = 2 * np.pi * np.arange(15) / 15
    U = np.exp(-1j * np.outer(np.arange(15), w)) / np.sqrt(15)
    lam_rr = np.diag(U.conj().T @ Crr @ U)
    lam_e = np.diag(U.conj().T @ Ce @ U)
    R = exp.dft["R"]
    np.testing.assert_allclose(np.abs(lam_rr), np.abs(R) ** 2 / 15, rtol=1e-9)
    con = stability.periodic_constraint(exp, s, Ms=M, frequencies=w[:8])
    np.testing.assert_allclose(np.abs(lam_e[:8]), np.abs(con.values(rho)) * np.abs(R[:8]) ** 2 / 15,
                               rtol=1e-8, atol=1e-12)
    # the LMI holds iff every |Delta-hat_k| <= delta_N
    Z = np.block([[dN ** 2 * Crr @ Crr, Ce], [Ce.T, np.eye(15)]])
    lmin = np.linalg.eigvalsh((Z + Z.T) / 2).min()
    margin = con.delta_hat(rho) - dN
    assume(abs(margin) > 1e-6)
    assert (lmin >= -1e-12) == (margin < 0)


def test_circulant_lmi_needs_open_loop_periodic(rng):
    r = rng.standard_normal(60)
    M = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    with pytest.raises(InputError, match="open-loop periodic"):
        stability.circulant_lmi(Experiment(r, r), structures.fir(0), Ms=M)


# --- the DC line in the default frequency sets ------------------------------------------------

def test_default_drops_dc_only_where_it_cannot_hold():
    # a multisine that excites DC: the excitation rule keeps it, the rule Delta(1) = Ms(1) = 1 decides
    G = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    x = signals.multisine(31, lines=np.arange(0, 16), periods=2)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), x, period=31)
    unit = ddmrc.qtf([0, 0.5], [1, -0.5], 1)                  # M(1) = 1
    other = ddmrc.qtf([0, 0.4], [1, -0.5], 1)                 # M(1) = 0.8
    fir = structures.fir(1)
    assert stability.periodic_constraint(exp, fir, Ms=unit).w[0] > 0
    con = stability.periodic_constraint(exp, fir, Ms=unit, frequencies=[0.0])   # explicit: kept
    np.testing.assert_allclose(con.values([0.3, -2.0]), 1.0, atol=1e-12)       # whatever rho
    assert stability.periodic_constraint(exp, fir, Ms=other).w[0] == 0
    # with an integrator K(1 - Ms) is finite and nonzero at DC: Delta(1) depends on rho, DC stays
    assert stability.periodic_constraint(exp, structures.integral(1), Ms=unit).w[0] == 0


def test_nonperiodic_default_keeps_dc_when_informative(rng):
    r = rng.standard_normal(500)
    exp = plants.open_loop_experiment(plants.LinearPlant(ddmrc.qtf([0, 0.5], [1, -0.5], 1)), r)
    con = stability.nonperiodic_constraint(exp, structures.fir(1), Ms=ddmrc.qtf([0, 0.4], [1, -0.5], 1),
                                           l2=10)
    np.testing.assert_allclose(con.w, 2 * np.pi * np.arange(11) / 21)
    con = stability.nonperiodic_constraint(exp, structures.integral(0), Ms=ddmrc.qtf([0, 0.5], [1, -0.5], 1),
                                           l2=10)
    np.testing.assert_allclose(con.w, 2 * np.pi * np.arange(11) / 21)


# --- bad input and solver reporting (issue 15) ---------------------------------------------------------------

@pytest.mark.parametrize("periodic", [True, False])
def test_empty_or_bad_frequencies(periodic):
    G = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    M = ddmrc.qtf([0, 0.4], [1, -0.6], 1)
    exp = _ol(G, 5, 4) if periodic else plants.open_loop_experiment(plants.LinearPlant(G),
                                                                      np.random.default_rng(0).standard_normal(400))
    kw = {} if periodic else {"l2": 10}
    with pytest.raises(InputError, match=r"`frequencies` is empty"):
        stability.stability_constraint(exp, structures.fir(1), Ms=M, frequencies=[], **kw)
    with pytest.raises(InputError, match=r"`frequencies` contains NaN"):
        stability.stability_constraint(exp, structures.fir(1), Ms=M, frequencies=[np.nan], **kw)
    with pytest.raises(ddmrc.InputTypeError, match=r"`frequencies` must be a sequence"):
        stability.stability_constraint(exp, structures.fir(1), Ms=M, frequencies="all", **kw)


def test_ms_equal_to_one_is_refused():
    exp = _ol(ddmrc.qtf([0, 0.5], [1, -0.5], 1))
    with pytest.raises(InputError, match=r"`Ms` = 1: 1 - Ms is identically zero.*no delta_N < 1"):
        stability.periodic_constraint(exp, structures.fir(1), Ms=ddmrc.qtf([1], [1], 1))


def test_solve_circulant_lmi_needs_open_loop_periodic_data(rng):
    r = rng.standard_normal(60)
    exp = Experiment(r, np.roll(r, 1))
    M = ddmrc.qtf([0, 0.5], [1, -0.5], 1)
    prob = ddmrc.solve.LinearProblem(np.eye(1), np.zeros(1))
    with pytest.raises(InputError, match="open-loop periodic data; these are non-periodic"):
        stability.solve_circulant_lmi(prob, exp, structures.fir(0), Ms=M, delta_N=0.5)


@pytest.mark.parametrize("status", ["infeasible_inaccurate", "optimal_inaccurate"])
def test_circulant_lmi_inaccurate_statuses(monkeypatch, status):
    import cvxpy as cp

    from ddmrc.correlation import correlation_problem
    G = benchmarks.delay_plant()
    M = benchmarks.delay_reference()
    Ms = benchmarks.delay_reference(c=0.95)
    exp = _ol(G, 5, 2)
    K = structures.fir(0)
    prob, _, _ = correlation_problem(exp, M, K, l1=15)
    real = cp.Problem.solve

    def patched(self, *args, **kwargs):                    # the LMI only (cvxpy's status reads _status)
        out = real(self, *args, **kwargs)
        if any(isinstance(c, cp.constraints.PSD) for c in self.constraints):
            self._status = status
        return out

    monkeypatch.setattr(cp.Problem, "solve", patched)
    if status == "optimal_inaccurate":
        out = stability.solve_circulant_lmi(prob, exp, K, Ms=Ms, delta_N=0.999)
        assert "optimal_inaccurate" in out.status
    else:
        # without a certificate the DFT form at every line decides (Theorem 3.5): Delta(1) = Ms(1) = 1 > 0.5 is
        # certainly infeasible; with the altered Ms the LMI is feasible, so the status is reported, not trusted
        with pytest.raises(ddmrc.InfeasibleError, match=r"smallest max_k \|Delta-hat\(w_k\)\| over all lines"):
            stability.solve_circulant_lmi(prob, exp, K, Ms=M, delta_N=0.5)
        with pytest.raises(ddmrc.SolverError, match=r"status 'infeasible_inaccurate'.*no certificate.*tighter"):
            stability.solve_circulant_lmi(prob, exp, K, Ms=Ms, delta_N=0.999)

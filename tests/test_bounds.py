"""Tests of ddmrc.bounds: the finite-data bounds of T §3.5 (Theorems 3.6 and 3.7) and their designs."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ddmrc
from ddmrc import Experiment, bounds, plants, signals, structures
from ddmrc.exceptions import InfeasibleError, InputError, InputTypeError
from ddmrc.plants import benchmarks
from ddmrc.systems import hinfnorm, one_minus, qcoeffs

G = benchmarks.flexible_transmission()
M = benchmarks.flexible_reference(0.606)
K = structures.integral(5)


def _exp(nbits=5, periods=4, **kw):
    Np = 2 ** nbits - 1
    return plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(nbits, periods), period=Np, **kw)


def _rho0():
    """The noise-free CbT controller of T §3.6.2 (Np = 31, l1 = 15)."""
    return ddmrc.cbt(_exp(), M, K, l1=15, L="1-M").rho


# --- the formulas of Theorems 3.6 and 3.7 against a direct computation --------------------------

@given(A=st.floats(0.0, 5.0), gamma=st.floats(0.0, 0.99), p=st.floats(0.01, 0.999), sigma=st.floats(0.0, 3.0),
       Hv=st.floats(0.0, 4.0), n_p=st.integers(1, 500), Np=st.integers(1, 5000), phi=st.floats(1e-3, 10.0),
       KM=st.floats(0.0, 10.0))
def test_theorem_formulas(A, gamma, p, sigma, Hv, n_p, Np, phi, KM):
    x = KM * np.sqrt(-np.log(1 - p) * Hv ** 2 * sigma ** 2 / (n_p * phi))
    d36 = 1 - A * gamma / (1 - gamma) ** 2 * np.pi / Np - x
    d37 = 1 - 2 * (A * gamma ** Np / (1 - gamma)) - x
    np.testing.assert_allclose(bounds.theorem36_delta_N(A, gamma, p, sigma, Hv, n_p, Np, phi, KM), d36,
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(bounds.theorem37_delta_N(A, gamma, p, sigma, Hv, n_p, Np, phi, KM), d37,
                               rtol=1e-12, atol=1e-12)
    b = bounds.theorem36_bound(A, gamma, p, sigma, Hv, n_p, Np, phi)
    np.testing.assert_allclose(b.c1, bounds.grid_error(A, gamma, Np), rtol=1e-14)
    np.testing.assert_allclose(b.delta_N(KM), d36, rtol=1e-12, atol=1e-12)
    if b.c2 > 0 and b.max_KM >= 0:
        np.testing.assert_allclose(b.delta_N(b.max_KM), 0.0, atol=1e-9)


def test_theorem37_tighter_than_36_for_long_periods():
    # T: "This error bound is tighter than that of Theorem 3.6"
    args = (0.02, 0.95, 0.95, 0.5, 1.0, 16, 255, 1.0, 1.0)
    assert bounds.theorem37_delta_N(*args) > bounds.theorem36_delta_N(*args)


def test_noise_factor_is_rayleigh_quantile():
    # |e| of a complex Gaussian with E|e|^2 = s^2 exceeds x with probability exp(-x^2/s^2) (A.3)
    rng = np.random.default_rng(1)
    s = 0.3
    e = s / np.sqrt(2) * (rng.standard_normal(200_000) + 1j * rng.standard_normal(200_000))
    x = bounds.noise_factor(0.9, s, 1.0, 1, 1.0)
    assert abs(np.mean(np.abs(e) < x) - 0.9) < 0.005


@pytest.mark.parametrize("kw, name", [
    (dict(A=-1.0), "A"), (dict(gamma=1.0), "gamma"), (dict(gamma=-0.1), "gamma"), (dict(p=1.0), "p"),
    (dict(p=0.0), "p"), (dict(sigma=-1.0), "sigma"), (dict(n_p=0), "n_p"), (dict(Np=0), "Np"),
    (dict(Phi_r_min=0.0), "Phi_r_min"), (dict(KM_inf=-1.0), "KM_inf"), (dict(Hv_inf=np.nan), "Hv_inf"),
])
def test_formula_bad_arguments_name_the_argument(kw, name):
    args = dict(A=0.1, gamma=0.9, p=0.95, sigma=0.5, Hv_inf=1.0, n_p=4, Np=255, Phi_r_min=1.0, KM_inf=1.0)
    args.update(kw)
    with pytest.raises(InputError, match=f"`{name}`"):
        bounds.theorem36_delta_N(**args)


def test_formula_bad_type():
    with pytest.raises(InputTypeError, match="`A`"):
        bounds.grid_error("big", 0.9, 10)


def test_line_radii():
    Np = 255
    np.testing.assert_allclose(bounds.line_radii(np.arange(128), Np), np.pi / Np)
    r = bounds.line_radii(np.arange(1, 128), Np)
    np.testing.assert_allclose(r[0], 2 * np.pi / Np)
    np.testing.assert_allclose(r[1:], np.pi / Np)
    with pytest.raises(InputError, match="`lines`"):
        bounds.line_radii([200], Np)


# --- realisations and the bounded real lemma ----------------------------------------------------

def test_km_realisation_matches_transfer_function(rng):
    ss = bounds.km_realisation(K, M)
    rho = rng.standard_normal(K.n_params)
    w = np.linspace(0.0, np.pi, 37)
    on, od = one_minus(*qcoeffs(M))
    Kw = K.freqresp_times(w, on, od).T @ rho                 # (1 - M) K, integrator cancelled at DC
    np.testing.assert_allclose(ss.freqresp(w, rho), Kw, rtol=1e-10, atol=1e-12)
    sys = ss.ss(rho)
    np.testing.assert_allclose(np.asarray(sys(np.exp(1j * w[1:]))).ravel(), Kw[1:], rtol=1e-8)


def _min_norm(cons_fn):
    import cvxpy as cp
    g = cp.Variable()
    pr = cp.Problem(cp.Minimize(g), cons_fn(g))
    pr.solve(solver="CLARABEL")
    return g.value


@pytest.mark.parametrize("seed", range(4))
def test_brl_on_km_equals_sampled_norm(seed):
    import cvxpy as cp
    rng = np.random.default_rng(seed)
    ss = bounds.km_realisation(K, M)
    rho = rng.standard_normal(K.n_params)
    g = _min_norm(lambda g: bounds.brl_constraints(ss.A, ss.B, cp.Constant(ss.C(rho)), ss.D(rho), g)[0])
    np.testing.assert_allclose(g, bounds.km_hinfnorm(K, M, rho), rtol=1e-5)


@pytest.mark.parametrize("n, seed", [(1, 0), (2, 1), (5, 2), (12, 3), (24, 4), (31, 5)])
def test_fir_brl_equals_frequency_sampled_norm(n, seed):
    import cvxpy as cp
    rng = np.random.default_rng(seed)
    theta = rng.standard_normal(n) * 0.85 ** np.arange(n)
    g = _min_norm(lambda g: bounds.fir_brl_constraints(cp.Constant(theta), g)[0])
    ref = hinfnorm((theta, np.ones(1)), 1 << 15)[0]
    np.testing.assert_allclose(g, ref, rtol=2e-6)
    np.testing.assert_allclose(bounds.fir_hinfnorm(theta), ref, rtol=1e-9)


def test_fir_brl_certifies_a_bound_and_rejects_a_smaller_one(rng):
    import cvxpy as cp
    theta = rng.standard_normal(10)
    h = hinfnorm((theta, np.ones(1)), 1 << 15)[0]
    for b, ok in [(1.001 * h, True), (0.99 * h, False)]:
        pr = cp.Problem(cp.Minimize(0), bounds.fir_brl_constraints(cp.Constant(theta), b)[0])
        pr.solve(solver="CLARABEL")
        assert (pr.status == "optimal") == ok


# --- the FIR estimate (3.31) ---------------------------------------------------------------------

def test_fir_estimate_is_inverse_dft_and_least_squares(rng):
    exp = _exp(periods=3, snr=10, seed=3)
    Np = exp.period
    fe = bounds.fir_estimate(exp, K, Ms=M)
    rho = rng.standard_normal(K.n_params) * 0.2
    con = ddmrc.stability.periodic_constraint(exp, K, Ms=M, frequencies=ddmrc.systems.dft_frequencies(Np))
    lines = con.values(rho)                                   # k = 0..(Np-1)/2
    full = np.concatenate([lines, np.conj(lines[1:][::-1])])
    np.testing.assert_allclose(fe.theta(rho), np.real(np.fft.ifft(full)), atol=1e-12)
    np.testing.assert_allclose(fe.line_values(rho), full, atol=1e-12)
    np.testing.assert_allclose(fe.freqresp(2 * np.pi * np.arange(Np) / Np, rho), full, atol=1e-10)
    # (3.31): theta = [Psi Psi^T]^-1 Psi eps_s with psi(t) = [r(t) .. r(t-Np+1)] (periodic data) and eps_s in
    # periodic steady state over the record
    N = exp.N
    wN = 2 * np.pi * np.arange(N) / N
    on, od = one_minus(*qcoeffs(M))
    Msw = ddmrc.systems.freqresp(M, wN)
    eps = np.real(np.fft.ifft(Msw * np.fft.fft(exp.r) - (K.freqresp_times(wN, on, od).T @ rho) * np.fft.fft(exp.y)))
    Psi = np.array([np.roll(exp.r, i) for i in range(Np)])
    np.testing.assert_allclose(fe.theta(rho), np.linalg.solve(Psi @ Psi.T, Psi @ eps), atol=1e-12)


def test_fir_estimate_noise_free_is_the_periodic_impulse_response():
    exp = _exp(nbits=6, periods=2)
    rho = _rho0()
    fe = bounds.fir_estimate(exp, K, Ms=M)
    d = bounds.delta_impulse(M, G, K.controller(rho), 20 * exp.period)
    d_per = d.reshape(-1, exp.period).sum(axis=0)             # d(t) + d(t + Np) + ...
    np.testing.assert_allclose(fe.theta(rho), d_per, atol=1e-10)
    # and the truncation error bound (A.6) holds
    err = hinfnorm((fe.theta(rho), np.ones(1)), 1 << 14)[0]
    assert abs(err - ddmrc.evaluation.delta(M, G, K.controller(rho))[0]) <= bounds.tail_bound(d, exp.period) + 1e-9


def test_fir_estimate_dc_replacement():
    exp = _exp(snr=10, seed=1)
    fe = bounds.fir_estimate(exp, K, Ms=M)
    rho = _rho0()
    th = fe.theta(rho, dc=0.25)
    np.testing.assert_allclose(np.sum(th), 0.25, atol=1e-12)        # the DC value of the FIR model
    np.testing.assert_allclose(np.fft.fft(th)[1:], fe.line_values(rho)[1:], atol=1e-12)


def test_fir_estimate_needs_every_line_excited():
    r = signals.multisine(31, lines=[1, 2, 3], periods=2)
    exp = Experiment(r, np.roll(r, 1), period=31)
    with pytest.raises(InputError, match="every DFT line"):
        bounds.fir_estimate(exp, K, Ms=M)


def test_noise_variance_and_fir_noise_std():
    exp = _exp(nbits=6, periods=16, noise_std=0.3, seed=5)
    assert abs(bounds.noise_variance(exp) / 0.09 - 1) < 0.1
    s = bounds.fir_noise_std(exp, K, _rho0(), Ms=M)
    assert s.shape == (63,) and np.all(s == s[0]) and s[0] > 0
    s1 = bounds.fir_noise_std(exp, K, _rho0(), Ms=M, dc="line1", pooled=False)
    assert s1.shape == (63,) and np.all(s1 > 0)
    with pytest.raises(InputError, match="`dc`"):
        bounds.fir_noise_std(exp, K, _rho0(), Ms=M, dc="zero")
    with pytest.raises(InputError, match="2 periods"):
        bounds.noise_variance(_exp(periods=1))


def test_bad_data_are_rejected():
    exp = _exp()
    closed = Experiment(exp.r, exp.y, u1=np.zeros(exp.N), period=exp.period)
    with pytest.raises(InputError, match="closed-loop"):
        bounds.fir_estimate(closed, K, Ms=M)
    with pytest.raises(InputError, match="periodic"):
        bounds.fir_estimate(Experiment(exp.r, exp.y), K, Ms=M)
    with pytest.raises(InputTypeError, match="`experiment`"):
        bounds.fir_estimate(exp.r, K, Ms=M)
    with pytest.raises(InputError, match="`Ms`"):
        bounds.fir_estimate(exp, K, Ms=None)


# --- impulse responses and A, gamma -------------------------------------------------------------

def test_delta_impulse_matches_delta():
    Kc = K.controller(_rho0())
    d = bounds.delta_impulse(M, G, Kc, 4000)
    assert abs(hinfnorm((d, np.ones(1)), 1 << 14)[0] - ddmrc.evaluation.delta(M, G, Kc)[0]) < 1e-8
    with pytest.raises(InputError, match="unstable"):          # Delta of an unstable plant with Ms = M
        bounds.delta_impulse(M, ddmrc.qtf([0, 1], [1, -1.2], 1), Kc, 100)


def test_decay_fit():
    k = np.arange(200)
    d = 0.3 * 0.9 ** k * np.cos(0.7 * k)
    f = bounds.decay_fit(d, Np=100)
    assert f.check(d, z=0) and f.A >= np.abs(d[0]) - 1e-12
    assert np.all(np.abs(d) <= f.bound(k) + 1e-12)
    # minimises A gamma/(1 - gamma)^2 over gamma: no other gamma on a grid does better
    for g in (0.9, 0.92, 0.95, 0.99):
        fg = bounds.decay_fit(d, gamma=g, Np=100)
        assert fg.objective == "fixed" and fg.value >= f.value * (1 - 1e-9)
    ft = bounds.decay_fit(d, Np=100, objective="truncation")
    assert ft.value <= bounds.truncation_error(f.A, f.gamma, 100) + 1e-15
    # a noise floor: coefficients below it do not count
    fn = bounds.decay_fit(d, noise_std=0.01, z=3.0)
    assert fn.verifiable == int(np.sum(np.abs(d) > 0.03))
    assert bounds.decay_fit(np.zeros(5)).A == 0
    assert bounds.derivative_bound(d) <= f.A * f.gamma / (1 - f.gamma) ** 2 + 1e-12
    assert bounds.tail_bound(d, 100) <= bounds.truncation_error(f.A, f.gamma, 100) + 1e-12
    with pytest.raises(InputError, match="`objective`"):
        bounds.decay_fit(d, objective="best")
    with pytest.raises(InputError, match="`Np`"):
        bounds.decay_fit(d, objective="truncation")


# --- the designs ----------------------------------------------------------------------------------

def _fit():
    """A, gamma of the true Delta of the noise-free design of T §3.6.2 (Np = 255, l1 = 20)."""
    rho = ddmrc.cbt(_exp(nbits=8, periods=1), M, K, l1=20, L="1-M").rho
    return bounds.decay_fit(bounds.delta_impulse(M, G, K.controller(rho), 4000), Np=255)


def test_design36_satisfies_its_constraints():
    exp = _exp(nbits=8, periods=64, snr=10, seed=2010)
    f = _fit()
    s = exp.info["noise_std"]
    r = bounds.design_theorem36(exp, M, K, l1=20, A=f.A, gamma=f.gamma, p=0.95, sigma=s)
    c1k = r.info["c1_lines"]
    assert np.all(np.abs(r.Delta_hat) <= 1 - c1k - r.bound.c2 * r.t + 1e-7)
    assert r.t >= r.KM_inf * (1 - 1e-6)                       # the LMI bounds the norm (tight only when active)
    np.testing.assert_allclose(r.bound.c1, bounds.grid_error(f.A, f.gamma, 255))
    np.testing.assert_allclose(r.delta_N, 1 - np.max(c1k) - r.bound.c2 * r.KM_inf)
    rg = bounds.design_theorem36(exp, M, K, l1=20, A=f.A, gamma=f.gamma, p=0.95, sigma=s, norm="grid")
    np.testing.assert_allclose(rg.rho, r.rho, rtol=1e-4, atol=1e-6)


def test_design36_active_lmi_and_grid_agree():
    exp = _exp(nbits=8, periods=16, snr=10, seed=2010)
    f = _fit()
    kw = dict(l1=20, A=f.A, gamma=f.gamma, p=0.9, sigma=exp.info["noise_std"])
    r = bounds.design_theorem36(exp, M, K, **kw)
    rg = bounds.design_theorem36(exp, M, K, norm="grid", n_grid=4096, **kw)
    assert "active" in r.status
    assert abs(r.t - r.KM_inf) < 1e-4 * r.KM_inf                # active: t is pushed down to the exact norm
    assert rg.t <= rg.KM_inf + 1e-9                           # the grid under-estimates the norm
    np.testing.assert_allclose(rg.rho, r.rho, rtol=1e-2, atol=1e-3)


def test_infeasible_bounds_raise():
    exp = _exp(nbits=8, periods=4, snr=10, seed=2010)
    f = _fit()
    s = exp.info["noise_std"]
    with pytest.raises(InfeasibleError, match="leaves no bound"):
        bounds.design_theorem36(exp, M, K, l1=20, A=10.0, gamma=0.9, p=0.95, sigma=s)
    with pytest.raises(InfeasibleError, match="too small"):
        bounds.design_theorem36(exp, M, K, l1=20, A=f.A, gamma=f.gamma, p=0.95, sigma=s)
    with pytest.raises(InfeasibleError, match="DC line"):
        bounds.design_theorem37(exp, M, K, l1=20, A=f.A, gamma=f.gamma, p=0.95, sigma=s, dc="data")
    with pytest.raises(InfeasibleError, match="truncation term alone"):
        bounds.design_theorem37(_exp(snr=10, seed=1), M, K, l1=15, A=100.0, gamma=0.99, p=0.95, sigma=s)
    with pytest.raises(InfeasibleError):
        bounds.design_fir_hinf(exp, M, K, l1=20, delta_N=0.05)


def test_design37_feasible_and_lmi_equals_cutting_plane():
    exp = _exp(nbits=8, periods=64, snr=10, seed=2010)
    f = _fit()
    r = bounds.design_theorem37(exp, M, K, l1=20, A=f.A, gamma=f.gamma, p=0.95, sigma=exp.info["noise_std"])
    assert r.fir_hinf <= (1 - r.bound.c1 - r.bound.c2 * r.t) * (1 + 1e-5)
    assert len(r.info["thetas"]) == 2                         # dc="robust": both ends of the DC interval
    # LMI and cutting planes: the same optimum (small Np so that the LMI is cheap)
    e31 = _exp(nbits=5, periods=32, snr=10, seed=2010)
    res = ddmrc.cbt(e31, M, K, l1=15, L="1-M")
    fe = bounds.fir_estimate(e31, K, Ms=M)
    d = 0.8 * fe.hinfnorm(res.rho, dc=float(np.real(fe.line_values(res.rho)[1])))
    rl = bounds.design_fir_hinf(e31, M, K, l1=15, delta_N=d, hinf="lmi")
    rc = bounds.design_fir_hinf(e31, M, K, l1=15, delta_N=d, hinf="cutting-plane")
    np.testing.assert_allclose(rc.rho, rl.rho, rtol=1e-4, atol=1e-5)
    assert abs(rc.fir_hinf - d) < 1e-5 * d and abs(rl.fir_hinf - d) < 1e-5 * d


def test_design_bad_options():
    exp = _exp()
    kw = dict(l1=15, A=0.01, gamma=0.9, p=0.95, sigma=0.1)
    with pytest.raises(InputError, match="`norm`"):
        bounds.design_theorem36(exp, M, K, norm="sdp", **kw)
    with pytest.raises(InputError, match="`dc`"):
        bounds.design_theorem37(exp, M, K, dc="line1", **kw)
    with pytest.raises(InputError, match="`hinf`"):
        bounds.design_theorem37(exp, M, K, hinf="grid", **kw)
    with pytest.raises(InputError, match="`p`"):
        bounds.design_theorem36(exp, M, K, **{**kw, "p": 1.5})
    with pytest.raises(InputError, match="`delta_N`"):
        bounds.design_fir_hinf(exp, M, K, l1=15, delta_N=1.5)
    with pytest.raises(InputTypeError, match="`structure`"):
        bounds.design_theorem36(exp, M, "K", **kw)


def test_bound_design_is_a_tuning_result_that_plots():
    exp = _exp(nbits=5, periods=64, snr=10, seed=3)
    r = bounds.design_fir_hinf(exp, M, K, l1=15, delta_N=0.3, dc="data")
    assert isinstance(r, ddmrc.TuningResult) and isinstance(r, bounds.BoundDesign)
    assert r.method == "(3.32)" and r.structure is K and r.active.tolist() == [True] and r.constraint_active
    assert repr(r).startswith("BoundDesign(Theorem (3.32): rho=[")
    assert "status='optimal (constraints active)'" in repr(r)
    ax = r.plot()
    assert ax.get_lines() and ax.get_xlabel() == "frequency [rad/s]"
    plt.close(ax.figure)

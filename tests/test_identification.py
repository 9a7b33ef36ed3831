"""Tests of ddmrc.identification: Box-Jenkins fits, controller PEM (T (2.22)) and inverse-controller PEM (T (5.10))."""

import numpy as np
import pytest
from scipy.signal import lfilter

import ddmrc
from ddmrc import Experiment, InputError, InputTypeError, plants, signals, structures
from ddmrc.identification import BJResult, box_jenkins, inverse_controller, oe, pem
from ddmrc.systems import closed_loop, qcoeffs, qtf

RHO0 = np.array([0.2045, -0.2715, 0.2931, -0.2396, 0.1643, 0.0084])


def bj_data(N, rng, b=(0.6, 0.3), f=(1, -1.3, 0.6), c=(1, 0.5), d=(1, -0.85), nk=1, sigma=0.3):
    u = rng.standard_normal(N)
    e = sigma * rng.standard_normal(N)
    y = lfilter(np.concatenate([np.zeros(nk), b]), f, u) + lfilter(c, d, e)
    return u, y, np.concatenate([b, f[1:], c[1:], d[1:]])


# ------------------------------------------------------------------------------------------------ Box-Jenkins


@pytest.mark.parametrize("orders, true", [
    ((2, 2, 1, 1, 1), dict()),
    ((2, 2, 2, 2, 0), dict(c=(1, 0.3, 0.2), d=(1, -1.2, 0.5), nk=0)),
    ((3, 0, 1, 1, 2), dict(b=(1.0, -0.5, 0.25), f=(1,), nk=2)),                      # FIR plant part
    ((2, 1, 0, 0, 1), dict(f=(1, -0.7), c=(1,), d=(1,))),                            # output error
])
def test_box_jenkins_recovers_parameters(rng, orders, true):
    N = 3000
    nb, nf, nc, nd, nk = orders
    u, y, theta = bj_data(N, rng, **true)
    fit = box_jenkins(u, y, nb, nf, nc, nd, nk)
    assert isinstance(fit, BJResult) and fit.converged
    err = fit.params - theta
    std = np.sqrt(np.diag(fit.cov))
    # the reported asymptotic standard deviations scale as 1/sqrt(N); the error lies within 5 of them
    assert np.all(std < 3.0 / np.sqrt(N))
    assert np.all(np.abs(err) < 5 * std + 1e-12), (err, std)
    assert fit.loss == pytest.approx(0.09, rel=0.1)                                # var(e) = 0.3^2
    assert fit.b[:nk].tolist() == [0.0] * nk and fit.f[0] == fit.c[0] == fit.d[0] == 1.0
    assert qcoeffs(fit.G())[1].size == nf + 1 or nf == 0


def test_box_jenkins_noise_free_exact(rng):
    u = rng.standard_normal(400)
    y = lfilter([0, 0.5, 0.3], [1, -1.2, 0.5], u)
    fit = box_jenkins(u, y, 2, 2, 1, 1, 1)
    np.testing.assert_allclose(fit.params[:4], [0.5, 0.3, -1.2, 0.5], atol=1e-8)


def test_box_jenkins_fixed_and_init(rng):
    u, y, theta = bj_data(2000, rng)
    fit = box_jenkins(u, y, 2, 2, 1, 1, 1, fixed={"c": [0.5], "d": [np.nan]})
    assert fit.c.tolist() == [1.0, 0.5] and fit.free.tolist() == [True] * 4 + [False, True]
    assert fit.converged and np.all(np.abs(fit.params - theta) < 0.06)
    ref = box_jenkins(u, y, 2, 2, 1, 1, 1)
    again = box_jenkins(u, y, 2, 2, 1, 1, 1, init=ref)                               # start at the optimum
    np.testing.assert_allclose(again.params, ref.params, atol=1e-6)
    far = box_jenkins(u, y, 2, 2, 1, 1, 1, init={"b": [0.1, 0.1], "f": [1, -0.5, 0.1], "c": [0.0], "d": [0.0]})
    np.testing.assert_allclose(far.params, ref.params, atol=1e-5)
    assert far.loss == pytest.approx(ref.loss, rel=1e-8)


def test_box_jenkins_bad_input(rng):
    u, y, _ = bj_data(300, rng)
    with pytest.raises(InputError, match="same length"):
        box_jenkins(u, y[:-1], 2, 2, 1, 1)
    with pytest.raises(InputError, match="`nb`"):
        box_jenkins(u, y, 0, 2, 1, 1)
    with pytest.raises(InputError, match="`nc`"):
        box_jenkins(u, y, 2, 2, -1, 1)
    with pytest.raises(InputError, match="`nf`"):
        box_jenkins(u, y, 2, 1.5, 1, 1)
    with pytest.raises(InputError, match="too few data"):
        box_jenkins(u[:20], y[:20], 2, 2, 1, 1)
    with pytest.raises(InputError, match="unknown keys"):
        box_jenkins(u, y, 2, 2, 1, 1, fixed={"a": [1.0]})
    with pytest.raises(InputError, match="coefficients"):
        box_jenkins(u, y, 2, 2, 1, 1, init={"b": [1.0, 2.0, 3.0]})
    with pytest.raises(InputTypeError, match="`init`"):
        box_jenkins(u, y, 2, 2, 1, 1, init=[1, 2])
    with pytest.raises(InputError, match="unstable"):
        box_jenkins(u, y, 2, 2, 1, 1, init={"b": [1, 0], "f": [1, -2.5, 1.5]})
    with pytest.raises(InputError, match="NaN"):
        box_jenkins(np.full(300, np.nan), y, 2, 2, 1, 1)


def test_oe_is_box_jenkins_without_noise_model(rng):
    """oe(u, y, nb, nf, nk) is box_jenkins(u, y, nb, nf, 0, 0, nk) (MATLAB's oe orders), and recovers an OE plant."""
    u, y, theta = bj_data(3000, rng, f=(1, -0.7), c=(1,), d=(1,))
    fit = oe(u, y, 2, 1, 1)
    ref = box_jenkins(u, y, 2, 1, 0, 0, 1)
    np.testing.assert_array_equal(fit.params, ref.params)
    assert fit.loss == ref.loss and fit.c.tolist() == [1.0] and fit.d.tolist() == [1.0] and fit.converged
    std = np.sqrt(np.diag(fit.cov))
    assert np.all(np.abs(fit.params - theta) < 5 * std)
    fixed = oe(u, y, 2, 1, 1, fixed={"f": [-0.7]}, init=ref)
    assert fixed.f.tolist() == [1.0, -0.7] and fixed.free.tolist() == [True, True, False]
    for arg in ("fixed", "init"):
        with pytest.raises(InputError, match=f"`{arg}` has the keys \\['c'\\].*no noise model"):
            oe(u, y, 2, 1, 1, **{arg: {"c": [0.5]}})


# ------------------------------------------------------------------------------------------------ Case C1, T §5.2.2


@pytest.fixture(scope="module")
def case_c1():
    G = plants.benchmarks.flexible_transmission_nmp()
    st = structures.integral(5)
    M, _ = closed_loop(G, st.controller(RHO0))
    return G, M, st


def _exp(G, nbits, periods, snr=None, seed=0, period=None):
    r = signals.prbs(nbits, periods)
    return plants.open_loop_experiment(plants.LinearPlant(G), r, snr=snr, seed=seed, period=period)


ESTIMATORS = {
    "pem BJ": lambda e, M, st, **k: pem(e, M, st, **k),
    "pem tailor-made": lambda e, M, st, **k: pem(e, M, st, tailor_made=True, **k),
    "inverse": lambda e, M, st, **k: inverse_controller(e, M, st, **k),
    "inverse plant": lambda e, M, st, **k: inverse_controller(e, M, st, L="plant", **k),
}


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_noise_free_c1_recovers_ideal_controller(case_c1, name):
    G, M, st = case_c1
    e = _exp(G, 7, 8)                                       # N = 1016 from zero initial state, as T
    init = RHO0 * (1 + 0.3 * np.random.default_rng(0).standard_normal(6))
    assert np.abs(np.roots(init)).max() < 1                 # minimum phase: K^-1(init) is stable
    res = ESTIMATORS[name](e, M, st, init=init)
    assert isinstance(res, ddmrc.TuningResult)
    assert res.status == "optimal" and res.info["converged"]
    np.testing.assert_allclose(res.rho, RHO0, atol=1e-7)
    assert res.criterion < 1e-20
    np.testing.assert_allclose(res.info["init"], init)
    assert qcoeffs(res.controller)[1].tolist() == [1.0, -1.0]


def test_noise_free_c1_periodic_data(case_c1):
    G, M, st = case_c1
    e = _exp(G, 6, 4, period=63)                            # periodic steady state: cyclic filtering
    for fn in (pem, inverse_controller):
        res = fn(e, M, st, init=RHO0 * 1.2)
        assert res.info["cyclic"] and res.status == "optimal"
        np.testing.assert_allclose(res.rho, RHO0, atol=1e-6)


def test_default_init_is_consistent_cbt(case_c1):
    G, M, st = case_c1
    e = _exp(G, 7, 8, snr=100, seed=1)
    res = pem(e, M, st, tailor_made=True)
    assert res.info["init_method"].startswith("CbT")
    assert np.linalg.norm(res.rho - RHO0) < 0.05
    ls = pem(e, M, st, tailor_made=True, init="ls")
    assert ls.info["init_method"].startswith("least squares")
    # the criterion is non-convex: from the biased (2.23) start the iteration may end in a worse local minimum
    assert ls.criterion >= res.criterion * (1 - 1e-9)


def test_tailor_made_prediction_error_is_222(case_c1):
    """The tailor-made criterion is (1/N) sum eps_p^2 with eps_p = H^-1 (s - K y_c), H = K C/D (T (2.22))."""
    G, M, st = case_c1
    e = _exp(G, 7, 8, snr=10, seed=4)
    res = pem(e, M, st, tailor_made=True, noise=(1, 1))
    C, D = res.info["noise_model"]
    mn, md = qcoeffs(M)
    one = md - np.pad(mn, (0, md.size - mn.size))                                   # 1 - M = (md - mn)/md
    s = lfilter(np.convolve(one, mn), np.convolve(md, md), e.r)
    yc = lfilter(np.convolve(one, one), np.convolve(md, md), e.y)
    kn, kd = qcoeffs(res.controller)
    eps_c = s - lfilter(kn, kd, yc)
    eps_p = lfilter(np.convolve(D, kd), np.convolve(C, kn), eps_c)
    assert np.mean(eps_p ** 2) == pytest.approx(res.criterion, rel=1e-6)
    same = inverse_controller(e, M, st, noise=(1, 1))
    np.testing.assert_allclose(same.rho, res.rho, atol=1e-9)


def test_tailor_made_consistent_ls_biased(case_c1):
    """Case C1 with noise: the tailor-made PEM error shrinks with N; the least squares (2.23) stays biased."""
    G, M, st = case_c1
    err = {}
    for periods in (8, 64):
        tm, ls = [], []
        for seed in range(3):
            e = _exp(G, 7, periods, snr=10, seed=seed)
            tm.append(np.linalg.norm(pem(e, M, st, tailor_made=True, noise=(1, 1)).rho - RHO0))
            ls.append(np.linalg.norm(ddmrc.vrft(e, M, st).rho - RHO0))
        err[periods] = (np.mean(tm), np.mean(ls))
    (tm8, ls8), (tm64, ls64) = err[8], err[64]
    assert tm64 < 0.6 * tm8                                 # ~ 1/sqrt(8) expected
    assert ls64 > 0.7 * ls8 and ls64 > 4 * tm64             # the LS bias does not go away


def test_inverse_nonminimum_phase_init_and_boundary_flag(case_c1):
    G, M, st = case_c1
    e = _exp(G, 7, 8)
    bad = np.array([0.2, -0.3, 0.3, -0.2, 0.2, 0.0])        # two zeros of modulus 1.14: K^-1(bad) unstable
    res = inverse_controller(e, M, st, init=bad)
    assert res.info["init_mirrored"]
    np.testing.assert_allclose(res.info["init_unmirrored"], bad)
    assert np.abs(np.roots(res.info["init"])).max() < 1
    assert res.info["inverse_stable"] and res.status == "optimal"
    np.testing.assert_allclose(res.rho, RHO0, atol=1e-6)
    # from zeros at 2 and 1 the iteration ends on the stability boundary of K^-1: flagged, not "optimal"
    with pytest.warns(RuntimeWarning, match="unit circle"):
        res = inverse_controller(e, M, st, init=[0.1, -0.3, 0.2, 0.0, 0.0, 0.0])
    assert not res.info["inverse_stable"] and res.info["inverse_max_pole"] > 0.9999
    assert res.status.startswith("stopped at the stability boundary")


def test_inverse_nonminimum_phase_outside_structure_raises(case_c1):
    G, M, _ = case_c1
    e = _exp(G, 7, 8)
    st = structures.fixed([1.0], [1.0, -1.0], 1)           # (rho0 + rho1 q^-1)/(1 - q^-1)
    M2 = ddmrc.plants.benchmarks.flexible_reference()
    res = inverse_controller(e, M2, st, init=[1.0, -2.0], noise=(0, 0))   # zero at 2 -> mirrored to 0.5
    assert res.info["init_mirrored"] and res.info["inverse_max_pole"] < 1
    lag = structures.Structure([[1.0, -2.0]], [1.0], 1)     # one parameter: the zero at 2 is fixed
    with pytest.raises(InputError, match="outside the unit circle"):
        inverse_controller(e, M2, lag, init=[1.0], noise=(0, 0))


def test_bad_inputs(case_c1):
    G, M, st = case_c1
    e = _exp(G, 7, 8)
    cl = Experiment(e.r, e.y, u1=np.zeros(e.N))
    for fn in (pem, inverse_controller):
        with pytest.raises(InputError, match="open-loop"):
            fn(cl, M, st)
        for noise in ((-1, 2), (1.5, 2), (1,), "2", (True, 1)):
            with pytest.raises(InputError, match="noise"):
                fn(e, M, st, noise=noise)
        with pytest.raises(InputError, match="zero"):
            fn(e, qtf([0, 0.5], [1, -0.4], 1), st)         # M(1) = 5/6: 1 - M has no zero at 1
        with pytest.raises(InputError, match="too few data"):
            fn(Experiment(e.r[:30], e.y[:30]), M, st)
        with pytest.raises(InputTypeError, match="experiment"):
            fn((e.r, e.y), M, st)
        with pytest.raises(InputTypeError, match="structure"):
            fn(e, M, [1, 2])
        with pytest.raises(InputError, match="`init`"):
            fn(e, M, st, init="bj")
        with pytest.raises(InputError, match="`init`"):
            fn(e, M, st, init=[1.0, 2.0])
        with pytest.raises(InputError, match="cyclic"):
            fn(e, M, st, cyclic=True)
    with pytest.raises(InputError, match="`L`"):
        inverse_controller(e, M, st, L="whiten")
    with pytest.raises(InputTypeError, match="tailor_made"):
        pem(e, M, st, tailor_made="yes")


def test_reported_delta_hat_window_narrowed_for_short_repeated_prbs(case_c1):
    # regression: the default window l2 = 100 > Np = 63 made the windowed spectrum of a repeated PRBS vanish
    G, M, st = case_c1
    e = _exp(G, 6, 16, snr=100, seed=0)
    for res in (pem(e, M, st), inverse_controller(e, M, st)):
        assert res.info["l2"] < 63 and np.isfinite(res.delta_hat)

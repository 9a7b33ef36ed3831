"""Tests of ddmrc.virtual_reference (ddmrc.vrft): Virtual Reference Feedback Tuning, T §3.6.2 and §5.1.2.

What VRFT must do, checked here:

* noise-free data and an ideal controller ``K*`` inside the structure (``M = K* G / (1 + K* G)``):
  least squares and both kinds of instruments recover ``K*`` exactly, from periodic data filtered
  cyclically and from non-periodic data filtered from rest, open and closed loop;
* with noise, the instruments of a repeated experiment give a consistent estimate (T §5.1.2) while
  least squares stays biased;
* the stability constraints (3.16) compose with VRFT and are estimated from both experiments;
* bad input raises errors that name the argument;
* the peer cross-check: on the same data and the same basis, ddmrc.vrft and the independent
  implementation of the original VRFT in the ``pyvrft`` package give the same parameters, without
  and with instruments.
"""

import warnings

import numpy as np
import pytest
from scipy.signal import lfilter

import ddmrc
from ddmrc import Experiment, InputError, InputTypeError, plants, signals, structures, systems
from ddmrc.plants import benchmarks
from ddmrc.virtual_reference import vrft_problem

# an ideal controller inside the integral structure: G = 0.3 q^-1 / (1 - 0.7 q^-1),
# K* = (0.8 - 0.5 q^-1) / (1 - q^-1); the closed loop M = K* G / (1 + K* G) has its poles at
# |z| = sqrt(0.55) and unit static gain, so 1 - M has the zero at 1 that the integrator needs
G1 = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
RHO_STAR = np.array([0.8, -0.5])
K_STAR = structures.integral(1).controller(RHO_STAR)
M1, _ = systems.closed_loop(G1, K_STAR)


def _ideal_data(kind, nbits=7, periods=2, seed=0):
    """Noise-free data of G1: periodic (steady state), non-periodic from rest, or closed loop."""
    pl = plants.LinearPlant(G1)
    if kind == "periodic":
        return plants.open_loop_experiment(pl, signals.prbs(nbits, periods), period=2 ** nbits - 1)
    if kind == "closed-loop periodic":
        Ks = ddmrc.qtf([0.5], [1, -1], 1)               # a stabilising integral controller, not K*
        return plants.closed_loop_experiment(pl, Ks, signals.prbs(nbits, periods), period=2 ** nbits - 1)
    u = np.random.default_rng(seed).standard_normal(400)
    return Experiment(u, systems.lsim(G1, u))            # from rest


# --- noise-free recovery of an ideal controller ---------------------------------------------------

@pytest.mark.parametrize("kind", ["periodic", "non-periodic", "closed-loop periodic"])
@pytest.mark.parametrize("order", [1, 3])
def test_least_squares_recovers_ideal_controller(kind, order):
    exp = _ideal_data(kind)
    res = ddmrc.vrft(exp, M1, structures.integral(order))
    want = np.concatenate([RHO_STAR, np.zeros(order - 1)])  # extra parameters of a larger structure are 0
    assert res.method == "VRFT least squares"
    np.testing.assert_allclose(res.rho, want, atol=1e-8)
    assert res.criterion < 1e-20
    assert res.status == "optimal" and res.active is None


@pytest.mark.parametrize("kind", ["periodic", "non-periodic"])
def test_instruments_recover_ideal_controller(kind):
    exp = _ideal_data(kind)
    K = structures.integral(1)
    rep = ddmrc.vrft(exp, M1, K, instrument_experiment=exp)          # a noise-free repetition
    mod = ddmrc.vrft(exp, M1, K, model=G1)                            # instruments from a perfect model
    assert rep.method == "VRFT IV (repeated experiment)" and mod.method == "VRFT IV (model)"
    np.testing.assert_allclose(rep.rho, RHO_STAR, atol=1e-8)
    np.testing.assert_allclose(mod.rho, RHO_STAR, atol=1e-8)


def test_user_filter_does_not_change_ideal_solution():
    # with K* in the structure the error vanishes at rho*, whatever the filter L
    exp = _ideal_data("periodic")
    L = ddmrc.qtf([1, -0.3], [1, 0.5], 1)
    np.testing.assert_allclose(ddmrc.vrft(exp, M1, structures.integral(1), L=L, L_convention="ddmrc").rho, RHO_STAR,
                               atol=1e-8)


def test_cyclic_and_from_rest_filtering_differ_by_a_transient():
    # periodic data filtered from rest differ from the periodic steady state by a start-up transient
    # whose weight in the criterion falls like 1/n_periods; the cyclic solution does not depend on n_periods
    pl = plants.LinearPlant(benchmarks.flexible_transmission())
    M, K = benchmarks.flexible_reference(), structures.integral(5)
    cyc, diff = [], []
    for n in (4, 20):
        exp = plants.open_loop_experiment(pl, signals.prbs(8, n), period=255)
        c = ddmrc.vrft(exp, M, K).rho
        cyc.append(c)
        diff.append(np.abs(ddmrc.vrft(exp, M, K, cyclic=False).rho - c).max())
    np.testing.assert_allclose(cyc[0], cyc[1], rtol=1e-10, atol=1e-12)
    assert 0 < diff[1] < 0.3 * diff[0] and diff[1] < 3e-3


# --- noise: IV consistent, least squares biased ----------------------------------------------------

def test_iv_is_consistent_and_least_squares_biased_on_a_long_record():
    """With 400 periods (N = 50800) at SNR 1 the IV estimate is within 0.02 of rho*; LS stays ~0.6 away."""
    r = signals.prbs(7, 400)
    pl = plants.LinearPlant(G1)
    e1 = plants.open_loop_experiment(pl, r, period=127, snr=1.0, seed=1)
    e2 = plants.open_loop_experiment(pl, r, period=127, snr=1.0, seed=2)
    K = structures.integral(1)
    err_ls = np.linalg.norm(ddmrc.vrft(e1, M1, K).rho - RHO_STAR)
    err_iv = np.linalg.norm(ddmrc.vrft(e1, M1, K, instrument_experiment=e2).rho - RHO_STAR)
    assert err_ls > 0.4
    assert err_iv < 0.02 and err_iv < 0.05 * err_ls


def test_iv_estimates_average_to_the_noise_free_solution():
    """Averaged over 100 short records (4 periods, SNR 1): IV within 4 standard errors of rho*, LS far off."""
    r = signals.prbs(7, 4)
    pl = plants.LinearPlant(G1)
    K = structures.integral(1)

    def one(ss):
        a, b = ss.spawn(2)
        e1 = plants.open_loop_experiment(pl, r, period=127, snr=1.0, seed=a)
        e2 = plants.open_loop_experiment(pl, r, period=127, snr=1.0, seed=b)
        return ddmrc.vrft(e1, M1, K).rho, ddmrc.vrft(e1, M1, K, instrument_experiment=e2).rho

    ls, iv = (np.array(x) for x in zip(*ddmrc.montecarlo.run(one, 100, seed=0, progress=False)))
    se_iv = iv.std(axis=0, ddof=1) / np.sqrt(len(iv))
    se_ls = ls.std(axis=0, ddof=1) / np.sqrt(len(ls))
    assert np.all(np.abs(iv.mean(axis=0) - RHO_STAR) < 4 * se_iv)
    assert np.all(np.abs(ls.mean(axis=0) - RHO_STAR) > 50 * se_ls)


# --- stability constraints ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ft_pair():
    """T §3.6.2: flexible transmission, PRBS 255 x 4, SNR 10, two experiments with the same input."""
    pl = plants.LinearPlant(benchmarks.flexible_transmission())
    r = signals.prbs(8, 4)
    a, b = np.random.SeedSequence(7).spawn(2)
    return (plants.open_loop_experiment(pl, r, period=255, snr=10, seed=a),
            plants.open_loop_experiment(pl, r, period=255, snr=10, seed=b))


def test_constraint_uses_both_experiments(ft_pair):
    e1, e2 = ft_pair
    M, K = benchmarks.flexible_reference(), structures.integral(5)
    res = ddmrc.vrft(e1, M, K, instrument_experiment=e2)
    both = Experiment(np.concatenate([e1.r, e2.r]), np.concatenate([e1.y, e2.y]), period=255)
    con = ddmrc.stability.stability_constraint(both, K, Ms=M)
    np.testing.assert_allclose(res.Delta_hat, con.values(res.rho), rtol=1e-12, atol=1e-12)
    assert both.n_periods == 8


def test_constrained_vrft_meets_the_constraint(ft_pair):
    e1, e2 = ft_pair
    M, K = benchmarks.flexible_reference(), structures.integral(5)
    unc = ddmrc.vrft(e1, M, K, instrument_experiment=e2)
    dN = round(0.8 * unc.delta_hat, 3)                    # a bound the unconstrained design violates
    con = ddmrc.vrft(e1, M, K, instrument_experiment=e2, delta_N=dN)
    assert con.constraint_active and con.status == "optimal (constraints active)"
    assert con.delta_hat <= dN * (1 + 1e-6)
    assert con.criterion >= unc.criterion
    # an inactive bound returns the unconstrained (IV) solution
    loose = ddmrc.vrft(e1, M, K, instrument_experiment=e2, delta_N=min(0.99, 1.2 * unc.delta_hat))
    if unc.delta_hat * 1.2 < 0.99:
        assert not loose.constraint_active
        np.testing.assert_allclose(loose.rho, unc.rho, rtol=1e-7, atol=1e-10)


# --- bad input ------------------------------------------------------------------------------------

def test_bad_input(ft_pair):
    e1, e2 = ft_pair
    M, K = benchmarks.flexible_reference(), structures.integral(5)
    other = plants.open_loop_experiment(plants.LinearPlant(benchmarks.flexible_transmission()),
                                        -signals.prbs(8, 4), period=255)
    with pytest.raises(InputError, match="same input"):
        ddmrc.vrft(e1, M, K, instrument_experiment=other)
    short = plants.open_loop_experiment(plants.LinearPlant(benchmarks.flexible_transmission()),
                                        signals.prbs(8, 2), period=255)
    with pytest.raises(InputError, match="same length"):
        ddmrc.vrft(e1, M, K, instrument_experiment=short)
    with pytest.raises(InputError, match="not both"):
        ddmrc.vrft(e1, M, K, instrument_experiment=e2, model=benchmarks.flexible_transmission())
    with pytest.raises(InputError, match="declare the same period"):
        ddmrc.vrft(e1, M, K, instrument_experiment=Experiment(e2.r, e2.y))
    with pytest.raises(InputError, match="same scheme"):
        ddmrc.vrft(e1, M, K, instrument_experiment=Experiment(e2.r, e2.y, u1=np.zeros(e2.N), period=255))
    with pytest.raises(InputTypeError, match="instrument_experiment"):
        ddmrc.vrft(e1, M, K, instrument_experiment=(e2.r, e2.y))
    with pytest.raises(InputTypeError, match="experiment"):
        ddmrc.vrft((e1.r, e1.y), M, K)
    with pytest.raises(InputTypeError, match="structure"):
        ddmrc.vrft(e1, M, "integral")
    with pytest.raises(InputError, match="delta_N"):
        ddmrc.vrft(e1, M, K, delta_N=1.0)
    with pytest.raises(InputError, match="cyclic=True"):
        ddmrc.vrft(Experiment(e1.r, e1.y), M, K, cyclic=True)
    with pytest.raises(InputError, match="not stable"):
        ddmrc.vrft(e1, ddmrc.qtf([0, 1], [1, -1.2], 1), K)
    with pytest.raises(InputError, match="integrator"):
        ddmrc.vrft(e1, ddmrc.qtf([0, 0.5], [1], 1), K)      # 1 - M has no zero at 1


# --- peer cross-check: pyvrft ---------------------------------------------------------------------

def _dlti(num, den):
    """scipy dlti of the q^-1 coefficients num/den (padded to one length, they are z coefficients)."""
    from scipy import signal
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    n = max(num.size, den.size)
    return signal.dlti(np.pad(num, (0, n - num.size)), np.pad(den, (0, n - den.size)), dt=1)


@pytest.fixture(scope="module")
def ft_rest():
    """T §3.6.2's setting as non-periodic data from rest: PRBS 255 x 4 into the flexible transmission,
    two noise realisations at SNR 10.  The first 3 samples of y are 0 (the plant's delay) also with noise:
    see :func:`test_pyvrft_cross_check`."""
    G = benchmarks.flexible_transmission()
    r = signals.prbs(8, 4)
    y0 = systems.lsim(G, r)
    rng = np.random.default_rng(1)
    s = np.sqrt(np.var(y0) / 10)
    y1, y2 = (y0 + s * rng.standard_normal(r.size) for _ in range(2))
    for y in (y1, y2):
        y[:3] = 0.0
    return r, y0, y1, y2


@pytest.mark.parametrize("case", ["noise-free LS", "noisy LS", "IV"])
@pytest.mark.parametrize("filt", ["L = 1 - M", "pyvrft L = 1"])
def test_pyvrft_cross_check(ft_rest, case, filt):
    """ddmrc.vrft and pyvrft (Eckhard and Boeira's VRFT) give the same parameters on the same data.

    pyvrft implements Campi's VRFT literally: the virtual reference ``r_v = M^-1 y`` by stable inversion of
    a state-space realisation of ``M`` (from zero state); since ``M = q^-d M0`` (``d = 3`` here, ``M0``
    biproper) the inversion advances ``y`` by ``d`` samples, ``r_v(t) = M0^-1 y(t + d)``, and the record
    shrinks to ``N - d`` samples; the virtual error ``e_v = r_v - y``; the regressors ``L_p beta_i e_v`` and
    the target ``L_p u``, each filtered from rest with ``scipy.signal.dlsim``; the basis is a list of
    transfer functions (scipy ``dlti`` in z, here the integral basis ``q^-i / (1 - q^-1)``, integrator
    included); the estimate solves ``Z^T Phi p = Z^T L_p u`` with ``Z`` built like ``Phi`` from a second
    output record ``y_iv`` (``y_iv = y`` gives least squares), i.e. IV from a repeated experiment with the
    same input, as ddmrc.

    ddmrc.vrft minimises ``sum_t (L_d [M u - K(rho)(1 - M) y](t))^2`` without inverting ``M``.  Since
    ``L_d M [u - K (M^-1 - 1) y] = L_d [M u - K (1 - M) y]``, the two errors are one and the same signal
    when ``L_p = L_d M0``, shifted by ``d`` samples: ``eps_p(t - d) = eps_d(t)``.  With ``cyclic=False``
    ddmrc filters from rest like pyvrft, and the sums coincide term by term provided nothing is lost by
    pyvrft's truncation: ``y(0..d-1)`` must be 0, which holds for data from rest through a plant with at
    least ``d`` samples of delay (so the noisy records here are 0 there too), and then also
    ``eps_d(0..d-1) = 0``.  The integrators of the basis, which ddmrc cancels exactly against the zero
    of ``1 - M`` at 1, are filtered as they are by pyvrft; from rest both are the same filter.

    Two alignments are checked: ddmrc's default ``L_d = 1 - M`` against ``L_p = (1 - M) M0``, and
    pyvrft's plain ``L_p = 1`` against ``L_d = M0^-1`` (an FIR filter here).
    """
    vrft = pytest.importorskip("vrft", reason="pyvrft is a test-only dependency (environment.txt)")
    r, y0, y1, y2 = ft_rest
    y, yiv = {"noise-free LS": (y0, y0), "noisy LS": (y1, y1), "IV": (y1, y2)}[case]
    M, K = benchmarks.flexible_reference(), structures.integral(5)
    mn, md = systems.qcoeffs(M)
    d = int(np.flatnonzero(mn)[0])
    m0 = mn[d:]                                          # M0 = q^d M = m0 / md
    assert d == 3
    if filt == "L = 1 - M":
        onum, oden = systems.one_minus(mn, md)
        Lp, Ld = (np.convolve(onum, m0), np.convolve(oden, md)), None
    else:
        assert m0.size == 1                              # M0^-1 = md / m0 is FIR
        Lp, Ld = ([1.0], [1.0]), ddmrc.qtf(md / m0[0], [1.0], 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                  # scipy's BadCoefficients for leading zeros
        basis = [[_dlti(K.nums[i], K.full_den())] for i in range(K.n_params)]   # one output per parameter
        p = vrft.design(r.reshape(-1, 1), y.reshape(-1, 1), yiv.reshape(-1, 1), _dlti(mn, md), [[basis]],
                        _dlti(*Lp))
    p = np.asarray(p, dtype=float).ravel()
    e = Experiment(r, y)
    e2 = None if yiv is y else Experiment(r, yiv)
    ours = ddmrc.vrft(e, M, K, L=Ld, L_convention="ddmrc", instrument_experiment=e2, cyclic=False).rho
    assert p.size == K.n_params
    np.testing.assert_allclose(ours, p, rtol=1e-9, atol=1e-11)


# --- the prefilter's two conventions (issue 15) ----------------------------------------------------

def _rest_data(G, N=300, noise=0.05, seed=0, zero_first=0):
    """White input from rest through ``G``, output noise; the first ``zero_first`` samples of y set to 0."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(N)
    y = systems.lsim(G, u) + noise * rng.standard_normal(N)
    y[:zero_first] = 0.0
    return u, y


# M = q^-2 (0.3 + 0.1 q^-1)/(1 - 0.9 q^-1 + 0.3 q^-2): relative degree 2, a zero at -1/3 (minimum phase), M(1) = 1
M_D2 = ddmrc.qtf([0, 0, 0.3, 0.1], [1, -0.9, 0.3], 1)
G_D2 = ddmrc.qtf([0, 0, 0.4, 0.2], [1, -0.7], 1)                # two samples of delay
BASIS_D2 = [ddmrc.qtf([1], [1, -1], 1), ddmrc.qtf([0, 1], [1, -1], 1), ddmrc.qtf([0, 1], [1, 0.5], 1)]
L_C = ddmrc.qtf([0.25], [1, -0.75], 1)                           # pyvrft's SISO example filter (in z: 0.25/(z - 0.75))


def _campi_literal(u, y, M, L, basis, prefilter_first):
    """Campi et al.'s VRFT written out: virtual reference r(t) = M^-1 y(t) for t = 0..N-1-d, e = r - y, regressors
    L beta_i e (or beta_i e of the prefiltered data), target L u; least squares.  Independent of ddmrc.vrft."""
    from helpers import lfilter_tf
    mn, md = systems.qcoeffs(M)
    d = int(np.flatnonzero(mn)[0])
    m0 = mn[d:]
    N = u.size
    if prefilter_first:                                  # PythonVRFT: filter the data, then invert M
        u, y = lfilter_tf(L, u), lfilter_tf(L, y)
    r = lfilter(md, m0, y)[d:]                           # m0(q^-1) r(t) = md(q^-1) y(t + d)
    e = r - y[:N - d]
    if prefilter_first:
        phi = np.array([lfilter_tf(b, e) for b in basis]).T
        target = u[:N - d]
    else:                                                # pyvrft: invert M, then filter
        phi = np.array([lfilter_tf(L, lfilter_tf(b, e)) for b in basis]).T
        target = lfilter_tf(L, u)[:N - d]
    rho = np.linalg.lstsq(phi, target, rcond=None)[0]
    res = target - phi @ rho
    return rho, res @ res / res.size


@pytest.mark.parametrize("edges, first", [("virtual-reference", False), ("prefiltered-virtual-reference", True)])
def test_campi_convention_is_campis_criterion(edges, first):
    """L_convention='campi' with the peers' edges is Campi's VRFT written out, parameters and mean loss, also on
    noisy data whose first samples are not zero (where the edge handling matters)."""
    u, y = _rest_data(G_D2, noise=0.1)
    assert abs(y[0]) > 1e-3 and abs(y[1]) > 1e-3
    want, loss = _campi_literal(u, y, M_D2, L_C, BASIS_D2, first)
    K = structures.from_basis(BASIS_D2)
    res = ddmrc.vrft(Experiment(u, y), M_D2, K, L=L_C, L_convention="campi", edges=edges)
    np.testing.assert_allclose(res.rho, want, rtol=1e-9, atol=1e-11)
    assert res.info["n_samples"] == u.size - 2
    np.testing.assert_allclose(res.info["loss"], loss, rtol=1e-9)
    # the default edges (rest before t = 0, all N samples) give another answer on these data
    rest = ddmrc.vrft(Experiment(u, y), M_D2, K, L=L_C, L_convention="campi").rho
    assert np.abs(rest - want).max() > 1e-4


def test_edges_agree_when_the_first_samples_are_zero():
    """With y(0..d-1) = 0 (data from rest through a plant with d samples of delay) the three edge handlings give the
    same parameters (the peers drop only samples that are zero)."""
    u, y = _rest_data(G_D2, noise=0.1, zero_first=2)
    K = structures.from_basis(BASIS_D2)
    out = {e: ddmrc.vrft(Experiment(u, y), M_D2, K, L=L_C, L_convention="campi", edges=e)
           for e in ("rest", "virtual-reference", "prefiltered-virtual-reference")}
    for e in out:
        np.testing.assert_allclose(out[e].rho, out["rest"].rho, rtol=1e-9, atol=1e-11)
    # the sums of squares agree; the means differ by the number of samples used (PythonVRFT reports the mean)
    assert out["rest"].info["n_samples"] == 300 and out["virtual-reference"].info["n_samples"] == 298
    np.testing.assert_allclose(out["rest"].criterion, out["virtual-reference"].criterion, rtol=1e-9)
    np.testing.assert_allclose(out["rest"].info["loss"] * 300, out["virtual-reference"].info["loss"] * 298, rtol=1e-9)


def test_campi_L_is_ddmrc_L_times_M():
    """L_convention='campi' with L_c gives ddmrc's convention with L = L_c / M0 (M0 = q^d M), and the peers' usual
    L_c = M(1 - M) is the default of L_convention='campi'."""
    u, y = _rest_data(G_D2)
    e = Experiment(u, y)
    K = structures.from_basis(BASIS_D2)
    campi = ddmrc.vrft(e, M_D2, K, L=L_C, L_convention="campi")
    mn, md = systems.qcoeffs(M_D2)
    ln, ld = systems.qcoeffs(L_C)
    L_d = ddmrc.qtf(np.convolve(ln, md), np.convolve(ld, mn[2:]), 1)       # L_c / M0
    np.testing.assert_allclose(campi.rho, ddmrc.vrft(e, M_D2, K, L=L_d, L_convention="ddmrc").rho, rtol=1e-10)
    default = ddmrc.vrft(e, M_D2, K, L_convention="campi")
    np.testing.assert_allclose(default.rho, ddmrc.vrft(e, M_D2, K, L=M_D2 * (1 - M_D2), L_convention="campi").rho,
                               rtol=1e-10)
    assert default.info["L_convention"] == "campi"


@pytest.mark.parametrize("make", [lambda M: M * (1 - M), lambda M: M, lambda M: 3.0 * M * (1 - M)],
                         ids=["M(1-M)", "M", "3 M(1-M)"])
def test_a_peers_prefilter_needs_the_convention(make):
    exp = _ideal_data("non-periodic")
    K = structures.integral(1)
    with pytest.raises(InputError, match=r"`L` is proportional to .*L_convention='campi'"):
        ddmrc.vrft(exp, M1, K, L=make(M1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")                   # explicit: no warning either
        ddmrc.vrft(exp, M1, K, L=make(M1), L_convention="ddmrc")
        ddmrc.vrft(exp, M1, K, L=make(M1), L_convention="campi")
        ddmrc.vrft(exp, M1, K)                           # the default L needs no convention


def test_other_filter_without_convention_warns():
    exp = _ideal_data("non-periodic")
    with pytest.warns(UserWarning, match="L_convention='campi'"):
        ddmrc.vrft(exp, M1, structures.integral(1), L=L_C)


def test_bad_filters_are_refused():
    exp = _ideal_data("non-periodic")
    K = structures.integral(1)
    for L in (ddmrc.qtf([1], [1, -1.1], 1), ddmrc.qtf([1], [1, -1], 1)):       # unstable, and an integrator
        for conv in ("ddmrc", "campi"):
            with pytest.raises(InputError, match=r"`L` is not stable .*inside the unit circle"):
                ddmrc.vrft(exp, M1, K, L=L, L_convention=conv)
    with pytest.raises(InputError, match="`L` is zero"):
        ddmrc.vrft(exp, M1, K, L=ddmrc.qtf([0], [1], 1), L_convention="ddmrc")
    with pytest.raises(InputError, match="L_convention"):
        ddmrc.vrft(exp, M1, K, L_convention="russo")
    with pytest.raises(InputError, match="edges"):
        ddmrc.vrft(exp, M1, K, edges="peers")
    # a non-minimum-phase M: the peers' conventions need M^-1
    Mn = ddmrc.qtf([0, -0.3, 0.6], [1, -0.7], 1)        # zero at 2, M(1) = 1
    with pytest.raises(InputError, match="zeros on or outside the unit circle"):
        ddmrc.vrft(exp, Mn, K, L=L_C, L_convention="campi")
    with pytest.raises(InputError, match="zeros on or outside the unit circle"):
        ddmrc.vrft(exp, Mn, K, edges="virtual-reference")
    ddmrc.vrft(exp, Mn, K, L_convention="campi")        # L = M(1 - M) contains M's zeros: L/M is stable


# --- initial conditions, cyclic filtering and the edges ----------------------------------------------

def test_initial_conditions_continue_a_record():
    """A record cut out of a longer one from rest: with the samples before the cut as y0/u0 the criterion is the
    full record's over the samples after the cut (noise-free: exactly K*); without them the cut starts a transient."""
    u = np.random.default_rng(4).standard_normal(500)
    y = systems.lsim(G1, u)
    k = 120
    cut = Experiment(u[k:], y[k:])
    K = structures.integral(1)
    assert np.abs(ddmrc.vrft(cut, M1, K).rho - RHO_STAR).max() > 1e-3
    np.testing.assert_allclose(ddmrc.vrft(cut, M1, K, y0=y[:k], u0=u[:k]).rho, RHO_STAR, atol=1e-9)
    # noisy: the least squares over the rows t >= k of the full record's regression
    yn = y + 0.1 * np.random.default_rng(5).standard_normal(500)
    prob, _ = vrft_problem(Experiment(u, yn), M1, K)
    want = np.linalg.lstsq(prob.A[k:], prob.b[k:], rcond=None)[0]
    res = ddmrc.vrft(Experiment(u[k:], yn[k:]), M1, K, y0=yn[:k], u0=u[:k])
    np.testing.assert_allclose(res.rho, want, rtol=1e-10)
    assert res.info["n_samples"] == 500 - k
    # a shorter u0 is padded with zeros in front (rest before it)
    np.testing.assert_allclose(ddmrc.vrft(cut, M1, K, y0=y[:k], u0=np.r_[u[:k]][-k:]).rho,
                               ddmrc.vrft(cut, M1, K, y0=y[:k], u0=u[:k]).rho)
    for bad in ([[1.0, 2.0]], [np.nan]):
        with pytest.raises(InputError, match="`y0`"):
            ddmrc.vrft(cut, M1, K, y0=bad)


def test_edges_and_initial_conditions_filter_from_rest():
    exp = _ideal_data("periodic")
    K = structures.integral(1)
    for kw in ({"edges": "virtual-reference"}, {"edges": "prefiltered-virtual-reference"}, {"y0": [0.1]}):
        with pytest.raises(InputError, match="cyclic=True"):
            ddmrc.vrft(exp, M1, K, cyclic=True, **kw)
        np.testing.assert_allclose(ddmrc.vrft(exp, M1, K, **kw).rho, ddmrc.vrft(exp, M1, K, cyclic=False, **kw).rho)


# --- instruments: sampling time, one record split in two ------------------------------------------

def test_instrument_experiment_with_another_Ts_is_refused():
    exp = _ideal_data("non-periodic")
    other = Experiment(exp.r, exp.y, Ts=0.5)
    with pytest.raises(InputError, match=r"`instrument_experiment` has Ts=0.5 but `experiment` has Ts=1.0"):
        ddmrc.vrft(exp, M1, structures.integral(1), instrument_experiment=other)


def test_split_record_for_instruments():
    """instrument_experiment='split' is the manual split of a record whose halves carry the same input."""
    pl = plants.LinearPlant(G1)
    K = structures.integral(1)
    e = plants.open_loop_experiment(pl, signals.prbs(7, 4), period=127, snr=5, seed=3)
    h = e.N // 2
    e1, e2 = (Experiment(e.r[s], e.y[s], period=127) for s in (slice(0, h), slice(h, None)))
    got = ddmrc.vrft(e, M1, K, instrument_experiment="split")
    want = ddmrc.vrft(e1, M1, K, instrument_experiment=e2)
    assert got.method == "VRFT IV (repeated experiment)"
    np.testing.assert_allclose(got.rho, want.rho, rtol=1e-12)
    np.testing.assert_allclose(got.delta_hat, want.delta_hat, rtol=1e-12)
    # the same record, not declared periodic: halves filtered from rest
    ep = Experiment(e.r, e.y)
    np.testing.assert_allclose(ddmrc.vrft(ep, M1, K, instrument_experiment="split").rho,
                               ddmrc.vrft(Experiment(e.r[:h], e.y[:h]), M1, K,
                                          instrument_experiment=Experiment(e.r[h:], e.y[h:])).rho, rtol=1e-12)
    with pytest.raises(InputError, match="even number of periods"):
        ddmrc.vrft(Experiment(e.r[:3 * 127], e.y[:3 * 127], period=127), M1, K, instrument_experiment="split")
    with pytest.raises(InputError, match=r"different inputs.*T §5.1.2"):
        ddmrc.vrft(_ideal_data("non-periodic"), M1, K, instrument_experiment="split")
    with pytest.raises(InputError, match="'split'"):
        ddmrc.vrft(e, M1, K, instrument_experiment="halves")


# --- the criterion: sum, and PythonVRFT's mean ------------------------------------------------------

def test_criterion_is_a_sum_and_loss_the_mean():
    u, y = _rest_data(G1, noise=0.2)
    res = ddmrc.vrft(Experiment(u, y), M1, structures.integral(1))
    assert res.info["n_samples"] == u.size
    np.testing.assert_allclose(res.info["loss"] * u.size, res.criterion, rtol=1e-12)
    prob = res.info["problem"]
    r = prob.A @ res.rho - prob.b
    np.testing.assert_allclose(res.criterion, r @ r, rtol=1e-12)


# --- bases with poles on the unit circle ------------------------------------------------------------

def test_basis_with_pole_at_minus_one():
    """z/(z + 1) (PythonVRFT's test basis): filtered from rest; periodic steady state on a grid through w = pi is
    refused with the fix."""
    K = structures.from_basis([ddmrc.qtf([1], [1], 1), ddmrc.qtf([0, 1], [1], 1), ddmrc.qtf([1], [1, 1], 1)])
    exp = _ideal_data("periodic", periods=2)             # N = 254: the DFT grid holds w = pi
    with pytest.raises(InputError, match=r"unit circle .*cyclic=False"):
        ddmrc.vrft(exp, M1, K)
    res = ddmrc.vrft(exp, M1, K, cyclic=False)
    assert np.all(np.isfinite(res.rho)) and res.delta_hat is not None


def test_delta_hat_unavailable_is_reported():
    """A basis pole at the angle of a constraint line: delta_hat None with a warning (unconstrained), an error when
    the constraint is asked for."""
    K = structures.from_basis([ddmrc.qtf([1], [1], 1), ddmrc.qtf([0, 1], [1, 1, 1], 1)])   # poles e^{+-2 pi j/3}
    pl = plants.LinearPlant(G1)
    exp = plants.open_loop_experiment(pl, signals.prbs(6, 2), period=63)                  # line 21 is 2 pi/3
    with pytest.raises(InputError, match="unit circle"):
        ddmrc.vrft(exp, M1, K)
    with pytest.warns(UserWarning, match="delta_hat"):
        res = ddmrc.vrft(exp, M1, K, cyclic=False)
    assert res.delta_hat is None and res.active is None and "unit circle" in res.info["delta_hat_error"]
    assert np.all(np.isfinite(res.rho)) and res.controller is not None
    with pytest.raises(InputError, match="unit circle"):
        ddmrc.vrft(exp, M1, K, cyclic=False, delta_N=0.9)

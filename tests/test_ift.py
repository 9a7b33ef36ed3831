"""Tests of ddmrc.iterative: Iterative Feedback Tuning (B = Bindi 2003), the iterative peer of T's one-shot methods."""

import control
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.signal import lfilter

import ddmrc
from ddmrc import evaluation, plants, signals, structures, systems
from ddmrc import iterative as I
from ddmrc.plants import benchmarks as bm
from ddmrc.systems import qcoeffs, qtf

G2 = qtf([0, 0.2, 0.1], [1, -1.2, 0.5], 1)          # a stable second-order plant
M1 = qtf([0, 0.3], [1, -0.7], 1)
R_SQ = np.r_[np.ones(50), -np.ones(50)]


class Stepped:
    """A linear plant seen only through the plant protocol (forces the sample-by-sample path)."""

    def __init__(self, lp):
        self.lp, self.Ts = lp, lp.Ts

    def reset(self, seed=None):
        return self.lp.reset(seed)

    def step(self, u):
        return self.lp.step(u)


def fd_gradient(f, rho, h=1e-6):
    g = np.zeros(rho.size)
    for j in range(rho.size):
        e = np.zeros(rho.size)
        e[j] = h * max(1.0, abs(rho[j]))
        g[j] = (f(rho + e) - f(rho - e)) / (2 * e[j])
    return g


# --- the gradient estimate is the exact gradient on a noise-free linear plant ------------------------
@pytest.mark.parametrize("lam, weights, scale", [(0.0, None, "mean"), (0.1, np.linspace(0.5, 2, 100), "sum"),
                                                 (0.05, I.mask(R_SQ, 10), "half-mean")])
def test_gradient_1dof_equals_finite_differences(lam, weights, scale):
    plant = plants.LinearPlant(G2)
    K = structures.integral(2)
    rho = np.array([0.3, -0.1, 0.05])
    kw = dict(r=R_SQ, M=M1, lam=lam, weights=weights, scale=scale)
    J, g, R, n = I.gradient_estimate(plant, K, rho, **kw)
    fd = fd_gradient(lambda p: I.criterion(plant, K, p, **kw), rho)
    assert n == 2
    assert np.allclose(g, fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())
    assert J == pytest.approx(I.criterion(plant, K, rho, **kw), rel=1e-12)


def _twodof_cases():
    # B §2.1.1 form (strictly proper C_r: 1/C_r is an advance), a shared free denominator (B §2.1.2 form),
    # and separate denominators
    yield (I.Rational([[0, 1], [0, 0], [0, 0]], den0=[1, 0.5]), I.Rational([[0, 0], [1, 0], [0, 1]], den0=[1, 0.5]),
           [0.3, 0.5, -0.2])
    yield (I.Rational([[1, 0], [0, 0], [0, 0]], den=[[0, 0], [0, 0], [0, 1]], den0=[1, 0]),
           I.Rational([[0, 0], [1, 0], [0, 0]], den=[[0, 0], [0, 0], [0, 1]], den0=[1, 0]), [0.3, 0.4, -0.3])
    yield (I.Rational([[1, 0], [0, 0], [0, 0]], den=[[0, 0], [0, 0], [0, 1]], den0=[1, 0]),
           I.Rational([[0, 0], [1, -0.5], [0, 0]], den0=[1, -1]), [0.3, 0.4, -0.3])


@pytest.mark.parametrize("Cr, Cy, rho", list(_twodof_cases()))
def test_gradient_2dof_equals_finite_differences(Cr, Cy, rho):
    plant = plants.LinearPlant(G2)
    rho = np.asarray(rho, float)
    kw = dict(r=R_SQ, yd=np.ones(100), Cy=Cy)
    J, g, R, n = I.gradient_estimate(plant, Cr, rho, **kw)
    fd = fd_gradient(lambda p: I.criterion(plant, Cr, p, **kw), rho)
    assert n == 3
    assert np.allclose(g, fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


def test_gradient_nonlinear_parameterisation():
    # B §2.3: PD k_p (1 + T_d s)/(1 + T_d s/10), Tustin, rho = (k_p, T_d)
    Ts = 0.05
    c = 2 / Ts
    C = I.RationalMap(lambda p: (p[0] * np.array([1 + p[1] * c, 1 - p[1] * c]),
                                 np.array([1 + p[1] / 10 * c, 1 - p[1] / 10 * c])), 2, Ts=Ts)
    G = qtf(*qcoeffs(control.sample_system(control.tf([100], [1, 16, 115, 100, 0]), Ts, "zoh")), Ts)
    plant = plants.LinearPlant(G)
    rho = np.array([2.0, 2.0])
    kw = dict(r=np.ones(200), M=qtf(*qcoeffs(control.sample_system(control.tf([4], [1, 4]), Ts, "zoh")), Ts))
    _, g, _, _ = I.gradient_estimate(plant, C, rho, **kw)
    fd = fd_gradient(lambda p: I.criterion(plant, C, p, **kw), rho)
    assert np.allclose(g, fd, rtol=1e-5)


def test_tustin_is_the_tustin_transform():
    Ts = 0.01
    C = I.Rational.tustin(np.eye(3), den0=[0.02, 1, 0], Ts=Ts)          # (rho1 s^2 + rho2 s + rho3)/(tau s^2 + s)
    rho = np.array([0.3, 1.2, 0.4])
    ref = control.sample_system(control.tf(rho, [0.02, 1, 0]), Ts, "tustin")
    w = np.linspace(0.01, 3, 50)
    assert np.allclose(C.freqresp(rho, w), systems.freqresp(ref, w), rtol=1e-9)


# --- convergence to the known-plant optima ------------------------------------------------------------
def test_gauss_newton_converges_to_known_plant_optimum():
    plant = plants.LinearPlant(G2)
    K = structures.integral(2)
    res = I.ift(plant, K, [0.3, -0.1, 0.05], r=R_SQ, M=M1, iterations=10, step=1.0)
    rho_opt, J_opt = I.known_plant_optimum(plant, K, [0.3, -0.1, 0.05], r=R_SQ, M=M1)
    assert res.status == "completed" and res.experiments == 21
    assert np.allclose(res.rho, rho_opt, rtol=1e-6)
    assert res.J[-1] == pytest.approx(J_opt, rel=1e-8)


def test_ift_approaches_model_reference_optimum_on_flexible_transmission():
    # noise-free, a PRBS reference of 1020 samples from rest: the IFT criterion ~ J_mr (T (2.1))
    G, M, K = bm.flexible_transmission(), bm.flexible_reference(0.606), structures.integral(5)
    r = signals.prbs(8, periods=4)
    res = I.ift(plants.LinearPlant(G), K, [0.02, 0, 0, 0, 0, 0], r=r, M=M, iterations=5)
    rho_mr, J_mr = I.model_reference_optimum(G, M, K, res.rho)
    assert J_mr == pytest.approx(evaluation.criterion_Jmr(G, M, K.controller(rho_mr)), rel=1e-9)
    assert evaluation.criterion_Jmr(G, M, res.controller) == pytest.approx(J_mr, rel=0.02)


def test_model_reference_optimum_reports_a_destabilising_minimiser():
    # B §5.5 robot joint with a PID: the unconstrained J_mr minimiser has a negative integral gain
    Ts, tau = 0.01, 0.01
    s = control.tf("s")
    disc = lambda sys: qtf(*qcoeffs(control.sample_system(sys, Ts, "zoh")), Ts)  # noqa: E731
    G = disc((1 / s) * (7 / (s + 1)) * (s ** 2 + 12 * s + 225) / (s ** 2 + 15.3 * s + 289))
    M = disc(2.2 / (s ** 2 + 3 * s + 2.2))
    C = I.Rational.tustin(np.eye(3), den0=[tau, 1, 0], Ts=Ts)
    rho, J = I.model_reference_optimum(G, M, C, [0.041, 0.083, 0.0103])
    assert rho[2] < 0 and J == np.inf and not systems.is_stabilizing(G, C.controller(rho))


# --- experiments, seeds, noise -----------------------------------------------------------------------
def test_protocol_path_equals_linear_fast_path():
    lp = plants.LinearPlant(G2)
    K = structures.integral(2)
    kw = dict(r=R_SQ, M=M1, iterations=4, nominal=False)
    a = I.ift(lp, K, [0.3, -0.1, 0.05], **kw)
    b = I.ift(Stepped(lp), K, [0.3, -0.1, 0.05], **kw)
    assert np.allclose(a.J, b.J, rtol=1e-9) and np.allclose(a.rho, b.rho, rtol=1e-9)
    assert a.experiments == b.experiments == 9


def test_experiment_counts_and_reproducible_seeds():
    plant = plants.LinearPlant(G2, noise_std=0.05)
    K = structures.integral(2)
    kw = dict(r=R_SQ, M=M1, iterations=3, step=0.5, seed=7)
    a, b = I.ift(plant, K, [0.3, -0.1, 0.05], **kw), I.ift(plant, K, [0.3, -0.1, 0.05], **kw)
    assert np.array_equal(a.rho, b.rho) and a.experiments == 7
    assert [h.experiments for h in a.history] == [0, 2, 4, 6]
    c = I.ift(plant, K, [0.3, -0.1, 0.05], hessian="unbiased", **kw)
    assert c.experiments == 10
    Cr = I.Rational.from_structure(K)
    d = I.ift2(plant, Cr, Cr, [0.3, -0.1, 0.05], **kw)
    e = I.ift2(plant, Cr, Cr, [0.3, -0.1, 0.05], reuse_normal=True, **kw)
    assert d.experiments == 10 and e.experiments == 7
    assert np.all(np.isfinite(a.J_nominal)) and not np.allclose(a.J, a.J_nominal)


def test_gradient_and_hessian_estimates_are_unbiased():
    # B §2.1: the noise of the gradient experiment is independent of ytilde, so E[grad] is the gradient of
    # E[J]; the cross product of two independent gradient experiments removes the noise bias of (8)
    sigma = 0.1
    plant = plants.LinearPlant(G2, noise_std=sigma)
    K = structures.integral(1)
    rho = np.array([0.4, -0.2])
    r = np.tile(np.r_[np.ones(25), -np.ones(25)], 2)
    N = r.size
    kw = dict(r=r, M=M1)
    J0, g0, R0, _ = I.gradient_estimate(plants.LinearPlant(G2), K, rho, **kw)
    imp = np.r_[1.0, np.zeros(N - 1)]

    def impulse(sys):
        return lfilter(*qcoeffs(sys), imp)

    def noise_term(p):                       # sigma^2 mean_t E[(S v)_t^2], white v from rest
        return sigma ** 2 * np.mean(np.cumsum(impulse(systems.closed_loop(G2, K.controller(p))[1]) ** 2))
    g_expected = g0 + fd_gradient(noise_term, rho)
    S = systems.closed_loop(G2, K.controller(rho))[1]
    a = [impulse(K.basis(j) * G2 * S * S) for j in range(2)]          # d(S v)/d rho_j = -beta_j G S^2 v
    R_expected = R0 + 2 / N * sigma ** 2 * np.array([[np.sum(np.cumsum(a[i] * a[j])) for j in range(2)]
                                                     for i in range(2)])
    n = 300
    gs, Rb, Ru = [], [], []
    for i in range(n):
        _, g, R, _ = I.gradient_estimate(plant, K, rho, seed=i, **kw)
        gs.append(g)
        Rb.append(R)
        Ru.append(I.gradient_estimate(plant, K, rho, seed=i, hessian="unbiased", **kw)[2])
    gs, Rb, Ru = np.array(gs), np.array(Rb), np.array(Ru)
    assert np.all(np.abs(gs.mean(0) - g_expected) < 4 * gs.std(0) / np.sqrt(n))
    assert np.all(np.abs(Ru.mean(0) - R_expected) < 4 * Ru.std(0) / np.sqrt(n))
    assert np.all(np.diag(Rb.mean(0)) > np.diag(R_expected) + 4 * np.diag(Rb.std(0)) / np.sqrt(n))


# --- directions, step halving, masks -----------------------------------------------------------------
@pytest.mark.parametrize("direction, step, init, factor", [("gradient", 0.2, "identity", 0.7),
                                                         ("bfgs", 1.0, "identity", 0.1),
                                                         ("bfgs", 1.0, "gauss-newton", 0.02)])
def test_other_directions_decrease_J(direction, step, init, factor):
    plant = plants.LinearPlant(G2)
    res = I.ift(plant, structures.integral(2), [0.3, -0.1, 0.05], r=R_SQ, M=M1, iterations=8, step=step,
                direction=direction, bfgs_init=init)
    assert res.status == "completed" and res.J[-1] < factor * res.J[0]


def test_destabilising_steps_are_halved_and_counted():
    G, M, K = bm.flexible_transmission(), bm.flexible_reference(0.606), structures.integral(5)
    r = signals.prbs(7, periods=2)
    res = I.ift(plants.LinearPlant(G), K, [0.02, 0, 0, 0, 0, 0], r=r, M=M, iterations=3, step=4.0)
    assert res.halvings > 0
    assert all(systems.is_stabilizing(G, K.controller(h.rho)) for h in res.history)
    assert res.experiments == 1 + 2 * (len(res.history) - 1) + res.aborted
    assert res.aborted <= res.halvings
    assert all(h.step == pytest.approx(4.0 / 2 ** h.halvings) for h in res.history[1:])
    # a P controller on G2 (stable for k < 5): the full step of iteration 1 destabilises, is run, aborted, halved
    res = I.ift(plants.LinearPlant(G2), structures.fir(0), [0.5], r=np.ones(60), yd=np.r_[0, np.ones(59)],
                iterations=4, step=4.0)
    assert res.aborted == res.halvings == 1 and res.experiments == 10
    assert all(systems.is_stabilizing(G2, qtf([h.rho[0]], [1], 1)) for h in res.history)


def test_nonlinear_plant_and_divergence():
    t = np.arange(250)
    r = np.where(t < 125, 1.0, -1.0)
    Td = qtf([0, 0.05], [1, -0.95], 1)
    K = structures.integral(3)
    J0 = I.criterion(I.Bindi3(), K, [0.02, 0, 0, 0], r=r, M=Td, scale="sum", noise=True)
    assert J0 == pytest.approx(56.0030, abs=1e-4)                   # B's J_0
    res = I.ift(I.Bindi3(), K, [0.02, 0, 0, 0], r=r, M=Td, iterations=5, step=0.5, scale="sum")
    assert res.J[-1] < 0.3 * res.J[0] and res.halvings > 0          # the first full step is rejected
    assert np.isnan(res.J_nominal).all()
    with pytest.raises(ddmrc.InputError, match="does not stabilise"):
        I.ift(I.Bindi3(), K, [-0.5, 0, 0, 0], r=r, M=Td, iterations=1)


def test_masks():
    assert I.mask([0, 1, 1, 1, 1], 2).tolist() == [1, 0, 0, 1, 1]
    assert I.mask([1, 1, 0, 0], 1).tolist() == [0, 1, 0, 1]
    dm = I.decreasing_mask(np.ones(6), 4, 2)
    assert dm(0).tolist() == [0, 0, 0, 0, 1, 1] and dm(1).tolist() == [0, 0, 1, 1, 1, 1] and dm(5).sum() == 6
    # a mask changes the optimum: the masked criterion is lower after the mask than the classical one
    plant = plants.LinearPlant(G2)
    w = I.mask(R_SQ, 10)
    a = I.ift(plant, structures.integral(2), [0.3, -0.1, 0.05], r=R_SQ, M=M1, iterations=6, weights=w)
    b = I.ift(plant, structures.integral(2), [0.3, -0.1, 0.05], r=R_SQ, M=M1, iterations=6)
    Jm = lambda rho: I.criterion(plant, structures.integral(2), rho, r=R_SQ, M=M1, weights=w)  # noqa: E731
    assert Jm(a.rho) < Jm(b.rho)


def test_hfs_reduces_J_on_its_example():
    # B §4.3: 1/(J s^2), J = 0.0094, Ts = 1 ms, PD feedback, second-order FIR feedforward, y^d = sin(2 pi t)
    Ts, Jm = 1e-3, 0.0094
    G = qtf([0, Ts ** 2 / (2 * Jm), Ts ** 2 / (2 * Jm)], [1, -2, 1], Ts)
    N = 1000
    r = np.sin(2 * np.pi * np.arange(N) * Ts)
    Wd = qcoeffs(control.sample_system(control.tf([10], [1, 10, 0]), Ts, "zoh"))
    d = lfilter(*Wd, np.random.default_rng(0).standard_normal(N))
    res = I.hfs(plants.LinearPlant(G), structures.fir(1, Ts=Ts), structures.fir(2, Ts=Ts), [412.7, -400],
                [9400, -18800, 9400], r=r, yd=r, d=d, iterations=(13, 10), step=0.2, scale="sum")
    fb, ff = res.feedback, res.feedforward
    assert fb.J[-1] < 0.05 * fb.J[0] and ff.J[-1] < ff.J[0]
    assert fb.rho[0] > 2000 and res.experiments == fb.experiments + ff.experiments == 27 + 12
    assert systems.is_stabilizing(G, res.K)
    assert repr(res).startswith("HFSResult(39 experiments: feedback IFTResult(HFS feedback (J_fb): 13 iterations")
    axes = res.plot()
    assert [len(a.get_lines()) for a in axes] == [1, 1] and axes[0].get_ylabel() == "$J_{fb}$"
    plt.close("all")


# --- results and errors ------------------------------------------------------------------------------
def test_result_object_and_plots():
    res = I.ift(plants.LinearPlant(G2), structures.integral(2), [0.3, -0.1, 0.05], r=R_SQ, M=M1, iterations=3)
    assert res.rhos.shape == (4, 3) and res.experiments_per_iterate.tolist() == [0, 2, 4, 6]
    assert "IFT 1-DOF" in repr(res) and isinstance(res.controller, control.TransferFunction)
    assert res.plot(x="experiments") is not None and res.plot_parameters() is not None
    with pytest.raises(ddmrc.InputError, match="`x`"):
        res.plot(x="time")


def test_input_errors():
    plant = plants.LinearPlant(G2)
    K = structures.integral(2)
    ok = dict(r=R_SQ, M=M1)
    with pytest.raises(ddmrc.InputError, match="direction"):
        I.ift(plant, K, [0.3, 0, 0], direction="newton", **ok)
    with pytest.raises(ddmrc.InputError, match="either"):
        I.ift(plant, K, [0.3, 0, 0], r=R_SQ, M=M1, yd=np.ones(100))
    with pytest.raises(ddmrc.InputError, match="weights"):
        I.ift(plant, K, [0.3, 0, 0], weights=np.ones(3), **ok)
    with pytest.raises(ddmrc.InputError, match="lam"):
        I.ift(plant, K, [0.3, 0, 0], lam=-1, **ok)
    with pytest.raises(ddmrc.InputError, match="rho0"):
        I.ift(plant, K, [0.3, 0], **ok)
    with pytest.raises(ddmrc.InputError, match="step"):
        I.ift(plant, K, [0.3, 0, 0], step=0, **ok)
    with pytest.raises(ddmrc.InputError, match="scale"):
        I.ift(plant, K, [0.3, 0, 0], scale="median", **ok)
    with pytest.raises(ddmrc.InputError, match="does not stabilise"):
        I.ift(plant, K, [5.0, 0, 0], **ok)
    with pytest.raises(ddmrc.InputError, match="not admissible"):
        I.ift(plant, K, [0.1, -0.3, 0], **ok)                     # a zero of C outside the unit circle
    with pytest.raises(ddmrc.InputTypeError, match="plant protocol"):
        I.ift(object(), K, [0.3, 0, 0], **ok)
    with pytest.raises(ddmrc.InputTypeError, match="structure"):
        I.ift(plant, "pid", [0.3, 0, 0], **ok)
    with pytest.raises(ddmrc.InputError, match="same"):
        I.ift2(plant, K, structures.integral(1), [0.3, 0, 0], **ok)


def test_result_repr_and_thesis_style_plot():
    plant = plants.LinearPlant(G2, noise_std=0.01)
    res = I.ift(plant, structures.integral(2), [0.3, -0.1, 0.05], r=R_SQ, M=M1, iterations=3, seed=1)
    text = repr(res)
    assert text.startswith("IFTResult(IFT 1-DOF: 3 iterations, 7 experiments (2 per iteration)")
    assert f"J {res.J[0]:.4g} -> {res.J[-1]:.4g}" in text and "status='completed'" in text and "\n" not in text
    before = dict(plt.rcParams)
    ax = res.plot()
    assert plt.rcParams["font.family"] == before["font.family"]          # the style is applied to this figure only
    lines = ax.get_lines()
    assert len(lines) == 2                                                # measured and noise-free J
    assert np.allclose(lines[0].get_ydata(), res.J) and np.allclose(lines[1].get_ydata(), res.J_nominal)
    assert ax.get_yscale() == "log" and ax.get_xlabel() == "IFT iteration"
    assert ax.xaxis.label.get_fontfamily() == ["serif"] and matplotlib.colors.same_color(lines[0].get_color(), "k")
    assert ax.get_legend() is not None and ax.get_legend().get_frame_on() is False
    ax2 = res.plot(x="experiments", nominal=False)
    assert ax2.get_lines()[0].get_xdata().tolist() == [0, 2, 4, 6] and len(ax2.get_lines()) == 1
    plt.close("all")

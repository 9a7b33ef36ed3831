"""Every result a user gets has a ``.plot()`` in the thesis style and a short readable repr (issue 16)."""

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.signal import lfilter

import ddmrc
from ddmrc import evaluation, plants, plotting, signals, structures, systems
from ddmrc.identification import BJResult, box_jenkins, oe
from ddmrc.modelbased import FIRModel, fir_model

G = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
K = structures.integral(1)
M, _ = systems.closed_loop(G, K.controller([0.8, -0.5]))


@pytest.fixture(scope="module")
def exp():
    return plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(6, 3), period=63)


def _bj():
    rng = np.random.default_rng(0)
    u = rng.standard_normal(600)
    y = lfilter([0, 0.6, 0.3], [1, -1.3, 0.6], u) + lfilter([1, 0.5], [1, -0.8], 0.2 * rng.standard_normal(600))
    return u, y


def test_thesis_context_is_local():
    before = mpl.rcParams["font.family"]
    with plotting.thesis_context():
        assert mpl.rcParams["font.family"] == ["serif"]
    assert mpl.rcParams["font.family"] == before


def test_new_axes_returns_given_axes():
    fig, ax = plt.subplots()
    assert plotting.new_axes(ax) is ax
    axes = plotting.new_axes(ncols=2)
    assert len(axes) == 2
    plt.close("all")


@pytest.mark.parametrize("estimator", ["cbt", "vrft", "eiv", "model_based", "pem", "inverse_controller"])
def test_every_estimator_result_plots_and_prints(exp, estimator):
    kw = {"l1": 20} if estimator == "cbt" else {}
    fn = getattr(ddmrc, estimator)
    res = fn(exp, M, K, **kw)
    assert isinstance(res, ddmrc.TuningResult)
    text = repr(res)
    assert text.startswith(f"TuningResult({res.method})\n  status") and "criterion :" in text and "rho " in text
    assert str(res).startswith(f"TuningResult({res.method}: rho=")
    ax = res.plot()
    assert ax.get_lines() and ax.get_xlabel() == "frequency [rad/s]"
    plt.close("all")


def test_evaluation_plot_and_repr():
    ev = evaluation.evaluate(G, M, K.controller([0.8, -0.5]))
    text = repr(ev)
    assert text.startswith("Evaluation(stable=True") and "J_mr=" in text and "rad/sample" in text
    ax = ev.plot(M=M)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["$T$", "$S$", "$M$"]
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), plotting.mag_db(ev.T))
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), ax.get_lines()[2].get_ydata(), atol=1e-6)
    assert ax.get_lines()[0].get_color() == "k"          # the thesis style's colours
    fig, ax2 = plt.subplots()
    assert ev.plot(ax=ax2, Ts=0.1) is ax2
    np.testing.assert_allclose(ax2.get_lines()[0].get_xdata(), ev.w / 0.1)
    plt.close("all")


@pytest.mark.parametrize("fit", ["bj", "oe"])
def test_bj_result_plot_and_repr(fit):
    u, y = _bj()
    res = box_jenkins(u, y, 2, 2, 1, 1, nk=1) if fit == "bj" else oe(u, y, 2, 2, nk=1)
    assert isinstance(res, BJResult)
    assert repr(res).startswith("BJResult(b=") and "loss=" in repr(res) and "converged=" in repr(res)
    w = np.linspace(0.01, 3.0, 50)
    ax = res.plot(w=w)
    g, h = ax.get_lines()
    np.testing.assert_allclose(g.get_ydata(), plotting.mag_db(systems.freqresp(res.G(), w)), atol=1e-9)
    np.testing.assert_allclose(h.get_ydata(), plotting.mag_db(systems.freqresp(res.H(), w)), atol=1e-9)
    plt.close("all")


def test_fir_model_plot_and_repr(exp):
    fm = fir_model(exp)
    assert isinstance(fm, FIRModel)
    text = repr(fm)
    assert text.startswith("FIRModel(full-order FIR, Np=63") and "3 periods" in text and "\n" not in text
    axes = fm.plot()
    mag, theta = axes[0].get_lines()[0], axes[1].get_lines()[0]
    k = np.arange(1, 32)
    np.testing.assert_allclose(mag.get_ydata(), plotting.mag_db(fm.lines[k]))
    np.testing.assert_allclose(theta.get_ydata(), fm.theta)
    plt.close("all")

"""Tests of ddmrc.results.TuningResult: fields, repr and the plot (smoke test, Agg backend)."""

import matplotlib.pyplot as plt
import numpy as np

import ddmrc
from ddmrc import plants, signals, structures
from ddmrc.plants import benchmarks


def _results():
    exp = plants.open_loop_experiment(plants.LinearPlant(benchmarks.delay_plant()), signals.prbs(6, 4),
                                      period=63, snr=10, seed=1)
    M, Ms = benchmarks.delay_reference(), benchmarks.delay_reference(c=0.95)
    free = ddmrc.cbt(exp, M, structures.fir(0), l1=31)
    con = ddmrc.cbt(exp, M, structures.fir(0), l1=31, delta_N=0.999, Ms=Ms)
    return free, con


def test_fields_and_repr():
    free, con = _results()
    assert isinstance(con, ddmrc.TuningResult)
    assert free.n_active == 0 and not free.constraint_active
    assert con.n_active == int(np.count_nonzero(con.active)) and con.constraint_active
    r = str(con)                                   # print(): one line (own_data checks its text)
    assert r.startswith("TuningResult(CbT open loop, periodic: rho=[") and "\n" not in r
    assert "delta_hat=" in r and f"active at {con.n_active} frequencies" in r
    assert "active at" not in str(free)
    r = repr(con).splitlines()                     # repr: method, status, criterion, parameters, delta-hat
    assert r[0] == "TuningResult(CbT open loop, periodic)" and r[1] == f"  status    : {con.status}"
    assert float(r[2].split(":")[1]) == float(f"{con.criterion:.6g}") and r[3].startswith("  rho       : [")
    assert r[4].startswith(f"  delta_hat : {con.delta_hat:.4g} (delta_N = 0.999, active at {con.n_active}")
    assert "unconstrained" in repr(free) and "active at" not in repr(free)
    assert np.isclose(con.delta_hat, np.abs(con.Delta_hat).max())
    assert con.delta_N == 0.999


def test_plot_smoke():
    free, con = _results()
    ax = con.plot()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("Delta" in s for s in labels) and "active" in labels
    line = ax.get_lines()[0]
    np.testing.assert_allclose(line.get_xdata(), con.frequencies / 1.0)
    np.testing.assert_allclose(line.get_ydata(), np.abs(con.Delta_hat))
    assert ax.get_xlabel() == "frequency [rad/s]"
    # on a given axis, with a sampling time
    fig, ax2 = plt.subplots()
    assert free.plot(ax=ax2, Ts=0.01) is ax2
    np.testing.assert_allclose(ax2.get_lines()[0].get_xdata(), free.frequencies / 0.01)


def test_plot_without_constraint_data():
    res = ddmrc.TuningResult(rho=np.zeros(1), controller=None, status="optimal", criterion=0.0)
    ax = res.plot()
    assert ax.texts and "no constraint data" in ax.texts[0].get_text()
    assert res.n_active == 0
    assert "TuningResult(" in repr(res)

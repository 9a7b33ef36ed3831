"""Tests of the CSV loader: ddmrc.data.read_csv, Experiment.from_csv (every check) and Experiment.segment."""

import io
import os
import warnings

import numpy as np
import pytest

from ddmrc import Experiment, InputError, signals
from ddmrc.data import TransientWarning, read_csv

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "notebooks", "data", "example_flexible_transmission.csv")
P = 31


def periodic_data(periods=4, noise=0.0, seed=0):
    """An open-loop periodic record in steady state: r a PRBS, y = r delayed by one sample (+ noise)."""
    r = signals.prbs(5, periods=periods)
    y = np.roll(r, 1) + noise * np.random.default_rng(seed).standard_normal(r.size)
    return r, y


def csv_text(cols, names=None, delimiter=",", fmt="{:.10g}", header_lines=("# comment",)):
    names = list(cols) if names is None else names
    rows = [delimiter.join(fmt.format(v) for v in vals) for vals in zip(*cols.values())]
    return "\n".join(list(header_lines) + [delimiter.join(names)] + rows) + "\n"


def table(Ts=0.1, **kw):
    r, y = periodic_data(**kw)
    return {"t": Ts * np.arange(r.size), "r": r, "y": y}


def load(text, **kw):
    kw.setdefault("time", "t")
    return Experiment.from_csv(io.StringIO(text), **kw)


# --- read_csv ------------------------------------------------------------------------------------------------------

def test_read_csv_columns_and_comments():
    d = read_csv(io.StringIO("# a comment\n\nt,r,y\n0,1,2\n# another\n0.1,-1,3.5\n"))
    assert list(d) == ["t", "r", "y"]
    np.testing.assert_array_equal(d["y"], [2, 3.5])


@pytest.mark.parametrize("delimiter", [",", ";", "\t", " "])
def test_read_csv_guesses_the_delimiter(delimiter):
    text = csv_text(table(), delimiter=delimiter)
    d = read_csv(io.StringIO(text))
    assert list(d) == ["t", "r", "y"] and d["r"].size == 4 * P


def test_read_csv_decimal_comma_and_quotes_and_bom(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text('\ufeff"t";"y [mm]"\n0,0;1,25\n0,1;-2,5\n', encoding="utf-8")
    d = read_csv(f, decimal=",")
    assert list(d) == ["t", "y [mm]"]
    np.testing.assert_array_equal(d["y [mm]"], [1.25, -2.5])


@pytest.mark.parametrize("delimiter", [None, ","])
def test_read_csv_comma_delimiter_with_quoted_decimal_commas(delimiter):
    # as a spreadsheet in a decimal-comma locale saves a "CSV (comma delimited)" file
    text = 't,r,y\n0,"1,5","-2,25"\n"0,1",-1,"3,0"\n'
    d = read_csv(io.StringIO(text), delimiter=delimiter, decimal=",")
    assert list(d) == ["t", "r", "y"]
    np.testing.assert_array_equal(d["t"], [0, 0.1])
    np.testing.assert_array_equal(d["r"], [1.5, -1])
    np.testing.assert_array_equal(d["y"], [-2.25, 3.0])
    # without decimal=',' the cell is refused with the fix
    with pytest.raises(InputError, match=r"'0,1' is not a number \(a decimal comma\? pass decimal=','\)"):
        read_csv(io.StringIO(text), delimiter=delimiter)
    # unquoted decimal commas in a comma-separated file cannot be read: the message says how to fix it
    with pytest.raises(InputError, match=r"4 fields where the header has 2.*pass decimal=',' and quote them"):
        read_csv(io.StringIO("t,y\n0,1,1,5\n"), delimiter=delimiter)


def test_from_csv_comma_delimiter_with_quoted_decimal_commas():
    r = signals.prbs(4, periods=2)
    rows = [f'"{0.1 * k:.1f}","{a:g}","{b:g}"'.replace(".", ",") for k, (a, b) in enumerate(zip(r, np.roll(r, 1)))]
    e = Experiment.from_csv(io.StringIO("\n".join(["t,r,y"] + rows)), time="t", period=15, decimal=",")
    np.testing.assert_array_equal(e.r, r)
    assert e.Ts == 0.1


def test_read_csv_text_columns_can_be_left_out():
    d = read_csv(io.StringIO("t,status,y\n0,OK,1\n1,FAULT,2\n"), columns=["t", "y"])
    assert list(d) == ["t", "y"]
    with pytest.raises(InputError, match=r"line 3 \(sample 1\), column 'status': 'FAULT' is not a number"):
        read_csv(io.StringIO("t,status,y\n0,1,1\n1,FAULT,2\n"))


def test_read_csv_empty_cells_are_nan_and_trailing_delimiters_are_ignored():
    d = read_csv(io.StringIO("a,b,\n1,,\n2,3,\n"))
    assert list(d) == ["a", "b"]
    assert np.isnan(d["b"][0]) and d["b"][1] == 3


def test_read_csv_names_for_a_file_without_header():
    d = read_csv(io.StringIO("1 2\n3 4\n"), names=["r", "y"])
    np.testing.assert_array_equal(d["y"], [2, 4])


@pytest.mark.parametrize("text, match", [
    ("1,2\n3,4\n", "holds numbers, not column names"),
    ("a,a\n1,2\n", "more than once"),
    ("a,,b\n1,2,3\n", "empty column name"),
    ("a,b\n1,2\n3\n", r"line 3: 1 fields where the header has 2"),
    ("# only\n\n", "no data lines"),
    ("a,b\n", "no data lines"),
    ("a;b\n1;2,5\n", r"decimal comma\? pass decimal=','"),
])
def test_read_csv_errors(text, match):
    with pytest.raises(InputError, match=match):
        read_csv(io.StringIO(text))


def test_read_csv_argument_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no file"):
        read_csv(tmp_path / "missing.csv")
    with pytest.raises(InputError, match="decimal"):
        read_csv(io.StringIO("a\n1\n"), decimal=";")
    with pytest.raises(InputError, match=r"delimiter=',' and decimal=',', every number with a decimal comma must be "
                                         r"quoted"):
        read_csv(io.StringIO("a,b\n1,5,2\n"), delimiter=",", decimal=",")
    with pytest.raises(InputError, match="one character"):
        read_csv(io.StringIO("a\n1\n"), delimiter=";;")
    with pytest.raises(InputError, match=r"has no column 'Y'.*Did you mean 'y'"):
        read_csv(io.StringIO("t,y\n1,2\n"), columns=["Y"])


# --- from_csv: the happy paths -----------------------------------------------------------------------------------

def test_from_csv_open_loop_periodic_matches_experiment():
    cols = table()
    e = load(csv_text(cols), period=P)
    ref = Experiment(cols["r"], cols["y"], Ts=0.1, period=P)
    np.testing.assert_allclose(e.y, ref.y, rtol=1e-9)
    assert e.Ts == 0.1 and e.period == P and e.n_periods == 4 and not e.closed_loop
    assert e.info["columns"] == {"r": "r", "y": "y", "time": "t"} and e.info["start"] == 0
    np.testing.assert_allclose(e.info["time"], cols["t"])


def test_from_csv_Ts_without_time_and_non_periodic():
    cols = table()
    e = Experiment.from_csv(io.StringIO(csv_text(cols)), Ts=0.1)
    assert not e.periodic and e.N == 4 * P and "time" not in e.info


def test_from_csv_closed_loop_columns():
    r, y = periodic_data()
    u1 = -0.5 * y
    text = csv_text({"t": np.arange(r.size), "exc": r, "ctrl": u1, "plant_in": u1 + r, "out": y, "bad": u1 - r})
    e = load(text, r="exc", y="out", u1="ctrl", period=P)
    assert e.closed_loop
    np.testing.assert_allclose(e.u2, u1 + r, atol=1e-9)
    e2 = load(text, r="exc", y="out", u2="plant_in", period=P)
    np.testing.assert_allclose(e2.u1, u1, atol=1e-9)
    with pytest.raises(InputError, match="u2` must equal `u1 \\+ r"):
        load(text, r="exc", y="out", u1="ctrl", u2="bad")


def test_from_csv_start_stop_select_periods():
    e = load(csv_text(table()), period=P, start=P, stop=3 * P)
    assert e.N == 2 * P and e.info["start"] == P and e.info["stop"] == 3 * P


def test_from_csv_reads_the_shipped_example():
    e = Experiment.from_csv(EXAMPLE, r="r", y="y", time="t", period=255, start=255)
    assert e.N == 8 * 255 and e.Ts == 0.05 and e.period == 255
    d = read_csv(EXAMPLE)
    assert list(d) == ["t", "r", "u", "y"] and d["t"].size == 9 * 255
    np.testing.assert_array_equal(d["u"], d["r"])                     # open loop: u = r
    with open(EXAMPLE) as f:
        assert "SIMULATED" in f.readline()


# --- from_csv: the errors a user meets ----------------------------------------------------------------------------

def test_wrong_column_name_lists_the_columns():
    with pytest.raises(InputError, match=r"has no column 'Y' \(asked for by `y`\); its columns are "
                                         r"\['t', 'r', 'y'\]\. Did you mean 'y'\?"):
        load(csv_text(table()), y="Y", period=P)
    with pytest.raises(InputError, match="`time`"):
        load(csv_text(table()), time="time", period=P)


def test_same_column_twice():
    with pytest.raises(InputError, match="the column 'r' is given for `r`, `y`"):
        load(csv_text(table()), y="r")


def test_nan_and_empty_cells_are_located():
    cols = table()
    cols["y"][40] = np.nan
    text = csv_text(cols)
    with pytest.raises(InputError, match=r"column 'y' \(`y`\) has empty, NaN or inf values at samples 40 "
                                         r"\(file lines 43\)"):
        load(text, period=P)
    e = load(text, period=P, start=2 * P)           # a stretch without it
    assert e.N == 2 * P
    text_empty = text.replace("nan", "")
    with pytest.raises(InputError, match="samples 40"):
        load(text_empty, period=P)


def test_non_numeric_cell():
    text = csv_text(table()).replace("\n0.5,", "\n0.5 s,", 1)
    with pytest.raises(InputError, match=r"line 8 \(sample 5\), column 't': '0.5 s' is not a number"):
        load(text, period=P)


def test_no_sampling_time():
    with pytest.raises(InputError, match=r"give the sampling time.*'t' looks like a time column: time='t'"):
        Experiment.from_csv(io.StringIO(csv_text(table())), period=P)


def test_time_column_checks():
    cols = table()
    t = cols["t"].copy()
    t[50:] += 0.1                                   # a missing sample
    with pytest.raises(InputError, match=r"not uniformly sampled: the step from sample 49 to 50 \(file lines 52-53\)"):
        load(csv_text(dict(cols, t=t)), period=P)
    t = cols["t"].copy()
    t[[20, 21]] = t[[21, 20]]
    with pytest.raises(InputError, match="does not increase at sample 21"):
        load(csv_text(dict(cols, t=t)), period=P)
    with pytest.raises(InputError, match="contradicts the time column"):
        load(csv_text(cols), period=P, Ts=0.2)
    assert load(csv_text(cols), period=P, Ts=0.1).Ts == 0.1
    jitter = cols["t"] + 0.003 * np.random.default_rng(1).uniform(-1, 1, t.size)       # 3% of Ts
    with pytest.raises(InputError, match="time_tolerance"):
        load(csv_text(dict(cols, t=jitter)), period=P)
    e = load(csv_text(dict(cols, t=jitter)), period=P, time_tolerance=0.1)
    assert abs(e.Ts - 0.1) < 1e-3


def test_rounded_time_stamps_give_a_clean_Ts():
    cols = table(Ts=1 / 30)
    e = load(csv_text(cols, fmt="{:.5f}"), period=P)
    assert abs(e.Ts - 1 / 30) < 1e-6


def test_period_mismatch_not_a_whole_number():
    cols = table()
    with pytest.raises(InputError, match=r"124 samples 0:124 are not a whole number of periods of 32 "
                                         r"\(N/period = 3\.875\)\. `r` repeats every 31 samples\. Keep whole "
                                         r"periods, e\.g\. stop=96 \(or start=28\)"):
        load(csv_text(cols), period=32)
    with pytest.raises(InputError, match="not a whole number of periods of 31"):
        load(csv_text(cols), period=P, start=3)


def test_period_mismatch_r_not_periodic():
    cols = table(periods=6)                          # 186 samples = 31 x 6
    with pytest.raises(InputError, match=r"`r` \(column 'r'\) is not periodic with period 6.*repeats every 31 "
                                         r"samples: period=31\?"):
        load(csv_text(cols), period=6)
    r = np.random.default_rng(0).standard_normal(4 * P)
    with pytest.raises(InputError, match="does not repeat within the record"):
        load(csv_text(dict(cols, r=r, y=r, t=0.1 * np.arange(r.size))), period=P)


def test_period_argument_checks():
    with pytest.raises(InputError, match="integer number of samples"):
        load(csv_text(table()), period=31.5)
    with pytest.raises(InputError, match="at least 3"):
        load(csv_text(table()), period=2)


def test_start_stop_checks():
    with pytest.raises(InputError, match=r"0 <= start < stop <= 124"):
        load(csv_text(table()), start=100, stop=50)
    with pytest.raises(InputError, match="integer sample index"):
        load(csv_text(table()), start=1.5)


def test_transient_warning_raise_ignore():
    r, y = periodic_data(periods=5, noise=0.01)
    y[:10] += 5 * np.exp(-np.arange(10) / 3)          # a transient at the start
    text = csv_text({"t": np.arange(r.size), "r": r, "y": y})
    with pytest.warns(TransientWarning, match=r"first period of `y`.*start=31"):
        load(text, period=P)
    with pytest.raises(InputError, match="probably a transient"):
        load(text, period=P, transient="raise")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load(text, period=P, transient="ignore")
        load(text, period=P, start=P)                 # dropped: no warning
    with pytest.raises(InputError, match="transient"):
        load(text, period=P, transient="maybe")


def test_no_transient_warning_in_steady_state_or_with_few_periods():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for seed in range(20):                        # stationary noise: no false alarm
            r, y = periodic_data(periods=4, noise=0.3, seed=seed)
            load(csv_text({"t": np.arange(r.size), "r": r, "y": y}), period=P)
        r, y = periodic_data(periods=4)               # noise free, steady state
        load(csv_text({"t": np.arange(r.size), "r": r, "y": y}), period=P)
        r, y = periodic_data(periods=2)
        y[:5] += 10                                   # two periods: the check needs three
        load(csv_text({"t": np.arange(r.size), "r": r, "y": y}), period=P)


def test_experiment_checks_still_apply():
    cols = table()
    cols["r"] = np.ones_like(cols["r"])
    with pytest.raises(InputError, match="`r` is constant"):
        load(csv_text(cols), period=P)
    load(csv_text(cols))                             # non-periodic: a step from rest
    cols["r"] = np.zeros_like(cols["r"])
    with pytest.raises(InputError, match="`r` is identically zero"):
        load(csv_text(cols))


# --- segment --------------------------------------------------------------------------------------------------------

def test_segment():
    r, y = periodic_data(periods=4)
    e = Experiment(r, y, Ts=0.5, period=P, info={"y0": y, "note": "x"})
    s = e.segment(2 * P)
    assert s.N == 2 * P and s.Ts == 0.5 and s.period == P and s.info["note"] == "x"
    np.testing.assert_array_equal(s.y, y[2 * P:])
    np.testing.assert_array_equal(s.info["y0"], y[2 * P:])
    c = Experiment(r, y, u1=-y, period=P).segment(0, 2 * P)
    assert c.closed_loop and c.N == 2 * P
    np.testing.assert_array_equal(c.u2, (-y + r)[: 2 * P])
    with pytest.raises(InputError, match="whole number of periods"):
        e.segment(5)
    with pytest.raises(InputError, match="start < stop"):
        e.segment(10, 5)
    with pytest.raises(InputError, match="integer"):
        e.segment(1.5)


def test_example_csv_is_what_the_script_writes(tmp_path):
    """The shipped example is reproducible: tools/make_example_csv.py writes the same bytes."""
    import runpy

    script = os.path.join(os.path.dirname(__file__), "..", "tools", "make_example_csv.py")
    make = runpy.run_path(script)["make"]
    out = tmp_path / "example.csv"
    make(str(out))
    with open(EXAMPLE, "rb") as f:
        assert out.read_bytes() == f.read()

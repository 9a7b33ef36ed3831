"""tools/portability.py and notebooks/conftest.py: the checks that keep checked outputs machine-independent."""

import importlib.util
import json
from pathlib import Path

import pytest

from ddmrc import report

ROOT = Path(__file__).resolve().parents[1]


def _load(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


port = _load("portability", ROOT / "tools" / "portability.py")


@pytest.fixture
def session(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)

    def run(folder, values):
        monkeypatch.setenv("DDMRC_REPORT_DIR", str(tmp_path / folder))
        report.start("nb")
        for q, v, tol in values:
            report.record("§3.6.1", v, 93.9, tol, quantity=q, expect="differ", why="test")
        return tmp_path / folder

    return run


def test_margin_is_the_distance_to_a_rounding_boundary_over_the_move():
    a = report.record("§3.6.1", 132.8466, 93.9, 0.05, expect="differ", why="test")
    b = report.record("§3.6.1", 132.8490, 93.9, 0.05, expect="differ", why="test")
    rel, m = port.margin(a, b)
    assert rel == pytest.approx(0.0024 / 132.8466)
    assert m == pytest.approx((132.85 - 132.8466) / 0.0024, rel=1e-6)          # 1.4: another machine flips it
    a3 = report.record("§3.6.1", 132.8466, 93.9, 0.05, expect="differ", why="test", digits=3)
    assert port.margin(a3, b)[1] == pytest.approx((132.8466 - 132.5) / 0.0024, rel=1e-6)
    # a residual printed as a bound: the margin is bound / value
    r1 = report.record("§3.6.1", 1e-12, 0.0, 1e-9, expect="match")
    r2 = report.record("§3.6.1", 4e-13, 0.0, 1e-9, expect="match")
    assert port.margin(r1, r2)[1] == pytest.approx(5e-10 / 1e-12)
    assert port.margin(r1, r1) == (0.0, float("inf"))


def test_main_fails_on_a_changed_line_and_lists_fragile_quantities(session, capsys):
    a = session("a", [("J", 132.8466, 0.05), ("K", 10.0, 0.05)])
    b = session("b", [("J", 132.8490, 0.05), ("K", 10.0, 0.05)])
    assert port.main(a, b) == 0                                     # same lines: nbval would pass
    out = capsys.readouterr().out
    assert "2 recorded quantities" in out and "1 moved" in out and "1 with a margin below 30" in out
    c = session("c", [("J", 132.8600, 0.05), ("K", 10.0, 0.05)])     # prints 132.9: the line changed
    assert port.main(a, c) == 1
    assert "prints '132.8' -> '132.9'" in capsys.readouterr().err
    assert port.main(a.parent / "missing", b) == 2


def test_conftest_groups_and_durations_name_existing_notebooks():
    conf = _load("nb_conftest", ROOT / "notebooks" / "conftest.py")
    names = {p.stem for p in (ROOT / "notebooks").glob("*.ipynb")}
    grouped = {nb for members in conf.GROUPS.values() for nb in members}
    assert grouped <= names
    assert set(conf.EXPECTED_SECONDS) <= names | set(conf.GROUPS)
    # every notebook has an expected duration (alone or through its group), so none is started last by accident
    assert names <= set(conf.EXPECTED_SECONDS) | grouped
    for members in conf.GROUPS.values():
        assert not set(members) & set(conf.EXPECTED_SECONDS)


def test_committed_checked_outputs_hold_no_machine_precision_digits():
    """The rule of README's "Checked outputs": no full-precision floats or machine-epsilon residuals."""
    import re

    bad = []
    for nb in sorted((ROOT / "notebooks").glob("*.ipynb")):
        code = [c for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code"]
        for i, c in enumerate(code):
            if "NBVAL_CHECK_OUTPUT" not in "".join(c["source"]):
                continue
            text = "".join("".join(o.get("text", "")) + "".join(o.get("data", {}).get("text/plain", ""))
                           for o in c.get("outputs", []))
            hits = (re.findall(r"\d\.\d+e-(?:1[1-9]|[2-9]\d)\b", text) + re.findall(r"\d\.\d{9,}", text)
                    + re.findall(r"Record\(item=", text) + re.findall(r"(?<![\w.])-0\.0+(?![\d])", text))
            bad += [f"{nb.name} code cell {i}: {h}" for h in hits]
    assert not bad, bad

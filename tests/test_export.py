"""Tests of ddmrc.export: the coefficients, and generated code that reproduces lfilter / forced_response.

The Python code is executed, the C code compiled with gcc (skipped without it), and the Structured Text
interpreted by a small translator of the subset that the generator writes (assignments and IF blocks).
"""

import json
import re
import shutil
import subprocess

import control
import numpy as np
import pytest
from scipy.signal import lfilter

import ddmrc
from ddmrc import InputError, InputTypeError, structures
from ddmrc.export import Coefficients, coefficients, difference_equation

GCC = shutil.which("gcc")

# controllers covering the cases: integrator (T §3.6.2), plain FIR, delay (b0 = 0), IIR with an integrator and
# other poles, two integrators, a static gain, and a PID with a filtered derivative
CASES = {
    "integral5": (structures.integral(5, Ts=0.05), [0.185, -0.2202, 0.2204, -0.1704, 0.1131, 0.0272]),
    "fir": (structures.fir(3), [0.5, -0.2, 0.1, 0.05]),
    "delay": (None, ([0, 0, 0.5, 0.2], [1, -1.5, 0.7])),
    "int_iir": (None, ([0.3, -0.1, 0.02], np.convolve([1, -1], [1, -0.6, 0.2]))),
    "double_int": (None, ([0.01, -0.018, 0.0085], [1, -2, 1])),
    "gain": (None, ([2.5], [1])),
    "pid": (structures.pid(0.01, Tf=0.02), [1.2, 3.0, 0.05]),
}


def controller(case):
    struct, p = CASES[case]
    if struct is None:
        return ddmrc.qtf(p[0], p[1], 1.0)
    return struct.controller(p)


def run_python(code, e, name="controller"):
    ns = {}
    exec(code, ns)  # noqa: S102 - the code under test
    cls = ns["".join(w[:1].upper() + w[1:] for w in name.split("_"))]
    k = cls()
    return np.array([k.step(float(x)) for x in e])


def st_to_python(code):
    """Translate the generated Structured Text into a Python function step(state, e) -> u."""
    body = code[code.index("END_VAR\n\nIF reset THEN"):].split("\n")[2:]
    decl = re.findall(r"^\s+(\w+) : LREAL := 0\.0;", code, flags=re.M)
    py, ind = ["def step(S, e, reset=False):", "    u = 0.0"], 1
    for line in body:
        s = line.strip()
        if not s or s == "END_FUNCTION_BLOCK":
            continue
        for lit in re.findall(r"(?<![\w.])\d[\d.Ee+-]*", s):
            assert re.fullmatch(r"\d+\.\d+(E[+-]?\d+)?", lit), f"not an IEC 61131-3 LREAL literal: {lit}"
        s = re.sub(r"\b(" + "|".join(decl) + r")\b", r"S['\1']", s) if decl else s
        if s.startswith("IF ") and s.endswith(" THEN"):
            py.append("    " * ind + "if " + s[3:-5] + ":")
            ind += 1
        elif s.startswith("ELSIF ") and s.endswith(" THEN"):
            py.append("    " * (ind - 1) + "elif " + s[6:-5] + ":")
        elif s == "ELSE":
            py.append("    " * (ind - 1) + "else:")
        elif s == "END_IF;":
            ind -= 1
        else:
            assert s.endswith(";") and ":=" in s, s
            py.append("    " * ind + s[:-1].replace(":=", "="))
    py.append("    return u")
    ns = {}
    exec("\n".join(py), ns)  # noqa: S102
    return ns["step"], {d: 0.0 for d in decl}


def run_st(code, e):
    step, state = st_to_python(code)
    return np.array([step(state, float(x)) for x in e])


def run_c(code, e, tmp_path, name="controller"):
    main = (code + "\n#include <stdio.h>\nint main(void)\n{\n    %s_state s;\n    double e;\n    %s_init(&s);\n"
            '    while (scanf("%%lf", &e) == 1) printf("%%.17g\\n", %s_step(&s, e));\n    return 0;\n}\n'
            % (name, name, name))
    src, exe = tmp_path / "k.c", tmp_path / "k"
    src.write_text(main)
    subprocess.run([GCC, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", str(src), "-o", str(exe)],
                   check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], input="\n".join(repr(float(x)) for x in e), capture_output=True, text=True,
                         check=True).stdout
    return np.array([float(x) for x in out.split()])


def reference(K, e):
    b, a = ddmrc.systems.qcoeffs(K)
    return lfilter(b, a, e)


def close(u, ref):
    np.testing.assert_allclose(u, ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref).max()))


@pytest.fixture
def e(rng):
    return rng.standard_normal(400)


# --- coefficients ------------------------------------------------------------------------------------------------

def test_coefficients_of_integral_structure():
    K = controller("integral5")
    c = coefficients(K)
    np.testing.assert_allclose(c.num, CASES["integral5"][1])
    np.testing.assert_allclose(c.den, [1, -1])
    assert c.Ts == 0.05 and c.delay == 0 and c.n_int == 1
    d = c.to_dict()
    assert json.loads(json.dumps(d))["num"] == pytest.approx(CASES["integral5"][1])
    assert "Coefficients(num=" in repr(c)


def test_coefficients_delay_and_sources():
    K = controller("delay")
    c = coefficients(K)
    assert c.delay == 2 and c.n_int == 0 and c.Ts == 1.0
    assert coefficients(c) is c
    c2 = coefficients(([0, 0, 1.0, 0.4, 0.0], [2.0, -3.0, 1.4]))          # (num, den): normalised, trimmed
    np.testing.assert_allclose(c2.num, [0, 0, 0.5, 0.2])
    np.testing.assert_allclose(c2.den, [1, -1.5, 0.7])
    assert c2.Ts is None and c2.delay == 2
    c3 = coefficients(control.tf2ss(K))                                    # a StateSpace
    np.testing.assert_allclose(c3.num, c.num, atol=1e-12)
    np.testing.assert_allclose(c3.den, c.den, atol=1e-12)


def test_coefficients_of_a_tuning_result():
    r = ddmrc.signals.prbs(6, periods=4)
    G = ddmrc.qtf([0, 1], [1], 1)
    exp = ddmrc.plants.open_loop_experiment(ddmrc.plants.LinearPlant(G), r, period=63)
    res = ddmrc.cbt(exp, ddmrc.qtf([0.95, 0.05], [1], 1), structures.fir(0), l1=31)
    assert coefficients(res).num == pytest.approx([res.rho[0]])


def test_coefficients_errors():
    with pytest.raises(InputTypeError, match="TuningResult"):
        coefficients("K")
    with pytest.raises(InputError, match="leading coefficient"):
        coefficients(([1.0], [0.0, 1.0]))
    with pytest.raises(InputError, match="continuous"):
        coefficients(control.tf([1], [1, 1]))
    with pytest.raises(InputError, match="finite"):
        coefficients(([np.nan], [1.0]))


# --- generated code reproduces lfilter ---------------------------------------------------------------------------

@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("incremental", [None, False])
def test_python_code_reproduces_lfilter(case, incremental, e):
    K = controller(case)
    code = difference_equation(K, "python", incremental=incremental)
    close(run_python(code, e), reference(K, e))


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("incremental", [None, False])
def test_structured_text_reproduces_lfilter(case, incremental, e):
    K = controller(case)
    code = difference_equation(K, "st", incremental=incremental, name="K_flex")
    assert code.startswith("(*") and "FUNCTION_BLOCK K_flex" in code and code.rstrip().endswith("END_FUNCTION_BLOCK")
    close(run_st(code, e), reference(K, e))


@pytest.mark.skipif(GCC is None, reason="gcc not available")
@pytest.mark.parametrize("case", sorted(CASES))
def test_c_code_compiles_and_reproduces_lfilter(case, e, tmp_path):
    K = controller(case)
    for incremental in (None, False):
        code = difference_equation(K, "c", incremental=incremental, name="kflex")
        close(run_c(code, e, tmp_path, name="kflex"), reference(K, e))


def test_python_code_matches_forced_response(e):
    K = controller("integral5")
    t = 0.05 * np.arange(e.size)
    ref = control.forced_response(K, t, e).outputs
    close(run_python(difference_equation(K, "python"), e), np.ravel(ref))


def test_rounded_digits_and_literals():
    K = controller("integral5")
    code = difference_equation(K, "python", digits=3)
    assert "0.185 * e" in code and "0.22 * self.e_1" in code
    exact = difference_equation(K, "python")
    vals = [float(x) for x in re.findall(r"(\d+\.\d+(?:e-?\d+)?) \* ", exact)]
    assert sorted(vals) == sorted(abs(x) for x in CASES["integral5"][1])     # every coefficient, exactly
    st = difference_equation(ddmrc.qtf([1e-5, 3.0], [1], 1), "st")
    assert "1.0E-05 * e" in st and "3.0 * e_1" in st


def test_delay_is_noted_and_current_error_unused(e):
    K = controller("delay")
    text = difference_equation(K, "text")
    assert "does not depend on e(t)" in text
    assert "u(t) = 0.5 e(t-2) + 0.2 e(t-3) + 1.5 u(t-1) - 0.7 u(t-2)" in text
    code = difference_equation(K, "python")
    assert " e " not in code.split("def step")[1].split("self.e_3 =")[0].replace("(self, e)", "")


def test_integrator_velocity_form_text():
    K = controller("integral5")
    text = difference_equation(K, "text", digits=4)
    assert "du(t) = 0.185 e(t) - 0.2202 e(t-1)" in text
    assert "u(t) = u(t-1) + du(t)" in text
    direct = difference_equation(K, "text", incremental=False, digits=4)
    assert "u(t) = 0.185 e(t)" in direct and "+ u(t-1)" in direct


# --- limits: clamping, anti-windup in velocity form ------------------------------------------------------------

def clamped_reference(K, e, lo, hi, incremental):
    """A plain loop with the semantics the docstring states."""
    c = coefficients(K)
    if incremental:
        d = ddmrc.systems.remove_unit_roots(c.den, c.n_int)
        du = lfilter(c.num, d, e)
        assert c.n_int == 1
        u, prev = np.empty(e.size), 0.0
        for t in range(e.size):
            prev = u[t] = min(max(prev + du[t], lo), hi)
        return u
    return np.clip(lfilter(c.num, c.den, e), lo, hi)


@pytest.mark.parametrize("incremental", [True, False])
def test_limits_in_every_language(incremental, e, tmp_path):
    K = controller("integral5")
    lo, hi = -0.5, 0.8
    x = 3 * e
    ref = clamped_reference(K, x, lo, hi, incremental)
    assert np.any(ref == hi) and np.any(ref == lo)
    close(run_python(difference_equation(K, "python", limits=(lo, hi), incremental=incremental), x), ref)
    close(run_st(difference_equation(K, "st", limits=(lo, hi), incremental=incremental), x), ref)
    if GCC:
        close(run_c(difference_equation(K, "c", limits=(lo, hi), incremental=incremental), x, tmp_path), ref)


def test_anti_windup_recovers_at_once():
    K = controller("integral5")
    e = np.r_[np.ones(200), -np.ones(5)]
    u = run_python(difference_equation(K, "python", limits=(-1, 1)), e)
    assert u[199] == 1.0 and u[-1] < 1.0            # leaves the limit as soon as the error changes sign


# --- errors --------------------------------------------------------------------------------------------------------

def test_difference_equation_errors():
    K = controller("integral5")
    with pytest.raises(InputError, match="language"):
        difference_equation(K, "fortran")
    with pytest.raises(InputError, match="name"):
        difference_equation(K, "c", name="2fast")
    with pytest.raises(InputError, match="name"):
        difference_equation(K, "python", name="class")
    with pytest.raises(InputError, match="integrator"):
        difference_equation(controller("fir"), "c", incremental=True)
    with pytest.raises(InputError, match="limits"):
        difference_equation(K, "c", limits=(1, -1))
    with pytest.raises(InputError, match="limits"):
        difference_equation(K, "c", limits="ab")
    with pytest.raises(InputError, match="digits"):
        difference_equation(K, "c", digits=0)


def test_static_gain_code(e, tmp_path):
    K = controller("gain")
    assert "u(t) = 2.5 e(t)" in difference_equation(K, "text")
    close(run_python(difference_equation(K, "python"), e), 2.5 * e)
    if GCC:
        close(run_c(difference_equation(K, "c"), e, tmp_path), 2.5 * e)


def test_coefficients_dataclass_is_frozen():
    c = Coefficients(np.ones(1), np.ones(1))
    with pytest.raises(AttributeError):
        c.delay = 3


# --- Structured Text names (issue 15) ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["INT", "REAL", "LREAL", "END_IF", "VAR", "VAR_INPUT", "FUNCTION_BLOCK", "TRUE",
                                  "int", "Real", "End_If", "TON", "R_TRIG", "SQRT", "LIMIT", "MOD", "INT_TO_REAL",
                                  "TO_LREAL", "TRUNC_DINT", "DATE_AND_TIME"])
def test_structured_text_refuses_reserved_names(name):
    K = controller("integral5")
    with pytest.raises(InputError, match=rf"`name` = {name!r} is .*IEC 61131-3.*Pick another name"):
        difference_equation(K, "st", name=name)
    difference_equation(K, "c", name=name.lower())           # fine in C: int_state, int_init, int_step
    difference_equation(K, "python", name=name.lower())


@pytest.mark.parametrize("name", ["e", "U", "reset", "du"])
def test_structured_text_refuses_the_blocks_own_variables(name):
    with pytest.raises(InputError, match=r"also a variable of the generated function block"):
        difference_equation(controller("integral5"), "st", name=name)


@pytest.mark.parametrize("name", ["K_flex", "GO_TO_HOME", "INTEGRAL", "Real_ctrl", "pi1"])
def test_structured_text_accepts_ordinary_names(name):
    assert f"FUNCTION_BLOCK {name}\n" in difference_equation(controller("integral5"), "st", name=name)


def test_reserved_list_holds_the_keywords_and_types():
    from ddmrc.export import ST_RESERVED
    for word in ("IF", "THEN", "ELSE", "ELSIF", "END_IF", "CASE", "OF", "FOR", "TO", "BY", "DO", "WHILE", "REPEAT",
                 "UNTIL", "EXIT", "RETURN", "VAR", "END_VAR", "VAR_OUTPUT", "VAR_IN_OUT", "CONSTANT", "RETAIN",
                 "BOOL", "SINT", "INT", "DINT", "LINT", "UINT", "UDINT", "REAL", "LREAL", "TIME", "STRING", "BYTE",
                 "WORD", "DWORD", "LWORD", "ANY_REAL", "AND", "OR", "XOR", "NOT", "MOD"):
        assert word in ST_RESERVED
    assert all(w == w.upper() for w in ST_RESERVED)

"""Export a controller for implementation: its coefficients and code for ``u(t)`` in C, Python or Structured Text.

A tuned controller ``K(q^-1, rho) = beta^T(q^-1) rho`` (T (2.7)) is a ratio of polynomials in the
backward shift,

    u(t) = K(q^-1) e(t),    K(q^-1) = (b_0 + b_1 q^-1 + ... + b_m q^-m) / (1 + a_1 q^-1 + ... + a_n q^-n),

acting on the control error ``e = reference - measurement``.  :func:`coefficients` returns the
``b`` and ``a`` (with the delay and the integrators counted), and :func:`difference_equation` writes
the recursion

    u(t) = b_0 e(t) + ... + b_m e(t-m) - a_1 u(t-1) - ... - a_n u(t-n)

as code to paste into a control loop: a C function with a state struct, a Python class, an IEC
61131-3 Structured Text function block for a PLC, or plain text.  A controller with integrators
(T §3.6.2: ``1/(1 - q^-1)``) is written by default in velocity (incremental) form,
``u(t) = u(t-1) + du(t)``, which keeps the integrator exact and gives anti-windup for free when the
output is clamped (``limits``).
"""

import keyword
import re
from dataclasses import dataclass

import numpy as np

from .exceptions import InputError, InputTypeError
from .polynomials import remove_unit_roots, trim_q, unit_root_multiplicity
from .systems import as_tf, qcoeffs

__all__ = ["Coefficients", "coefficients", "difference_equation"]

LANGUAGES = ("c", "python", "st", "text")

#: Names that an IEC 61131-3 (3rd edition, 2013) Structured Text identifier may not take, upper case (ST is case
#: insensitive): the keywords of the language (Annex C of the standard, with the Structured Text and SFC keywords),
#: the elementary and generic data type names, and the standard functions and function blocks, whose names
#: every programming environment reserves, and a few keywords that CODESYS-based environments add (``AND_THEN``,
#: ``OR_ELSE``, ``VAR_STAT``, ``POINTER``, ``REFERENCE``).  Type conversions (``INT_TO_REAL``, ``TO_LREAL``,
#: ``TRUNC_INT``, ...) are refused by pattern.
ST_RESERVED = frozenset("""
    ABSTRACT ACTION AND AND_THEN ARRAY AT BY CASE CLASS CONFIGURATION CONSTANT CONTINUE DO ELSE ELSIF EN ENO
    END_ACTION END_CASE END_CLASS END_CONFIGURATION END_FOR END_FUNCTION END_FUNCTION_BLOCK END_IF END_INTERFACE
    END_METHOD END_NAMESPACE END_PROGRAM END_REPEAT END_RESOURCE END_STEP END_STRUCT END_TRANSITION END_TYPE
    END_VAR END_WHILE EXIT EXTENDS F_EDGE FALSE FINAL FOR FROM FUNCTION FUNCTION_BLOCK IF IMPLEMENTS INITIAL_STEP
    INTERFACE INTERNAL INTERVAL METHOD MOD NAMESPACE NON_RETAIN NOT NULL OF ON OR OR_ELSE OVERLAP OVERRIDE PRIORITY
    PRIVATE PROGRAM PROTECTED PUBLIC R_EDGE READ_ONLY READ_WRITE REF REF_TO REPEAT RESOURCE RETAIN RETURN SINGLE
    STEP STRUCT SUPER TASK THEN THIS TO TRANSITION TRUE TYPE UNTIL USING VAR VAR_ACCESS VAR_CONFIG VAR_EXTERNAL
    VAR_GLOBAL VAR_IN_OUT VAR_INPUT VAR_OUTPUT VAR_STAT VAR_TEMP WHILE WITH XOR
    BOOL SINT INT DINT LINT USINT UINT UDINT ULINT REAL LREAL TIME LTIME DATE LDATE TIME_OF_DAY TOD LTIME_OF_DAY LTOD
    DATE_AND_TIME DT LDATE_AND_TIME LDT STRING CHAR WCHAR BYTE WORD DWORD LWORD POINTER REFERENCE
    ANY ANY_DERIVED ANY_ELEMENTARY ANY_MAGNITUDE ANY_NUM ANY_REAL ANY_INT ANY_UNSIGNED ANY_SIGNED ANY_DURATION
    ANY_BIT ANY_CHARS ANY_STRING ANY_CHAR ANY_DATE
    ABS SQRT LN LOG EXP SIN COS TAN ASIN ACOS ATAN ATAN2 ADD MUL SUB DIV EXPT MOVE SHL SHR ROL ROR SEL MAX MIN LIMIT
    MUX GT GE EQ LE LT NE LEN LEFT RIGHT MID CONCAT INSERT DELETE REPLACE FIND TRUNC BCD_TO_INT INT_TO_BCD
    ADD_TIME SUB_TIME MUL_TIME DIV_TIME CONCAT_DATE_TOD SPLIT_DATE SPLIT_TOD SPLIT_DT DAY_OF_WEEK
    SR RS R_TRIG F_TRIG CTU CTD CTUD CTU_INT CTD_INT CTUD_INT TP TON TOF LTP LTON LTOF
""".split())

_ST_TYPES = ("BOOL|SINT|INT|DINT|LINT|USINT|UINT|UDINT|ULINT|REAL|LREAL|TIME|LTIME|DATE|LDATE|TIME_OF_DAY|TOD|"
             "LTIME_OF_DAY|LTOD|DATE_AND_TIME|DT|LDATE_AND_TIME|LDT|STRING|WSTRING|CHAR|WCHAR|BYTE|WORD|DWORD|LWORD")
_ST_CONVERSION = re.compile(rf"(?:(?:{_ST_TYPES})_)?(?:TO_|TRUNC_|BCD_TO_|TO_BCD_)(?:{_ST_TYPES})")


def _st_reserved(name):
    """Why ``name`` cannot name a Structured Text function block (None if it can)."""
    up = name.upper()
    if up in ST_RESERVED:
        return "a reserved keyword, data type or standard function (block) name of IEC 61131-3"
    if _ST_CONVERSION.fullmatch(up):
        return "the name of an IEC 61131-3 type conversion function"
    return None


@dataclass(frozen=True)
class Coefficients:
    """Coefficients of a discrete SISO controller in powers of ``q^-1``.

    Attributes
    ----------
    num : numpy.ndarray
        ``b_0, ..., b_m`` (trailing zeros removed; leading zeros are the delay).
    den : numpy.ndarray
        ``1, a_1, ..., a_n`` (normalised, ``den[0] = 1``).
    Ts : float or None
        Sampling time in seconds (None if the system's ``dt`` was unspecified).
    delay : int
        Number of leading zeros of ``num``: ``u(t)`` depends on ``e(t - delay)`` and older.
    n_int : int
        Number of integrators, the roots of ``den`` at ``q = 1`` (factors ``1 - q^-1``).

    Notes
    -----
    The controller ``K(q^-1, rho) = beta^T(q^-1) rho`` of T (2.7) written as one ratio of polynomials
    in ``q^-1``, the form a difference equation needs.
    """

    num: np.ndarray
    den: np.ndarray
    Ts: float = None
    delay: int = 0
    n_int: int = 0

    def to_dict(self):
        """The coefficients as a JSON-ready dict (lists of floats).

        Returns
        -------
        dict
            ``num``, ``den``, ``Ts``, ``delay``, ``n_int`` and a ``convention`` string.
        """
        return {"num": [float(c) for c in self.num], "den": [float(c) for c in self.den], "Ts": self.Ts,
                "delay": self.delay, "n_int": self.n_int,
                "convention": "u = (num/den) e, polynomials in q^-1 (num[i] multiplies e(t-i)), "
                              "e = reference - measurement"}

    def __repr__(self):
        f = lambda a: np.array2string(np.asarray(a), precision=6, separator=", ")  # noqa: E731
        return (f"Coefficients(num={f(self.num)}, den={f(self.den)}, Ts={self.Ts}, delay={self.delay}, "
                f"n_int={self.n_int})")


def coefficients(controller):
    """Numerator and denominator of a controller in powers of ``q^-1``, with its delay and integrators.

    Parameters
    ----------
    controller : control.TransferFunction, control.StateSpace, TuningResult, Coefficients or (num, den)
        A discrete SISO controller; a :class:`~ddmrc.results.TuningResult` gives its ``controller``;
        ``(num, den)`` are coefficient sequences in powers of ``q^-1``.

    Returns
    -------
    Coefficients

    Raises
    ------
    InputError
        For a continuous-time, non-SISO or improper (non-causal) system, or a denominator whose
        leading coefficient is zero.
    InputTypeError
        For anything else.

    Notes
    -----
    T (2.7): ``K(q^-1, rho) = beta^T(q^-1) rho``; for the structures of :mod:`ddmrc.structures` the
    numerator is ``rho @ nums`` and the denominator the common one times ``(1 - q^-1)^n_int``.
    Integrators are counted as in :func:`ddmrc.systems.unit_root_multiplicity` (relative tolerance
    1e-9).  For a Laguerre controller of high order, prefer its realisation
    (:meth:`ddmrc.structures.Structure.realization`): the expanded denominator is ill-conditioned.

    Examples
    --------
    >>> import ddmrc
    >>> K = ddmrc.structures.integral(1, Ts=0.05).controller([0.5, -0.3])
    >>> coefficients(K)
    Coefficients(num=[ 0.5, -0.3], den=[ 1., -1.], Ts=0.05, delay=0, n_int=1)
    """
    if isinstance(controller, Coefficients):
        return controller
    if hasattr(controller, "controller") and hasattr(controller, "rho"):
        controller = controller.controller
    Ts = None
    if isinstance(controller, (tuple, list)) and len(controller) == 2:
        num = trim_q(np.atleast_1d(np.asarray(controller[0], dtype=float)))
        den = trim_q(np.atleast_1d(np.asarray(controller[1], dtype=float)))
        if num.ndim != 1 or den.ndim != 1 or not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise InputError("`controller` given as (num, den) needs finite 1-D coefficient sequences in q^-1.")
        if den[0] == 0:
            raise InputError("the denominator's leading coefficient (the q^0 term) is zero: the controller "
                             "is not causal in q^-1 form.")
        num, den = trim_q(num / den[0]), den / den[0]
    else:
        try:
            sys = as_tf(controller, name="controller")
        except InputTypeError:
            raise InputTypeError("`controller` must be a discrete control.TransferFunction or StateSpace, a "
                                 f"TuningResult, Coefficients or a (num, den) pair, got "
                                 f"{type(controller).__name__}.") from None
        num, den = qcoeffs(sys)
        Ts = None if sys.dt is True else float(sys.dt)
    nz = np.flatnonzero(num)
    delay = int(nz[0]) if nz.size else 0
    return Coefficients(num=num, den=den, Ts=Ts, delay=delay, n_int=unit_root_multiplicity(den))


# --- code generation -------------------------------------------------------------------------------------------

def _literal(c, digits, language):
    s = repr(float(c)) if digits is None else f"{float(c):.{int(digits)}g}"
    if language in ("c", "st"):
        mant, _, exp = s.partition("e")
        if "." not in mant:
            mant += ".0"
        s = mant + (("E" if language == "st" else "e") + exp if exp else "")
    return s


def _poly_text(p):
    """``b0 + b1 q^-1 + ...`` with 6 significant digits, for comments."""
    out = []
    for i, c in enumerate(p):
        if c == 0:
            continue
        mag = f"{abs(c):.6g}"
        if i == 0:
            term = mag
        else:
            term = f"q^-{i}" if mag == "1" else f"{mag} q^-{i}"
        out.append(("-" if c < 0 else "+", term))
    if not out:
        return "0"
    return ("-" if out[0][0] == "-" else "") + out[0][1] + "".join(f" {sg} {t}" for sg, t in out[1:])


class _Program:
    """A controller step as statements on named signals; rendered per language."""

    def __init__(self, co, incremental, limits):
        b, a = co.num, co.den
        self.co = co
        self.states = []            # state variables, initialised to 0
        self.temps = []             # current-sample variables other than u
        self.body = []              # ("sum", target, [(coef, name)], base) | ("clamp", name, lo, hi)
        self.shifts = []            # (dst, src), in execution order
        m = co.n_int if incremental else 0
        d = remove_unit_roots(a, m) if m else a
        self.form = "velocity" if m else "direct"
        self.reduced_den = d
        nb = b.size
        e_hist = [f"e_{i}" for i in range(1, nb)]
        self.states += e_hist
        e_terms = [(b[0], "e")] + [(b[i], f"e_{i}") for i in range(1, nb)]
        # the signal of the filter num/d: du (d2u, ...) in velocity form; u in the direct form, or the
        # unclamped w when the direct form is clamped (its state stays unclamped)
        inner = "du" if m == 1 else f"d{m}u" if m else ("w" if limits is not None else "u")
        # the filter b/d, in direct form I, on signal `inner`
        w_hist = [f"{inner}_{j}" for j in range(1, d.size)]
        self.states += [h for h in w_hist]
        terms = e_terms + [(-d[j], f"{inner}_{j}") for j in range(1, d.size)]
        if inner != "u":
            self.temps.append(inner)
        self.body.append(("sum", inner, terms, None))
        # integrators: x_{k-1}(t) = x_{k-1}(t-1) + x_k(t), from x_m = inner down to x_0 = u
        levels = [inner] + [f"d{k}u" if k > 1 else "du" for k in range(m - 1, 0, -1)] + (["u"] if m else [])
        for k in range(1, len(levels)):
            tgt, src = levels[k], levels[k - 1]
            if tgt != "u":
                self.temps.append(tgt)
            self.states.append(f"{tgt}_1")
            self.body.append(("sum", tgt, [(1.0, src)], f"{tgt}_1"))
        if inner == "w":
            self.body.append(("sum", "u", [(1.0, "w")], None))
        if limits is not None:
            self.body.append(("clamp", "u", limits[0], limits[1]))
        # shifts: oldest first
        self.shifts += [(f"e_{i}", f"e_{i - 1}" if i > 1 else "e") for i in range(nb - 1, 0, -1)]
        self.shifts += [(f"{inner}_{j}", f"{inner}_{j - 1}" if j > 1 else inner) for j in range(d.size - 1, 0, -1)]
        self.shifts += [(f"{t}_1", t) for t in levels[1:]]
        self.limits = limits

    @staticmethod
    def expr(terms, base, ref, lit, mul="*"):
        """``base + sum c * name`` with signs pulled out and zero terms dropped."""
        parts = [] if base is None else [("+", ref(base))]
        for c, name in terms:
            if c == 0:
                continue
            t = ref(name) if abs(c) == 1 else f"{lit(abs(c))}{mul}{ref(name)}"
            parts.append(("-" if c < 0 else "+", t))
        if not parts:
            return lit(0.0)
        return ("-" if parts[0][0] == "-" else "") + parts[0][1] + "".join(f" {sg} {t}" for sg, t in parts[1:])

    def statements(self, ref, lit, mul, assign, clamp):
        """The body as lines: ``assign(target, expression)`` per sum, ``clamp(v, lo, hi)`` (a list) per limit."""
        out = []
        for st in self.body:
            if st[0] == "sum":
                _, tgt, terms, base = st
                out.append(assign(tgt, self.expr(terms, base, ref, lit, mul=mul)))
            else:
                _, v, lo, hi = st
                out += clamp(v, lit(lo), lit(hi))
        return out


def _describe(co, prog, Ts_text):
    ints = f"; {co.n_int} integrator(s)" if co.n_int else ""
    frac = f"({_poly_text(co.num)})" + ("" if co.den.size == 1 else f" / ({_poly_text(co.den)})")
    lines = [f"K(q^-1) = {frac}{ints}"]
    if prog.form == "velocity":
        d = prog.reduced_den
        lines.append("velocity form, the integrator kept exact: u(t) = u(t-1) + du(t)"
                     + ("" if co.n_int == 1 else f" (and {co.n_int - 1} more integration(s))")
                     + ("" if d.size == 1 else f", du = ({_poly_text(co.num)}) / ({_poly_text(d)}) e"))
    lines.append(f"u = K e with e = reference - measurement; {Ts_text}")
    if co.delay:
        lines.append(f"b_0 = 0 (delay {co.delay}): u(t) does not depend on e(t), so it can be computed before "
                     "e(t) is measured")
    return lines


def difference_equation(controller, language="text", *, name="controller", incremental=None, limits=None,
                        digits=None):
    """Code for the controller's difference equation ``u(t) = ...`` from past ``e`` and ``u``.

    Parameters
    ----------
    controller : control.TransferFunction, TuningResult, Coefficients or (num, den)
        As in :func:`coefficients`.
    language : {"text", "python", "c", "st"}
        ``"text"``: the equations; ``"python"``: a class with ``reset()`` and ``step(e) -> u``;
        ``"c"``: a state struct ``<name>_state``, ``<name>_init(&s)`` and ``<name>_step(&s, e)`` (C99);
        ``"st"``: an IEC 61131-3 Structured Text ``FUNCTION_BLOCK <name>`` with inputs ``e``, ``reset``
        and output ``u`` (LREAL).  Call ``step`` once per sample, in the order: measure, compute
        ``e``, step, apply ``u``.
    name : str
        Identifier of the generated function block / class / functions (a valid identifier).  For
        ``"st"`` it must not be, in any case, an IEC 61131-3 keyword, data type or standard function
        (block) name (``ddmrc.export.ST_RESERVED``, e.g. ``INT``, ``REAL``, ``END_IF``, ``VAR``, ``TON``), a
        type conversion (``INT_TO_REAL``) or a variable of the block (``e``, ``u``, ``reset``, ...).
    incremental : bool, optional
        Velocity form ``u(t) = u(t-1) + du(t)`` with ``du = (num / den') e`` and ``den = den' (1 -
        q^-1)^n_int``.  Default: True when the controller has integrators.  ``False`` writes the
        direct form I of ``num/den``.
    limits : (float, float), optional
        Clamp ``u`` to ``[lo, hi]``.  In velocity form the clamped value is what is integrated
        further (anti-windup); in the direct form only the output is clamped (the state is not).
    digits : int, optional
        Significant digits of the coefficients.  Default: all (the shortest decimal that gives the
        same double, so the code reproduces the controller exactly).

    Returns
    -------
    str
        The code (ends with a newline).

    Raises
    ------
    InputError
        For an unknown language, an invalid ``name``, ``incremental=True`` without integrators, bad
        ``limits`` or ``digits``, and the errors of :func:`coefficients`.

    Notes
    -----
    The controller of T (2.7), ``K(q^-1, rho) = beta^T(q^-1) rho``, written as the recursion of its
    transfer function; the code itself is not in T.  Direct form I (past inputs ``e_i = e(t-i)`` and
    past outputs ``u_j = u(t-j)`` as state) is exact for the low orders of T's examples; for high
    orders (e.g. FIR 1500, Laguerre 30 of T §2.5) the code is long and, for Laguerre, the expanded
    denominator is ill-conditioned: use :meth:`ddmrc.structures.Structure.realization` instead.
    Without ``limits`` the generated code reproduces ``scipy.signal.lfilter(num, den, e)`` from
    zero initial conditions to rounding (tested in ``tests/test_export.py`` by running the Python
    code, compiling the C code, and interpreting the Structured Text).

    Examples
    --------
    >>> import ddmrc
    >>> K = ddmrc.structures.integral(1, Ts=0.05).controller([0.5, -0.3])
    >>> print(difference_equation(K), end="")
    K(q^-1) = (0.5 - 0.3 q^-1) / (1 - q^-1); 1 integrator(s)
    velocity form, the integrator kept exact: u(t) = u(t-1) + du(t)
    u = K e with e = reference - measurement; Ts = 0.05 s
    du(t) = 0.5 e(t) - 0.3 e(t-1)
    u(t) = u(t-1) + du(t)
    """
    if not isinstance(language, str) or language.lower() not in LANGUAGES:
        raise InputError(f"`language` must be one of {LANGUAGES}, got {language!r}.")
    language = language.lower()
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or keyword.iskeyword(name) \
            or "__" in name or name.endswith("_"):
        raise InputError(f"`name` must be an identifier (a letter, then letters, digits or single underscores), "
                         f"got {name!r}.")
    if language == "st":
        why = _st_reserved(name)
        if why:
            raise InputError(f"`name` = {name!r} is {why}: a PLC rejects FUNCTION_BLOCK {name} (Structured Text is "
                             f"case insensitive: every spelling of {name.upper()!r} is reserved). Pick another name, "
                             f"e.g. name={name + '_ctrl'!r}.")
    if digits is not None and (isinstance(digits, bool) or int(digits) != digits or not 1 <= digits <= 17):
        raise InputError(f"`digits` must be an integer from 1 to 17 (or None for exact), got {digits!r}.")
    co = coefficients(controller)
    if incremental is None:
        incremental = co.n_int > 0
    elif incremental and co.n_int == 0:
        raise InputError("incremental=True needs a controller with an integrator (a root of the denominator at "
                         "q = 1); this one has none. Leave incremental=None.")
    if limits is not None:
        try:
            lo, hi = (float(x) for x in limits)
        except (TypeError, ValueError):
            raise InputError(f"`limits` must be a pair (lo, hi) of numbers, got {limits!r}.") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InputError(f"`limits` must satisfy lo < hi (finite), got {limits!r}.")
        limits = (lo, hi)
    prog = _Program(co, bool(incremental), limits)
    if language == "st":
        clash = [v for v in ["e", "reset", "u"] + prog.states + prog.temps if v.upper() == name.upper()]
        if clash:
            raise InputError(f"`name` = {name!r} is also a variable of the generated function block ({clash[0]!r}; "
                             "ST names are case insensitive). Pick another name, e.g. "
                             f"name={name + '_ctrl'!r}.")
    Ts_text = f"Ts = {co.Ts:g} s" if co.Ts is not None else "Ts unspecified"
    desc = _describe(co, prog, Ts_text)
    return {"text": _render_text, "python": _render_python, "c": _render_c, "st": _render_st}[language](
        prog, desc, name, digits)


def _text_ref(n):
    if n == "e":
        return "e(t)"
    base, _, lag = n.rpartition("_")
    if base and lag.isdigit():
        return f"{base}(t-{lag})"
    return f"{n}(t)"


def _render_text(prog, desc, name, digits):
    lit = lambda c: _literal(c, digits, "text")  # noqa: E731
    out = list(desc)
    out += prog.statements(_text_ref, lit, " ", lambda t, x: f"{_text_ref(t)} = {x}",
                           lambda v, lo, hi: [f"{_text_ref(v)} = min(max({_text_ref(v)}, {lo}), {hi})"])
    return "\n".join(out) + "\n"


def _render_python(prog, desc, name, digits):
    lit = lambda c: _literal(c, digits, "python")  # noqa: E731
    local = set(prog.temps) | {"u", "e"}
    ref = lambda n: n if n in local else f"self.{n}"  # noqa: E731
    cls = "".join(p[:1].upper() + p[1:] for p in name.split("_"))
    doc = "\n    ".join(desc)
    out = [f"class {cls}:", f'    """{doc}', "", "    Generated by ddmrc.export.difference_equation.", '    """', "",
           "    def __init__(self):", "        self.reset()", "", "    def reset(self):",
           '        """Zero the state (the controller at rest)."""']
    out += [f"        self.{s} = 0.0" for s in prog.states] or ["        pass"]
    out += ["", "    def step(self, e):",
            '        """One sample: the control error e(t) -> the control signal u(t)."""']
    out += prog.statements(ref, lit, " * ", lambda t, x: f"        {t} = {x}",
                           lambda v, lo, hi: [f"        {v} = min(max({v}, {lo}), {hi})"])
    out += [f"        self.{d} = {ref(s)}" for d, s in prog.shifts]
    out.append("        return u")
    return "\n".join(out) + "\n"


def _render_c(prog, desc, name, digits):
    lit = lambda c: _literal(c, digits, "c")  # noqa: E731
    local = set(prog.temps) | {"u", "e"}
    ref = lambda n: n if n in local else f"s->{n}"  # noqa: E731
    out = ["/* " + desc[0]] + [" * " + d for d in desc[1:]]
    out += [f" * Call {name}_init(&s) once, then u = {name}_step(&s, e) once per sample.",
            " * Generated by ddmrc.export.difference_equation. */", "typedef struct {"]
    out += [f"    double {s};" for s in prog.states] or ["    char unused;   /* no state: a static gain */"]
    out += [f"}} {name}_state;", "", f"void {name}_init({name}_state *s)", "{"]
    out += [f"    s->{st} = 0.0;" for st in prog.states] or ["    (void)s;"]
    out += ["}", "", f"double {name}_step({name}_state *s, double e)", "{"]
    out += ["    double " + ", ".join(prog.temps + ["u"]) + ";"]
    if not prog.states:
        out.append("    (void)s;")
    out += prog.statements(ref, lit, " * ", lambda t, x: f"    {t} = {x};",
                           lambda v, lo, hi: [f"    if ({v} > {hi}) {v} = {hi};",
                                              f"    else if ({v} < {lo}) {v} = {lo};"])
    out += [f"    s->{d} = {ref(s)};" for d, s in prog.shifts]
    out += ["    return u;", "}"]
    return "\n".join(out) + "\n"


def _render_st(prog, desc, name, digits):
    lit = lambda c: _literal(c, digits, "st")  # noqa: E731
    ref = lambda n: n  # noqa: E731
    out = ["(* " + desc[0]] + ["   " + d for d in desc[1:]]
    out += ["   Call once per sample. Generated by ddmrc.export.difference_equation. *)",
            f"FUNCTION_BLOCK {name}", "VAR_INPUT",
            "    e : LREAL;       (* control error: reference - measurement *)",
            "    reset : BOOL;    (* TRUE: clear the state; u = 0 *)", "END_VAR", "VAR_OUTPUT",
            "    u : LREAL;       (* control signal *)", "END_VAR", "VAR"]
    out += [f"    {s} : LREAL := 0.0;" for s in prog.states]
    out += [f"    {t} : LREAL;" for t in prog.temps]
    out += ["END_VAR", "", "IF reset THEN"]
    out += [f"    {s} := 0.0;" for s in prog.states] + ["    u := 0.0;", "ELSE"]
    out += prog.statements(ref, lit, " * ", lambda t, x: f"    {t} := {x};",
                           lambda v, lo, hi: [f"    IF {v} > {hi} THEN", f"        {v} := {hi};",
                                              f"    ELSIF {v} < {lo} THEN", f"        {v} := {lo};", "    END_IF;"])
    out += [f"    {d} := {s};" for d, s in prog.shifts]
    out += ["END_IF;", "END_FUNCTION_BLOCK"]
    return "\n".join(out) + "\n"

"""Measured data sets: :class:`Experiment`.

An experiment holds the signals of one of the two tuning schemes of T §2.2:

* open loop (T Fig 2.1): the plant input is the excitation ``r`` and ``y = G r + v``;
* closed loop (T Fig 2.2): ``r`` is added to the controller output ``u1`` and the plant input is
  ``u2 = u1 + r``; ``y = G u2 + v``.  The stabilising controller need not be known.

Periodic data (assumption A5) declare their ``period``: the record is then a whole number of
periods in periodic steady state (transients removed), and every estimator works on the
period averages (which loses nothing, T §2.4.4, and divides the work by the number of periods).

Measured data in a CSV file are read with :meth:`Experiment.from_csv` (or :func:`read_csv` for the
columns alone), which checks what a logged file typically gets wrong (names, gaps, timestamps,
period, transient) and names the fix in each error.
"""

import csv
import difflib
import io
import numbers
import os
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .exceptions import InputError, InputTypeError

__all__ = ["Experiment", "read_csv", "TransientWarning"]


class TransientWarning(UserWarning):
    """The first period of a periodic record differs from the others: probably a transient.

    Issued by :meth:`Experiment.from_csv`.

    Notes
    -----
    T assumption A5 and §2.4.4: periodic data must be in steady state (the transient removed), or
    the period averages and the exact correlations (2.45) are biased.
    """


#: Largest (and inverse of the smallest nonzero) signal magnitude accepted: the estimators form products of up
#: to four samples (a criterion is a sum of squared correlations), which must stay within double precision
#: (about 1e-308 to 1e308).
SCALE_LIMIT = 1e60


def _signal(x, name, N=None):
    """``x`` as a new read-only 1-D float array, checked (type, shape, length, finite, real, scale)."""
    if x is None:
        return None
    if isinstance(x, (str, bytes)):
        raise InputTypeError(f"`{name}` is a {type(x).__name__} ({x[:40]!r}); give its samples as an array of numbers "
                             "(a numpy array or a list of floats). To read a CSV file, use Experiment.from_csv(path).")
    try:
        a = np.array(x)                             # always a copy: later changes of the caller's array change nothing
    except (TypeError, ValueError) as err:
        raise InputTypeError(f"`{name}` must be an array of numbers, one sample per time step; numpy cannot make "
                             f"an array of the {type(x).__name__} given ({err}).") from None
    if a.dtype.kind == "c":
        imag = np.abs(a.imag)
        if imag.size and imag.max() > 1e-12 * max(float(np.abs(a).max()), 1e-300):
            i = int(np.argmax(imag))
            raise InputError(f"`{name}` is complex (imaginary part up to {imag.max():.3g}, at sample {i}): an "
                             "experiment holds real, measured signals. If the imaginary part is rounding (e.g. from "
                             f"an inverse FFT), pass np.real({name}); otherwise check which signal this is.")
        a = a.real
    if a.dtype.kind not in "biuf":
        try:
            a = a.astype(float)
        except (TypeError, ValueError):
            raise InputTypeError(f"`{name}` must be an array of numbers, one sample per time step; it holds "
                                 f"{a.dtype.name} values (e.g. {a.ravel()[:1].tolist()}). Convert them to floats "
                                 "first (text read from a file: Experiment.from_csv does it).") from None
    a = np.ascontiguousarray(a, dtype=float)        # no second copy of a float array
    if a.ndim > 1:
        a = np.squeeze(a)
    if a.ndim != 1:
        raise InputError(f"`{name}` must be a 1-D signal (one sample per time step), got shape {np.shape(x)}.")
    if N is not None and a.size != N:
        raise InputError(f"`{name}` has {a.size} samples but `r` has {N}; all signals of an experiment "
                         "must cover the same samples.")
    bad = ~np.isfinite(a)
    if bad.any():
        raise InputError(f"`{name}` contains NaN or inf (first at samples {np.flatnonzero(bad)[:5].tolist()}); "
                         "remove or interpolate those samples before building the Experiment.")
    peak = float(np.max(np.abs(a))) if a.size else 0.0
    if peak > SCALE_LIMIT or 0 < peak < 1 / SCALE_LIMIT:
        raise InputError(f"`{name}` reaches {peak:.3g} in magnitude: the estimators form products of up to four "
                         f"samples, which {'overflow' if peak > 1 else 'underflow'} double precision for signals "
                         f"outside 1e-60 .. 1e60. Express `{name}` in other units (multiply it by a power of ten): "
                         "with `r`, `u1`, `u2` divided by s_u and `y` by s_y, the controller for the original units "
                         "is K = K_scaled * s_u / s_y.")
    a.setflags(write=False)
    return a


def _read_only(a):
    a.setflags(write=False)
    return a


def _check_Ts(Ts):
    """``Ts`` as a positive float (InputTypeError for a non-number, InputError for a bad value)."""
    if isinstance(Ts, np.ndarray) and Ts.ndim == 0:
        Ts = Ts[()]
    if isinstance(Ts, (bool, np.bool_)) or not isinstance(Ts, (numbers.Real, np.floating, np.integer)):
        hint = f" (e.g. Ts={float(Ts)!r})" if isinstance(Ts, str) and _is_float(Ts) else ""
        raise InputTypeError(f"`Ts` must be a number of seconds (a float), got {type(Ts).__name__} {Ts!r}{hint}.")
    if not np.isfinite(Ts) or Ts <= 0:
        raise InputError(f"`Ts` must be a positive sampling time, got {Ts!r}.")
    return float(Ts)


def _is_float(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def _check_period(period):
    """``period`` as an int >= 3, or None."""
    if period is None:
        return None
    if isinstance(period, np.ndarray) and period.ndim == 0:
        period = period[()]
    if (isinstance(period, (bool, np.bool_)) or not isinstance(period, (numbers.Real, np.floating, np.integer))
            or not np.isfinite(period) or int(period) != period):
        raise InputError(f"`period` must be an integer number of samples, got {period!r}.")
    period = int(period)
    if period < 3:
        raise InputError(f"`period` must be at least 3 samples, got {period}.")
    return period


def _not_periodic(x, P, label, offset=0):
    """Why ``x`` does not repeat with period ``P`` (``None`` if it does, or if it holds one period only).

    The one check of periodicity, for :class:`Experiment` and :meth:`Experiment.from_csv` (``label`` names the
    signal, ``offset`` is the index of sample 0 in the file).
    """
    N = x.size
    if N // P < 2:
        return None
    R = x.reshape(-1, P)
    tol = 1e-9 * float(np.max(np.abs(x)))
    diff = np.max(np.abs(R - R[0]), axis=1)
    if diff.max() <= tol:
        return None
    k = int(np.argmax(diff > tol))
    found = _find_period(x, N // 2)
    hint = (f" `r` repeats every {found} samples: period={found}?" if found is not None else
            " `r` does not repeat within the record: for non-periodic data leave `period` out.")
    return (f"{label} is not periodic with period {P}: period {k} (samples {offset + k * P}:{offset + (k + 1) * P}) "
            f"differs from the first by up to {diff[k]:.3g}.{hint}")


# --- CSV files -------------------------------------------------------------------------------------------------

_DELIMITERS = (",", ";", "\t")


class _Table:
    """The cells of a delimited text file: column names, rows of strings and their file line numbers."""

    def __init__(self, names, rows, lines, source, decimal):
        self.names = names
        self.rows = rows
        self.lines = np.asarray(lines, dtype=int)
        self.source = source
        self.decimal = decimal

    def __len__(self):
        return len(self.rows)

    def require(self, name, arg):
        """Check that column ``name`` exists (``arg`` is the argument that named it)."""
        if not isinstance(name, str):
            raise InputError(f"`{arg}` must be a column name (str), got {name!r}.")
        if name in self.names:
            return
        close = difflib.get_close_matches(name, self.names, n=1, cutoff=0.5)
        close += [c for c in self.names if c.strip().lower() == name.strip().lower() and c not in close]
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise InputError(f"{self.source} has no column {name!r} (asked for by `{arg}`); its columns are "
                         f"{self.names}.{hint} Pass {arg}='<column name>'.")

    def column(self, name):
        """Column ``name`` as floats; empty cells become NaN; text raises with the line and the column."""
        j = self.names.index(name)
        cells = [row[j].strip() for row in self.rows]
        if self.decimal != ".":
            cells = [c.replace(self.decimal, ".") for c in cells]
        try:
            return np.array(cells, dtype=float)
        except ValueError:
            pass
        out = np.empty(len(cells))
        for i, c in enumerate(cells):
            if c == "":
                out[i] = np.nan
                continue
            try:
                out[i] = float(c)
            except ValueError:
                hint = ""
                if "," in c and self.decimal == ".":
                    hint = " (a decimal comma? pass decimal=',')"
                raise InputError(f"{self.source}, line {self.lines[i]} (sample {i}), column {name!r}: "
                                 f"{self.rows[i][j].strip()!r} is not a number{hint}. Fix or remove that line, or "
                                 "mark a missing value by leaving the cell empty.") from None
        return out


def _split(line, delimiter):
    if delimiter is None:                   # whitespace-separated
        return line.split()
    return next(csv.reader([line], delimiter=delimiter, skipinitialspace=True))


def _read_table(path, delimiter=None, decimal=".", comments="#", names=None):
    """Parse a delimited text file into a :class:`_Table` (no conversion to numbers yet)."""
    if decimal not in (".", ","):
        raise InputError(f"`decimal` must be '.' or ',', got {decimal!r}.")
    if delimiter is not None and (not isinstance(delimiter, str) or len(delimiter) != 1):
        raise InputError(f"`delimiter` must be one character (e.g. ',', ';' or '\\t') or None, got {delimiter!r}.")
    if hasattr(path, "read"):
        text, source = path.read(), "the CSV data"
    else:
        source = os.fspath(path)
        if not os.path.isfile(source):
            raise FileNotFoundError(f"no file {source!r} (working directory {os.getcwd()!r}).")
        with open(source, encoding="utf-8-sig", newline="") as f:
            text = f.read()
        source = f"{os.path.basename(source)!r}"
    content = []                            # (line number, text)
    for n, raw in enumerate(io.StringIO(text), start=1):
        line = raw.rstrip("\r\n")
        if not line.strip() or (comments and line.lstrip().startswith(comments)):
            continue
        content.append((n, line))
    if not content:
        raise InputError(f"{source} has no data lines (only blank or comment lines).")
    if delimiter is None:
        # the candidate that splits the first line into the most fields (quotes respected, so that quoted
        # decimal commas in a comma-separated file do not count)
        first = content[0][1]
        counts = {d: len(_split(first, d)) for d in _DELIMITERS}
        best = max(counts, key=counts.get)
        delimiter = best if counts[best] > 1 else None
    if names is None:
        header_line, header = content[0][0], [c.strip() for c in _split(content[0][1], delimiter)]
        content = content[1:]
        numeric = 0
        for c in header:
            try:
                float(c.replace(decimal, "."))
                numeric += 1
            except ValueError:
                pass
        if numeric == len(header):
            raise InputError(f"{source}: the first line (line {header_line}) holds numbers, not column names. "
                             "Add a header line (e.g. 't,r,u,y') or pass names=[...].")
    else:
        header = [str(c).strip() for c in names]
    while header and header[-1] == "":      # a trailing delimiter on every line
        header = header[:-1]
    if any(c == "" for c in header):
        raise InputError(f"{source}: the header has an empty column name ({header}); name every column.")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise InputError(f"{source}: the column names {dup} appear more than once in the header {header}.")
    n = len(header)
    rows, lines = [], []
    for ln, line in content:
        cells = _split(line, delimiter)
        while len(cells) > n and cells[-1].strip() == "":
            cells = cells[:-1]
        if len(cells) != n:
            hint = ("Fix that line (a missing or extra delimiter?), or pass delimiter= if it was guessed wrong "
                    f"(it was {delimiter!r}).")
            if delimiter == "," and decimal == ",":
                hint = ("With delimiter=',' and decimal=',', every number with a decimal comma must be quoted "
                        "(\"1,5\"); an unquoted one splits into two fields. Quote them, or save the file with "
                        "another delimiter (e.g. ';') and pass delimiter=';'.")
            elif delimiter == "," and len(cells) > n:
                hint += (" If the numbers have decimal commas, pass decimal=',' and quote them (\"1,5\"), or use "
                         "another delimiter.")
            raise InputError(f"{source}, line {ln}: {len(cells)} fields where the header has {n} ({header}). {hint}")
        rows.append(cells)
        lines.append(ln)
    if not rows:
        raise InputError(f"{source} has a header but no data lines.")
    return _Table(header, rows, lines, source, decimal)


def read_csv(path, *, columns=None, delimiter=None, decimal=".", comments="#", names=None):
    """Read numeric columns of a delimited text file into 1-D arrays (no pandas needed).

    Parameters
    ----------
    path : str, path-like or file-like
        The file (UTF-8, a byte-order mark is ignored), or an open text stream.
    columns : sequence of str, optional
        Columns to convert (default: all).  Other columns may hold text.
    delimiter : str, optional
        Field separator.  Default: guessed from the header line among ``','``, ``';'`` and tab (the
        one that splits it into the most fields, quotes respected); whitespace if none of them occurs.
    decimal : {".", ","}
        Decimal separator of the numbers.  With ``","`` and the delimiter ``','`` the numbers must be
        quoted (``"1,5"``, as spreadsheets write them); another delimiter (e.g. ``';'``) needs no quotes.
    comments : str or None
        Lines starting with this string are skipped (default ``"#"``).
    names : sequence of str, optional
        Column names for a file without a header line.

    Returns
    -------
    dict of str to numpy.ndarray
        One float array per column, in file order.  Empty cells are NaN.

    Raises
    ------
    InputError
        On a missing header, duplicate or empty column names, lines with the wrong number of fields,
        a cell that is not a number (the message names its line and column), or an unknown column.
    FileNotFoundError
        If ``path`` does not exist.

    Notes
    -----
    Not in T: a convenience for measured data.  :meth:`Experiment.from_csv` builds an experiment
    from the columns and checks them further.

    Examples
    --------
    >>> import io
    >>> d = read_csv(io.StringIO("# logged 2026-01-05\\nt;y\\n0,0;1,5\\n0,1;2,5\\n"), decimal=",")
    >>> d["y"]
    array([1.5, 2.5])
    """
    table = _read_table(path, delimiter, decimal, comments, names)
    cols = table.names if columns is None else list(columns)
    for c in cols:
        table.require(c, "columns")
    return {c: table.column(c) for c in cols}


def _index_list(idx, limit=5):
    idx = np.asarray(idx)
    s = ", ".join(str(int(i)) for i in idx[:limit])
    return s + (f", ... ({idx.size} in all)" if idx.size > limit else "")


def _find_period(x, pmax):
    """Smallest p in [2, pmax] with x(t + p) = x(t) for all t, or None."""
    N = x.size
    tol = 1e-9 * float(np.max(np.abs(x)))
    m = min(64, N // 2)
    if pmax < 2 or m < 2:
        return None
    win = np.lib.stride_tricks.sliding_window_view(x, m)[2: pmax + 1]
    for p in np.flatnonzero(np.all(np.abs(win - x[:m]) <= tol, axis=1)) + 2:
        if np.all(np.abs(x[p:] - x[:-p]) <= tol):
            return int(p)
    return None


def _transient_ratio(x, P):
    """How much more the first period deviates from the median period than the other periods do."""
    X = x.reshape(-1, P)
    if X.shape[0] < 3:
        return None
    med = np.median(X, axis=0)
    d = np.sqrt(np.mean((X - med) ** 2, axis=1))
    ref = np.median(d[1:])
    scale = max(float(np.sqrt(np.mean(x ** 2))), 1e-300)
    if d[0] <= 1e-9 * scale:
        return 0.0
    return np.inf if ref == 0 else float(d[0] / ref)


@dataclass(frozen=True, eq=False)
class Experiment:
    """Data of one open-loop or closed-loop experiment, validated on construction.

    Parameters
    ----------
    r : array_like
        Excitation signal (the reference of T Fig 2.1 / the signal added at the plant input in
        T Fig 2.2).
    y : array_like
        Measured plant output.
    u1, u2 : array_like, optional
        Closed-loop data: controller output ``u1`` and plant input ``u2 = u1 + r``.  Give either
        or both (the missing one is completed from ``u2 = u1 + r``); leave both out for open-loop
        data (``u = r``).
    Ts : float
        Sampling time in seconds.
    period : int, optional
        Period ``Np`` of periodic data: ``len(r)`` must be a whole number of periods and the
        data must be in periodic steady state.
    info : dict, optional
        Free-form metadata (e.g. the file a record came from, the plant's settings); not used by
        any estimator.

    Raises
    ------
    InputError
        On signals of different lengths, NaN or inf, complex values, magnitudes beyond ``1e60`` (or
        nonzero ones below ``1e-60``), a non-integer period, a record that is not a whole number of
        periods, an ``r`` that does not repeat with ``period``, an excitation that is identically
        zero (or constant, for periodic data), a ``y`` that is identically zero, or ``u2 != u1 + r``.
    InputTypeError
        If a signal is not an array of numbers (e.g. a string) or ``Ts`` is not a number.

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import Experiment, signals
    >>> r = signals.prbs(6, periods=4)
    >>> exp = Experiment(r, np.roll(r, 1), period=63)
    >>> exp.N, exp.n_periods, exp.closed_loop
    (252, 4, False)

    Notes
    -----
    The data of the tuning schemes of T §2.2: open loop (T Fig 2.1, ``y = G r + v``) or closed loop
    with any stabilising controller (T Fig 2.2, ``u2 = u1 + r``).  Periodic data (T §2.4.4, A5) give
    the exact correlations (2.45) and the periodic stability estimate (3.15)-(3.16).

    Non-periodic data are taken to start from rest (every signal zero before ``t = 0``, as the
    estimators filter them from zero initial conditions), so a constant nonzero ``r`` is a step at
    ``t = 0`` and excites the plant; only an ``r`` that is identically zero does not.  Periodic data
    are in steady state, where a constant ``r`` excites DC only: it is refused.

    The signals are copied and stored read-only, so changing the caller's arrays later changes
    nothing, and the cached period averages (:attr:`averaged`, :attr:`dft`) always belong to the
    stored signals.
    """

    r: np.ndarray
    y: np.ndarray
    u1: np.ndarray = None
    u2: np.ndarray = None
    Ts: float = 1.0
    period: int = None
    info: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        r = _signal(self.r, "r")
        if r.size < 2:
            raise InputError("`r` must have at least 2 samples.")
        N = r.size
        y = _signal(self.y, "y", N)
        u1 = _signal(self.u1, "u1", N)
        u2 = _signal(self.u2, "u2", N)
        if u1 is not None and u2 is None:
            u2 = u1 + r
        elif u2 is not None and u1 is None:
            u1 = u2 - r
        elif u1 is not None and u2 is not None:
            err = np.max(np.abs(u2 - u1 - r))
            if err > 1e-8 * max(np.max(np.abs(u2)), np.max(np.abs(r))):
                raise InputError(f"`u2` must equal `u1 + r` (T Fig 2.2); the largest mismatch is {err:.3g}. "
                                 "Pass only one of them, or check which signal is which.")
        Ts = _check_Ts(self.Ts)
        period = _check_period(self.period)
        if period is not None:
            if N % period:
                raise InputError(f"N = {N} samples is not a whole number of periods of {period} "
                                 f"(N/period = {N / period:.3f}); keep {N - N % period} samples "
                                 "(whole periods, after the transient).")
            msg = _not_periodic(r, period, "`r`")
            if msg:
                raise InputError(msg)
        if not np.any(r):
            raise InputError("`r` is identically zero: it does not excite the plant. Pass the excitation signal "
                             "(e.g. ddmrc.signals.prbs(...)).")
        if period is not None and np.ptp(r) == 0:
            raise InputError(f"`r` is constant: periodic data (period={period}) in steady state are then excited at "
                             "DC only, and the design needs the other lines (T assumption A6). Use a PRBS or a "
                             "multisine; a step from rest is non-periodic data (leave `period` out).")
        if not np.any(y):
            raise InputError("`y` is identically zero: the plant output carries no information about the plant, and "
                             "no controller can be tuned from it. Check that `y` is the measured output (the right "
                             "column or channel, the sensor's units), and that the record covers the response.")
        for x in (u1, u2):
            if x is not None:
                x.setflags(write=False)
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "u1", u1)
        object.__setattr__(self, "u2", u2)
        object.__setattr__(self, "Ts", Ts)
        object.__setattr__(self, "period", period)

    @classmethod
    def from_csv(cls, path, *, r="r", y="y", u1=None, u2=None, Ts=None, time=None, period=None, start=0, stop=None,
                 delimiter=None, decimal=".", comments="#", transient="warn", time_tolerance=0.01):
        """Build an experiment from the columns of a CSV file, with checks that name the fix.

        Parameters
        ----------
        path : str, path-like or file-like
            The file; read with :func:`read_csv` (header line required, ``#`` comment lines skipped).
        r, y : str
            Column names of the excitation and of the measured output.  In open loop the plant input
            is the excitation (T Fig 2.1): if the file has only the plant input, pass its name as ``r``.
        u1, u2 : str, optional
            Closed loop (T Fig 2.2): the columns of the controller output ``u1`` and/or of the plant
            input ``u2 = u1 + r``.
        Ts : float, optional
            Sampling time in seconds.  Give ``Ts`` or ``time`` (or both: they must agree).
        time : str, optional
            Column of time stamps in seconds; ``Ts`` is their mean step.  They must be increasing and
            uniformly spaced within ``time_tolerance * Ts``.
        period : int, optional
            Period ``Np`` of periodic data, in samples.  ``r`` must repeat with it, and the selected
            samples must be a whole number of periods.
        start, stop : int, optional
            Use the samples ``start:stop`` (0-based data rows, comment and header lines not counted),
            e.g. to drop the transient at the start or to keep data for a test.
        delimiter, decimal, comments
            As in :func:`read_csv`.
        transient : {"warn", "raise", "ignore"}
            What to do when the first period of ``y`` (or ``u1``, ``u2``) deviates from the median
            period more than three times as much as the other periods do: a transient, i.e. data not
            yet in periodic steady state (needs at least 3 periods).
        time_tolerance : float
            Allowed deviation of the time stamps from a uniform grid, as a fraction of ``Ts``.

        Returns
        -------
        Experiment
            With ``info`` holding ``source``, ``columns``, ``start``, ``stop`` and ``time`` (the
            selected time stamps, if any).

        Raises
        ------
        InputError
            A missing column (the message lists the columns found), a cell that is not a number
            (line and column), an empty, NaN or inf value in a used column (samples and lines), no
            sampling time, time stamps that are not increasing or not uniform, a ``Ts`` that
            contradicts them, a record that is not a whole number of periods, an ``r`` that does not
            repeat with ``period`` (the message gives the period it has, if any), a transient with
            ``transient="raise"``, and every check of :class:`Experiment`.
        FileNotFoundError
            If ``path`` does not exist.

        Warns
        -----
        TransientWarning
            With ``transient="warn"``, on a transient in the first period.

        Notes
        -----
        Not in T: the checks are those that the assumptions of T §2.2 (open- or closed-loop scheme,
        Fig 2.1, 2.2) and A5 (periodic steady state) imply for a logged file.

        Examples
        --------
        >>> import io
        >>> import numpy as np
        >>> from ddmrc import signals
        >>> r = signals.prbs(5, periods=3)
        >>> rows = [f"{0.1 * k:.1f},{a:g},{b:g}" for k, (a, b) in enumerate(zip(r, np.roll(r, 1)))]
        >>> text = "\\n".join(["t,r,y"] + rows)
        >>> Experiment.from_csv(io.StringIO(text), r="r", y="y", time="t", period=31)
        Experiment(open-loop, N=93, period=31 x 3, Ts=0.1)
        """
        if transient not in ("warn", "raise", "ignore"):
            raise InputError(f"`transient` must be 'warn', 'raise' or 'ignore', got {transient!r}.")
        if Ts is not None:
            Ts = _check_Ts(Ts)
        table = _read_table(path, delimiter, decimal, comments)
        wanted = {"r": r, "y": y, "u1": u1, "u2": u2, "time": time}
        wanted = {k: v for k, v in wanted.items() if v is not None}
        for arg, name in wanted.items():
            table.require(name, arg)
        used = list(wanted.values())
        for name in set(used):
            if used.count(name) > 1:
                args = [a for a, v in wanted.items() if v == name]
                raise InputError(f"the column {name!r} is given for {', '.join(f'`{a}`' for a in args)}; each "
                                 "signal needs its own column.")
        n_rows = len(table)
        for arg, v in (("start", start), ("stop", stop)):
            if v is not None and (isinstance(v, (bool, np.bool_)) or int(v) != v):
                raise InputError(f"`{arg}` must be an integer sample index, got {v!r}.")
        start = int(start)
        stop = n_rows if stop is None else int(stop)
        if not 0 <= start < stop <= n_rows:
            raise InputError(f"`start`={start} and `stop`={stop} must satisfy 0 <= start < stop <= {n_rows} "
                             f"(the number of data rows in {table.source}).")
        sel = slice(start, stop)
        lines = table.lines[sel]
        data = {}
        for arg, name in wanted.items():
            x = table.column(name)[sel]
            bad = np.flatnonzero(~np.isfinite(x))
            if bad.size:
                raise InputError(
                    f"column {name!r} (`{arg}`) has empty, NaN or inf values at samples "
                    f"{_index_list(bad + start)} (file lines {_index_list(lines[bad])}). ddmrc needs every sample: "
                    "fill the gap (e.g. interpolate, or for periodic data take the same sample of a neighbouring "
                    "period), or use a stretch without it (start=, stop=; whole periods for periodic data).")
            data[arg] = x
        N = stop - start
        # sampling time
        if time is not None:
            t = data["time"]
            if N < 2:
                raise InputError("at least 2 samples are needed to read the sampling time from `time`.")
            dt = np.diff(t)
            nonpos = np.flatnonzero(dt <= 0)
            if nonpos.size:
                i = nonpos[0]
                raise InputError(f"the time column {time!r} does not increase at sample {start + i + 1} (file line "
                                 f"{lines[i + 1]}: {t[i + 1]!r} after {t[i]!r}); sort the file or remove the "
                                 "repeated lines.")
            Ts_t = (t[-1] - t[0]) / (N - 1)
            dev = np.abs(dt - Ts_t)
            if dev.max() > time_tolerance * Ts_t:
                i = int(np.argmax(dev))
                raise InputError(
                    f"the time column {time!r} is not uniformly sampled: the step from sample {start + i} to "
                    f"{start + i + 1} (file lines {lines[i]}-{lines[i + 1]}) is {dt[i]:.6g} s where the mean step "
                    f"is {Ts_t:.6g} s ({dt[i] / Ts_t:.2f} samples; a missing or repeated sample?). ddmrc needs "
                    "equally spaced samples: fix the record, resample it onto a uniform grid, or use a stretch "
                    "without the gap (start=, stop=). If only the time stamps jitter, pass Ts= instead of time= "
                    "(or a larger time_tolerance).")
            Ts_t = float(f"{Ts_t:.12g}")            # remove the rounding of the printed time stamps
            if Ts is not None and abs(Ts - Ts_t) > time_tolerance * Ts_t:
                raise InputError(f"`Ts`={Ts!r} contradicts the time column {time!r}, whose mean step is "
                                 f"{Ts_t:.6g} s; give one of them.")
            Ts = Ts_t if Ts is None else Ts
        elif Ts is None:
            guess = [c for c in table.names if c.strip().lower() in ("t", "time", "time [s]", "t [s]", "time_s")]
            hint = f" ({guess[0]!r} looks like a time column: time={guess[0]!r})" if guess else ""
            raise InputError(f"give the sampling time: Ts=<seconds> or time='<column>'{hint}; the columns of "
                             f"{table.source} are {table.names}.")
        # period
        if period is not None:
            P = _check_period(period)
            x = data["r"]
            if N % P:
                found = _find_period(x, N // 2)
                hint = "" if found is None or found == P else f" `r` repeats every {found} samples."
                raise InputError(f"the {N} samples {start}:{stop} are not a whole number of periods of {P} "
                                 f"(N/period = {N / P:.3f}).{hint} Keep whole periods, e.g. "
                                 f"stop={start + (N // P) * P}" + (f" (or start={start + N % P})" if N // P else "")
                                 + ", or correct `period`.")
            if N // P >= 2:
                msg = _not_periodic(x, P, f"`r` (column {r!r})", offset=start)
                if msg:
                    raise InputError(msg)
                if transient != "ignore":
                    for arg in ("y", "u1", "u2"):
                        if arg not in data:
                            continue
                        ratio = _transient_ratio(data[arg], P)
                        if ratio is not None and ratio > 3:
                            msg = (f"the first period of `{arg}` (column {wanted[arg]!r}, samples {start}:{start + P}) "
                                   f"deviates from the median period {ratio:.3g} times as much as the other periods "
                                   "do: probably a transient (the data must be in periodic steady state, T "
                                   f"assumption A5). Drop it: start={start + P}.")
                            if transient == "raise":
                                raise InputError(msg)
                            warnings.warn(msg, TransientWarning, stacklevel=2)
        info = {"source": table.source, "columns": dict(wanted), "start": start, "stop": stop}
        if time is not None:
            info["time"] = data["time"]
        return cls(data["r"], data["y"], u1=data.get("u1"), u2=data.get("u2"), Ts=Ts, period=period, info=info)

    def segment(self, start=0, stop=None):
        """The samples ``start:stop`` as a new :class:`Experiment` (same ``Ts`` and ``period``).

        Use it to keep part of a record for a test on fresh data (T Chapter 4).  Arrays of length
        ``N`` in ``info`` are cut as well.

        Parameters
        ----------
        start, stop : int
            Sample indices (``stop=None``: to the end).

        Returns
        -------
        Experiment

        Raises
        ------
        InputError
            If the segment is empty or, for periodic data, not a whole number of periods.

        Notes
        -----
        Not in T.

        Examples
        --------
        >>> import numpy as np
        >>> from ddmrc import signals
        >>> r = signals.prbs(5, periods=4)
        >>> Experiment(r, np.roll(r, 1), period=31).segment(62)
        Experiment(open-loop, N=62, period=31 x 2, Ts=1.0)
        """
        for arg, v in (("start", start), ("stop", stop)):
            if v is not None and (isinstance(v, (bool, np.bool_)) or int(v) != v):
                raise InputError(f"`{arg}` must be an integer sample index, got {v!r}.")
        start, stop = int(start), self.N if stop is None else int(stop)
        if not 0 <= start < stop <= self.N:
            raise InputError(f"`start`={start} and `stop`={stop} must satisfy 0 <= start < stop <= N = {self.N}.")
        sel = slice(start, stop)
        info = {k: (v[sel] if isinstance(v, np.ndarray) and v.shape[:1] == (self.N,) else v)
                for k, v in self.info.items()}
        u1 = None if self.u1 is None else self.u1[sel]
        return Experiment(self.r[sel], self.y[sel], u1=u1, u2=None if u1 is None else self.u2[sel], Ts=self.Ts,
                          period=self.period, info=info)

    def __setstate__(self, state):
        # unpickled arrays (e.g. in a joblib worker) are writeable again: keep the signals read-only
        for key in ("r", "y", "u1", "u2"):
            if isinstance(state.get(key), np.ndarray):
                state[key].setflags(write=False)
        for key in ("averaged", "dft"):
            for a in state.get(key, {}).values():
                a.setflags(write=False)
        self.__dict__.update(state)

    @property
    def N(self):
        """Number of samples."""
        return self.r.size

    @property
    def closed_loop(self):
        """True for data from the closed-loop scheme of T Fig 2.2."""
        return self.u1 is not None

    @property
    def periodic(self):
        """True when a period was declared."""
        return self.period is not None

    @property
    def n_periods(self):
        """Number of periods ``n_p`` (None for non-periodic data)."""
        return None if self.period is None else self.N // self.period

    @property
    def u(self):
        """Plant input: ``r`` in open loop, ``u2`` in closed loop."""
        return self.u2 if self.closed_loop else self.r

    @cached_property
    def averaged(self):
        """Period averages as a dict of read-only one-period signals (``r``, ``y`` and ``u1``, ``u2`` if present).

        Raises
        ------
        InputError
            For non-periodic data.
        """
        if self.period is None:
            raise InputError("these data are not periodic; declare `period` when building the Experiment.")
        P = self.period
        out = {}
        for name in ("r", "y", "u1", "u2"):
            x = getattr(self, name)
            if x is not None:
                out[name] = _read_only(x.reshape(-1, P).mean(axis=0))
        return out

    @cached_property
    def dft(self):
        """DFTs of one averaged period: dict of read-only ``R``, ``Y`` (and ``U1``, ``U2``), all ``Np`` lines."""
        return {name.upper(): _read_only(np.fft.fft(x)) for name, x in self.averaged.items()}

    def __repr__(self):
        kind = "closed-loop" if self.closed_loop else "open-loop"
        per = f", period={self.period} x {self.n_periods}" if self.periodic else ""
        return f"Experiment({kind}, N={self.N}{per}, Ts={self.Ts})"

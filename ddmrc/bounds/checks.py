"""Argument checks shared by the finite-data bounds: each names the argument and the fix."""

import numpy as np

from ..data import Experiment
from ..exceptions import InputError, InputTypeError

__all__ = ["real_number", "integer_number", "decay_constants", "check_experiment"]


def real_number(x, name, *, low=None, high=None, low_open=False, high_open=False, hint=""):
    """``x`` as a finite float in a range, or an error that names ``name``.

    Parameters
    ----------
    x : float
        The value.
    name : str
        The argument's name (for the message).
    low, high : float, optional
        The range (None: unbounded).
    low_open, high_open : bool
        Whether the ends are excluded.
    hint : str
        Appended to the message of an out-of-range value.

    Returns
    -------
    float
        ``float(x)``.

    Raises
    ------
    InputTypeError
        If ``x`` is not a real number (booleans included).
    InputError
        If it is not finite or out of range.

    Notes
    -----
    Not in T: a library convention for the arguments of T §3.5's formulas.
    """
    if isinstance(x, (bool, np.bool_)):
        raise InputTypeError(f"`{name}` must be a real number, got {x!r}.")
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputTypeError(f"`{name}` must be a real number, got {type(x).__name__}.") from None
    if not np.isfinite(v):
        raise InputError(f"`{name}` must be finite, got {x!r}.")
    bad = ((low is not None and (v < low or (low_open and v == low)))
           or (high is not None and (v > high or (high_open and v == high))))
    if bad:
        if low is not None and high is not None:
            rng = "lie in " + ("(" if low_open else "[") + f"{low:g}, {high:g}" + (")" if high_open else "]")
        elif low is not None:
            rng = ("be > " if low_open else "be >= ") + f"{low:g}"
        else:
            rng = ("be < " if high_open else "be <= ") + f"{high:g}"
        raise InputError(f"`{name}` must {rng}, got {x!r}.{(' ' + hint) if hint else ''}")
    return v


def integer_number(x, name, low=1):
    """``x`` as an integer ``>= low``, or an :class:`~ddmrc.InputError` that names ``name``.

    Parameters
    ----------
    x : int
        The value.
    name : str
        The argument's name.
    low : int
        Smallest allowed value.

    Returns
    -------
    int
        ``int(x)``.

    Notes
    -----
    Not in T: a library convention (``Np``, ``n_p``, grid sizes).
    """
    if isinstance(x, (bool, np.bool_)) or int(x) != x or x < low:
        raise InputError(f"`{name}` must be an integer >= {low}, got {x!r}.")
    return int(x)


def decay_constants(A, gamma):
    """Check the decay constants of ``|d(k)| <= A gamma^k``: ``A >= 0`` and ``0 <= gamma < 1``.

    Parameters
    ----------
    A, gamma : float
        The constants.

    Returns
    -------
    A, gamma : float
        As floats.

    Notes
    -----
    The assumption on the impulse response of ``Delta`` in Theorems 3.6 and 3.7 (T §3.5).
    """
    A = real_number(A, "A", low=0.0, hint="A bounds |d(k)| <= A gamma^k.")
    gamma = real_number(gamma, "gamma", low=0.0, high=1.0, high_open=True,
                        hint="Theorems 3.6 and 3.7 need gamma < 1 (an exponentially decaying impulse response).")
    return A, gamma


def check_experiment(experiment, name="experiment"):
    """Refuse data the finite-data bounds do not cover: they need open-loop periodic data.

    Parameters
    ----------
    experiment : Experiment
        The data.
    name : str
        The argument's name.

    Returns
    -------
    None
        When the data are open-loop and periodic.

    Raises
    ------
    InputTypeError
        If ``experiment`` is not an :class:`~ddmrc.Experiment`.
    InputError
        If the data are not periodic, or are closed-loop data.

    Notes
    -----
    T §3.5 assumes a periodic excitation in periodic steady state (A5, A6) and the open-loop error (3.6).
    """
    if not isinstance(experiment, Experiment):
        raise InputTypeError(f"`{name}` must be a ddmrc.Experiment, got {type(experiment).__name__}.")
    if not experiment.periodic:
        raise InputError(f"`{name}` must be periodic data (declare `period`): the bounds of T §3.5 assume a periodic "
                         "excitation in periodic steady state (A5, A6).")
    if experiment.closed_loop:
        raise InputError(f"`{name}` holds closed-loop data; the finite-data bounds are implemented for the open-loop "
                         "error (3.6) eps_s = Ms r - K(rho)(1 - Ms) y only.")

"""Measured data sets: :class:`Experiment`.

An experiment holds the signals of one of the two tuning schemes of T §2.2:

* open loop (T Fig 2.1): the plant input is the excitation ``r`` and ``y = G r + v``;
* closed loop (T Fig 2.2): ``r`` is added to the controller output ``u1`` and the plant input is
  ``u2 = u1 + r``; ``y = G u2 + v``.  The stabilising controller need not be known.

Periodic data (assumption A5) declare their ``period``: the record is then a whole number of
periods in periodic steady state (transients removed), and every estimator works on the
period averages (which loses nothing, T §2.4.4, and divides the work by the number of periods).
"""

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .exceptions import InputError

__all__ = ["Experiment"]


def _signal(x, name, N=None):
    if x is None:
        return None
    a = np.asarray(x, dtype=float)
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
    return a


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

    Raises
    ------
    InputError
        On signals of different lengths, NaN or inf, a non-integer period or a record that is
        not a whole number of periods, a constant excitation, or ``u2 != u1 + r``.

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import Experiment, signals
    >>> r = signals.prbs(6, periods=4)
    >>> exp = Experiment(r, np.roll(r, 1), period=63)
    >>> exp.N, exp.n_periods, exp.closed_loop
    (252, 4, False)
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
            if err > 1e-8 * max(1.0, np.max(np.abs(u2))):
                raise InputError(f"`u2` must equal `u1 + r` (T Fig 2.2); the largest mismatch is {err:.3g}. "
                                 "Pass only one of them, or check which signal is which.")
        if not np.isfinite(self.Ts) or self.Ts <= 0:
            raise InputError(f"`Ts` must be a positive sampling time, got {self.Ts!r}.")
        period = self.period
        if period is not None:
            if isinstance(period, (bool, np.bool_)) or int(period) != period:
                raise InputError(f"`period` must be an integer number of samples, got {period!r}.")
            period = int(period)
            if period < 3:
                raise InputError(f"`period` must be at least 3 samples, got {period}.")
            if N % period:
                raise InputError(f"N = {N} samples is not a whole number of periods of {period} "
                                 f"(N/period = {N / period:.3f}); keep {N - N % period} samples "
                                 "(whole periods, after the transient).")
        if np.ptp(r) == 0:
            raise InputError("`r` is constant: it does not excite the plant.")
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "u1", u1)
        object.__setattr__(self, "u2", u2)
        object.__setattr__(self, "Ts", float(self.Ts))
        object.__setattr__(self, "period", period)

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
        """Period averages as a dict of one-period signals (``r``, ``y`` and ``u1``, ``u2`` if present).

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
                out[name] = x.reshape(-1, P).mean(axis=0)
        return out

    @cached_property
    def dft(self):
        """DFTs of one averaged period: dict with ``R``, ``Y`` (and ``U1``, ``U2``), all ``Np`` lines."""
        return {name.upper(): np.fft.fft(x) for name, x in self.averaged.items()}

    def __repr__(self):
        kind = "closed-loop" if self.closed_loop else "open-loop"
        per = f", period={self.period} x {self.n_periods}" if self.periodic else ""
        return f"Experiment({kind}, N={self.N}{per}, Ts={self.Ts})"

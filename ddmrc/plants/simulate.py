"""One closed-loop (and one open-loop) stepping routine for every plant of the plant protocol.

The loop of T Fig 2.2 / 2.8, sample by sample: the controller acts on the tracking error,
``u1(t) = K (reference(t) - y(t))``, the excitation is added at the plant input, ``u2 = u1 + r``, and
the plant returns the next measurement, ``y(t+1) = plant.step(u2(t))`` (plus ``noise(t+1)`` if given).
:func:`~ddmrc.plants.closed_loop_experiment`, the FAMMDD experiments and the torsional setup's
experiments all run through :func:`closed_loop`.
"""

from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError
from .linear import step_filter

__all__ = ["closed_loop", "open_loop", "LoopRun"]


@dataclass
class LoopRun:
    """Outcome of :func:`closed_loop`.

    Attributes
    ----------
    y : ndarray
        Measured output ``y(0), y(1), ...`` (noise included); shorter than the run if it stopped.
    u : ndarray
        Controller output ``u1`` (the plant input is ``u1 + r``), as long as ``y``.
    stopped : int or None
        The sample at which ``|reference - y|`` first exceeded ``stop`` (the run ends there), or None.

    Notes
    -----
    Not in T: the signals of the closed-loop experiment of T Fig. 2.2 / 2.8.
    """

    y: np.ndarray
    u: np.ndarray
    stopped: object = None

    def __iter__(self):
        # y, u, steps = closed_loop(...): steps is the number of samples run to completion
        return iter((self.y, self.u, self.y.size if self.stopped is None else self.stopped))

    def __repr__(self):
        end = "complete" if self.stopped is None else f"stopped at sample {self.stopped}"
        return f"LoopRun({self.y.size} samples, {end})"


def _signal(x, n, name):
    if x is None:
        return None
    x = np.asarray(x, dtype=float)
    if x.shape != (n,):
        raise InputError(f"`{name}` must have {n} samples, got shape {x.shape}.")
    return x


def closed_loop(plant, controller, r=None, reference=None, *, n=None, noise=None, seed=None, stop=None):
    """Run the loop of T Fig 2.2 / 2.8 on ``plant``, one sample at a time, from :meth:`reset`.

    ``y(0) = plant.reset(seed) + noise(0)``; for ``t = 0, 1, ...``: ``u1(t) = K (reference(t) - y(t))``,
    ``y(t+1) = plant.step(u1(t) + r(t)) + noise(t+1)``.

    Parameters
    ----------
    plant : plant of the plant protocol
        Anything with ``reset(seed) -> y0`` and ``step(u) -> y`` (a :class:`~ddmrc.plants.LinearPlant`,
        a PyBullet plant).
    controller : control.TransferFunction, control.StateSpace or a filter with ``step``
        The controller ``K`` (:func:`~ddmrc.plants.linear.step_filter`); a filter is used as it is (and
        keeps its state).
    r : array_like, optional
        Excitation added at the plant input (default: none, ``u2 = u1``).
    reference : array_like, optional
        Reference of the loop (``alpha_d`` of T Fig 2.8; default 0).
    n : int, optional
        Number of samples, if neither ``r`` nor ``reference`` is given.
    noise : array_like, optional
        Added to every measurement (output noise ``v`` of T (2.1) for plants without their own).
    seed : int, SeedSequence or Generator, optional
        Passed to ``plant.reset``.
    stop : float, optional
        End the run at the first sample where ``|reference - y|`` exceeds ``stop`` or is not finite (an
        unstable loop; a safety limit; ``stop=numpy.inf`` stops at a non-finite measurement only).  The
        controller output of that sample is computed and returned.

    Returns
    -------
    LoopRun
        ``y``, ``u`` (the controller output ``u1``) and ``stopped``; unpacks as ``y, u, steps``.

    Raises
    ------
    InputError
        If the signals do not have the same length.

    Notes
    -----
    The closed-loop scheme of T §2.2.2 (Fig. 2.2) with the reference of T §2.5 (Fig. 2.8).
    """
    if n is None:
        given = [x for x in (r, reference, noise) if x is not None]
        if not given:
            raise InputError("give `r`, `reference` or the number of samples `n`.")
        n = np.asarray(given[0]).size
    n = int(n)
    r = _signal(r, n, "r")
    ref = _signal(reference, n, "reference")
    v = _signal(noise, n, "noise")
    if ref is None:
        ref = np.zeros(n)
    K = step_filter(controller, getattr(plant, "Ts", None))
    y = np.empty(n)
    u1 = np.empty(n)
    ym = plant.reset(seed)
    if v is not None:
        ym = ym + v[0]
    for t in range(n):
        y[t] = ym
        e = ref[t] - ym
        u1[t] = K.step(e)
        if stop is not None and not abs(e) <= stop:               # beyond the limit, or not finite
            return LoopRun(y[:t + 1], u1[:t + 1], t)
        if t + 1 < n:
            ym = plant.step(u1[t] if r is None else u1[t] + r[t])
            if v is not None:
                ym = ym + v[t + 1]
    return LoopRun(y, u1)


def open_loop(plant, u, *, seed=None):
    """Run ``plant`` with the input ``u`` (T Fig 2.1), from :meth:`reset`.

    Parameters
    ----------
    plant : plant of the plant protocol
        Anything with ``reset(seed) -> y0`` and ``step(u) -> y``.
    u : array_like
        Input samples.
    seed : int, SeedSequence or Generator, optional
        Passed to ``plant.reset``.

    Returns
    -------
    ndarray
        ``y(0) = plant.reset(seed)``, ``y(t+1) = plant.step(u(t))``; as long as ``u``.

    Notes
    -----
    The open-loop scheme of T §2.2.1 (Fig. 2.1).
    """
    u = np.asarray(u, dtype=float)
    y = np.empty(u.size)
    y[0] = plant.reset(seed)
    for t in range(u.size - 1):
        y[t + 1] = plant.step(u[t])
    return y

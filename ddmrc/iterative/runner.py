"""Closed-loop experiments of IFT on a plant: ``u = w - C_y y_m``, ``y_m = plant(u) + d``.

:class:`Runner` runs the normal and gradient experiments of every IFT scheme and counts them: a
:class:`~ddmrc.plants.LinearPlant` a whole signal at a time from its transfer functions, any other plant
of the plant protocol one sample at a time.
"""

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError, InputTypeError
from ..montecarlo import seed_sequence
from ..plants.linear import LinearPlant, LTIFilter
from ..plants.simulate import closed_loop
from ..polynomials import polyadd, polymul, roots_q, trim_q
from ..systems import qcoeffs

__all__ = []

#: Closed-loop poles and zeros of C within this distance of the unit circle count as on it: such a pole is
#: marginal in practice, and root finders on differently formed polynomials disagree about its side at the
#: 1e-9 level.
MARGIN = 1e-8


def check_plant(plant):
    """Refuse an object that does not follow the plant protocol (``Ts``, ``reset``, ``step``)."""
    if isinstance(plant, LinearPlant):
        return
    for attr in ("Ts", "reset", "step"):
        if not hasattr(plant, attr):
            raise InputTypeError(f"`plant` must follow the plant protocol (attributes Ts, reset(seed), step(u)); "
                                 f"{type(plant).__name__} has no `{attr}`.")


class Runner:
    """Runs closed-loop experiments ``u = w - C_y y_m``, ``y_m = plant(u) + d`` and counts them."""

    def __init__(self, plant, seed, y_limit):
        check_plant(plant)
        self.plant = plant
        self.linear = isinstance(plant, LinearPlant)
        self.g = qcoeffs(plant.G) if self.linear else None
        self.ss = seed_sequence(seed)
        self.count = 0
        self.y_limit = y_limit

    def run(self, w, cy, d=None, nominal=False):
        """Output and input, or None if the loop is unstable (linear plant) or diverged."""
        if not nominal:
            self.count += 1
            child = self.ss.spawn(1)[0]
        n = w.size
        by, ay = cy
        if self.linear:
            bg, ag = self.g
            c = polyadd(polymul(ag, ay), polymul(bg, by))
            c = trim_q(c)
            if c[0] == 0:
                raise InputError("the loop is not well posed (1 + C_y G has a zero q^0 coefficient).")
            r = roots_q(c)
            if r.size and np.max(np.abs(r)) >= 1 - MARGIN:
                return None
            quiet = nominal or self.plant.noise_std == 0
            e = np.zeros(n) if quiet else self.plant.noise(n, np.random.default_rng(child))
            if d is not None:
                e = e + d
            S_num = polymul(ag, ay)
            y = lfilter(polymul(bg, ay), c, w) + lfilter(S_num, c, e)
            u = lfilter(S_num, c, w) - lfilter(polymul(ag, by), c, e)
            return y, u
        if nominal:
            raise InputError("a noise-free evaluation needs a linear plant (ddmrc.plants.LinearPlant).")
        # The one sample-by-sample loop of ddmrc (plants.closed_loop) with K = C_y on -y and w at the plant input:
        # u = w - C_y y. A measurement beyond y_limit or not finite, or a floating-point error, aborts the run.
        dd = np.zeros(n) if d is None else d
        try:
            with np.errstate(all="raise"):
                run = closed_loop(self.plant, LTIFilter(by, ay), r=w, noise=dd, seed=child, stop=self.y_limit)
        except (OverflowError, FloatingPointError, ValueError):
            return None
        if run.stopped is not None:
            return None
        return run.y, run.u + w

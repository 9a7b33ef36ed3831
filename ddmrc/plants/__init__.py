"""Simulated plants and the experiments run on them.

All plants follow one protocol: ``Ts``, ``reset(seed=None) -> y0`` and ``step(u) -> y`` (one
sample, zero-order hold, measurement noise included).  :class:`LinearPlant` also carries its
transfer function for exact evaluation and simulates whole signals at once; every plant runs in
closed loop through :func:`ddmrc.plants.simulate.closed_loop`.

The PyBullet plants (:mod:`~ddmrc.plants.fammdd`, :mod:`~ddmrc.plants.torsional`, on the shared base
:mod:`~ddmrc.plants.pybullet_base`) need the optional dependency pybullet (``pip install ddmrc[robots]``);
they and the book's FAMMDD diagrams (:mod:`ddmrc.plants.fammdd_diagrams`) are loaded on first use
(PEP 562), so ``import ddmrc.plants`` imports neither pybullet nor the drawing tools.
"""

import importlib

from . import benchmarks, simulate
from .experiments import closed_loop_experiment, open_loop_experiment
from .linear import LinearPlant, LTIFilter, StateSpaceFilter, step_filter
from .simulate import LoopRun, closed_loop, open_loop

# Public name -> the submodule that defines it (loaded on first use).
_NAMES = {"TorsionalPlant": "torsional", "TorsionalParameters": "torsional", "PyBulletPlant": "pybullet_base"}
# Submodules reachable as attributes, loaded on first use.
_MODULES = ("fammdd", "fammdd_diagrams", "torsional", "pybullet_base")

__all__ = ["LinearPlant", "LTIFilter", "StateSpaceFilter", "step_filter", "open_loop_experiment",
           "closed_loop_experiment", "closed_loop", "open_loop", "LoopRun", "benchmarks", "simulate", "fammdd",
           "fammdd_diagrams", "torsional",
           "pybullet_base", "TorsionalPlant", "TorsionalParameters", "PyBulletPlant"]


def __getattr__(name):
    if name in _NAMES:
        value = getattr(importlib.import_module(f".{_NAMES[name]}", __name__), name)
    elif name in _MODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'ddmrc.plants' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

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

# Loaded on first use: name -> (submodule, attribute of it, or None for the submodule itself).
_LAZY = {"fammdd": ("fammdd", None), "fammdd_diagrams": ("fammdd_diagrams", None),
         "torsional": ("torsional", None), "pybullet_base": ("pybullet_base", None),
         "TorsionalPlant": ("torsional", "TorsionalPlant"), "TorsionalParameters": ("torsional", "TorsionalParameters"),
         "PyBulletPlant": ("pybullet_base", "PyBulletPlant")}

__all__ = ["LinearPlant", "LTIFilter", "StateSpaceFilter", "step_filter", "open_loop_experiment",
           "closed_loop_experiment", "closed_loop", "open_loop", "LoopRun", "benchmarks", "simulate", "fammdd",
           "fammdd_diagrams", "torsional", "pybullet_base", "TorsionalPlant", "TorsionalParameters", "PyBulletPlant"]


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module 'ddmrc.plants' has no attribute {name!r}")
    module, attribute = _LAZY[name]
    value = importlib.import_module(f".{module}", __name__)
    globals()[name] = value = value if attribute is None else getattr(value, attribute)
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

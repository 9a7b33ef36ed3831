"""ddmrc: non-iterative data-driven model reference control.

Tune a fixed-order, linearly parameterised controller ``K(rho) = beta^T rho`` from one experiment so
that the closed loop resembles a reference model ``M`` (K. van Heusden, *Non-Iterative Data-Driven
Model Reference Control*, EPFL 2010): the correlation approach against noise (:func:`cbt`) and a
convex H-infinity constraint that guarantees closed-loop stability (``delta_N``).

The public names are re-exported here; each is documented in its module.
"""

from . import (
               accuracy,
               bounds,
               correlation,
               data,
               evaluation,
               exceptions,
               export,
               identification,
               modelbased,
               montecarlo,
               plants,
               plotting,
               precision,
               report,
               results,
               signals,
               solve,
               stability,
               structures,
               systems,
               validation,
)
from .correlation import cbt
from .data import Experiment
from .eiv import eiv
from .exceptions import DDMRCError, InfeasibleError, InputError, InputTypeError, SolverError
from .identification import box_jenkins, inverse_controller, oe, pem
from .ift import IFTResult, ift
from .modelbased import fir_model, model_based
from .results import TuningResult
from .systems import qtf
from .validation import validate
from .vrft import vrft

__all__ = ["qtf", "Experiment", "cbt", "vrft", "TuningResult", "DDMRCError", "InfeasibleError", "InputError",
           "InputTypeError", "SolverError", "signals", "systems", "structures", "stability", "solve", "results",
           "evaluation", "montecarlo", "plotting", "exceptions", "plants", "correlation", "data", "bounds",
           "validate", "validation", "eiv", "pem", "inverse_controller", "box_jenkins", "oe", "model_based",
           "fir_model",
           "identification", "modelbased", "accuracy", "ift", "IFTResult", "report", "precision", "export"]

__version__ = "0.1.0"

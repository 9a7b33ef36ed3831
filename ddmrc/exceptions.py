"""Exceptions raised by ddmrc.

Every error raised on bad input names the argument that broke a rule and says what to try,
in the spirit of cvxpy's messages.  All exceptions derive from :class:`DDMRCError`; input errors
also derive from :class:`ValueError` or :class:`TypeError` so that generic handlers keep working.
"""

__all__ = ["DDMRCError", "InputError", "InputTypeError", "InfeasibleError", "SolverError"]


class DDMRCError(Exception):
    """Base class of every exception raised by ddmrc."""


class InputError(DDMRCError, ValueError):
    """An argument has a bad value (wrong length, NaN, not periodic, unstable model, ...)."""


class InputTypeError(DDMRCError, TypeError):
    """An argument has the wrong type."""


class InfeasibleError(DDMRCError):
    """The stability-constrained problem has no solution.

    Raised when no controller in the chosen structure meets the stability constraints
    ``|Delta-hat(e^{jw_k}, rho)| <= delta_N`` at the chosen frequencies (T (3.10), (3.16)).
    As T §3.6.1 shows, this usually means that the reference model (or ``Ms``) is
    inappropriate for the plant, or that ``delta_N`` is too small.
    """


class SolverError(DDMRCError):
    """The numerical solver failed (neither an optimum nor a certificate of infeasibility)."""

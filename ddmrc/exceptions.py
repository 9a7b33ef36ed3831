"""Exceptions raised by ddmrc.

Every error raised on bad input names the argument that broke a rule and says what to try,
in the spirit of cvxpy's messages.  All exceptions derive from :class:`DDMRCError`; input errors
also derive from :class:`ValueError` or :class:`TypeError` so that generic handlers keep working.
"""

__all__ = ["DDMRCError", "InputError", "InputTypeError", "InfeasibleError", "SolverError"]


class DDMRCError(Exception):
    """Base class of every exception raised by ddmrc.

    Catch it to handle any ddmrc failure; the subclasses say what went wrong.

    Notes
    -----
    Not in T: a library convention.  Input errors also derive from :class:`ValueError` or
    :class:`TypeError`, so handlers written for those keep working.
    """


class InputError(DDMRCError, ValueError):
    """An argument has a bad value (wrong length, NaN, not periodic, unstable model, ...).

    The message names the argument and says what to change.

    Notes
    -----
    Not in T.  Many of the checks enforce T's assumptions, and the message then cites them, e.g.
    a reference model that is not stable and strictly proper (T §2.1) or ``delta_N`` outside
    ``(0, 1)`` (Theorem 3.1).
    """


class InputTypeError(DDMRCError, TypeError):
    """An argument has the wrong type.

    The message names the argument, the type it got and the type it expects.

    Notes
    -----
    Not in T: a library convention (also a :class:`TypeError`).
    """


class InfeasibleError(DDMRCError):
    """The stability-constrained problem has no solution.

    Raised when no controller in the chosen structure meets the stability constraints
    ``|Delta-hat(e^{jw_k}, rho)| <= delta_N`` at the chosen frequencies.

    Notes
    -----
    The constraints are those of T (3.10) (spectral estimates) and (3.16) (periodic data).  As
    T §3.6.1 shows, infeasibility usually means that the reference model (or ``Ms``) is
    inappropriate for the plant, or that ``delta_N`` is too small.
    """


class SolverError(DDMRCError):
    """The numerical solver failed (neither an optimum nor a certificate of infeasibility).

    Notes
    -----
    Not in T: T states the problems (the SOCP (3.16), the circulant LMI (3.26)) but not how a solver
    may fail on them.  The message says which problem failed, with the solver's status, and what to
    try (another solver, fewer frequencies).  :func:`ddmrc.stability.solve_circulant_lmi` also raises
    it when the LMI would not fit in memory.
    """

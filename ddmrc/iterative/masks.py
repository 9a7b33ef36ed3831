"""Time weights of the IFT criterion: masks after the reference changes (B §4.1)."""

import numpy as np

from ..exceptions import InputError
from .inputs import check_signal

__all__ = ["mask", "decreasing_mask"]


def mask(r, length):
    """Time weights that mask ``length`` samples after every change of ``r`` (B §4.1, ``J_m``).

    The signal is taken to be at rest (0) before ``t = 0``, so a step at ``t = 0`` is masked too.

    Parameters
    ----------
    r : array_like
        The reference.
    length : int
        Samples masked after each change.

    Returns
    -------
    ndarray
        Ones and zeros, one per sample of ``r``.

    Notes
    -----
    Not in T: B §4.1 masks the transients after the reference steps, so that IFT fits the rest.

    Examples
    --------
    >>> mask([1, 1, 1, 1, 0, 0, 0, 0], 2)
    array([0., 0., 1., 1., 0., 0., 1., 1.])
    """
    r = check_signal(r, "r")
    if int(length) != length or length < 0:
        raise InputError(f"`length` must be a non-negative number of samples, got {length!r}.")
    w = np.ones(r.size)
    prev = np.concatenate([[0.0], r[:-1]])
    for t in np.flatnonzero(r != prev):
        w[t:t + int(length)] = 0.0
    return w


def decreasing_mask(r, length, decrement, minimum=0):
    """A mask whose length decreases by ``decrement`` samples per iteration (B §4.1.1).

    Parameters
    ----------
    r : array_like
        The reference.
    length : int
        Mask length at iteration 0.
    decrement : int
        Samples removed per iteration.
    minimum : int, optional
        Smallest mask length.

    Returns
    -------
    callable
        ``i -> mask(r, max(length - i decrement, minimum))``, for the ``weights`` argument of
        :func:`ift`.

    Raises
    ------
    InputError
        If ``decrement`` or ``minimum`` is negative.

    Notes
    -----
    Not in T: B §4.1.1.
    """
    if decrement < 0 or minimum < 0:
        raise InputError("`decrement` and `minimum` must be non-negative numbers of samples.")
    r = check_signal(r, "r")
    return lambda i: mask(r, int(max(length - i * decrement, minimum)))

"""One runner for Monte Carlo studies: independent reproducible streams, parallel, with progress.

Each run gets its own child of ``numpy.random.SeedSequence(seed)``, so results do not depend on
the number of workers or on the order in which runs finish, and run ``i`` can be reproduced alone
with :func:`child_seed`.  Runs go through joblib (its Dask or Ray backends serve a cluster
unchanged); a tqdm bar shows progress.  :func:`memory` gives a joblib cache for expensive
simulations.
"""

import numpy as np
from joblib import Memory, Parallel, delayed

from .exceptions import InputError

__all__ = ["run", "child_seed", "memory", "binomial_interval"]


def child_seed(seed, i, n_runs=None):
    """The ``SeedSequence`` of run ``i`` (the same one :func:`run` passes)."""
    return np.random.SeedSequence(seed).spawn(i + 1)[i]


def run(fn, n_runs, *args, seed=0, n_jobs=1, progress=True, desc=None, backend=None, **kwargs):
    """Run ``fn(seed_sequence, *args, **kwargs)`` for ``n_runs`` independent seeds.

    Parameters
    ----------
    fn : callable
        Takes a :class:`numpy.random.SeedSequence` first (make a generator with
        ``np.random.default_rng(ss)``).  Must be picklable for ``n_jobs != 1``.
    n_runs : int
    seed : int
        Root seed, fixed before looking at any result.
    n_jobs : int
        joblib workers (1: in process; -1: all cores).
    progress : bool
        Show a tqdm progress bar.
    desc : str, optional
        Label of the progress bar.
    backend : str, optional
        joblib backend.

    Returns
    -------
    list
        The ``n_runs`` results, in run order.
    """
    if int(n_runs) != n_runs or n_runs < 1:
        raise InputError(f"`n_runs` must be a positive integer, got {n_runs!r}.")
    seeds = np.random.SeedSequence(seed).spawn(int(n_runs))
    if n_jobs == 1:
        it = (fn(s, *args, **kwargs) for s in seeds)
    else:
        par = Parallel(n_jobs=n_jobs, backend=backend, return_as="generator")
        it = par(delayed(fn)(s, *args, **kwargs) for s in seeds)
    if progress:
        from tqdm import tqdm
        it = tqdm(it, total=int(n_runs), desc=desc, leave=True, mininterval=5.0)
    return list(it)


def memory(location=".ddmrc_cache", verbose=0):
    """A :class:`joblib.Memory` cache for expensive simulations."""
    return Memory(location, verbose=verbose)


def binomial_interval(k, n, level=0.95):
    """Estimate and Wilson score interval of a proportion ``k/n``.

    Returns ``(p_hat, low, high, std)`` with ``std = sqrt(p(1-p)/n)`` the binomial standard error.
    """
    from scipy.stats import norm

    if n <= 0:
        raise InputError("`n` must be positive.")
    p = k / n
    z = norm.ppf(0.5 + level / 2)
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return p, max(0.0, centre - half), min(1.0, centre + half), float(np.sqrt(p * (1 - p) / n))

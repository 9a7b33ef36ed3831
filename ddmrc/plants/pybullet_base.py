"""The shared base of the PyBullet plants: the client's lifecycle and the plant protocol.

pybullet is an optional dependency (``pip install ddmrc[robots]``): it is imported when a robot
plant is first built, never when :mod:`ddmrc.plants` is imported, and a missing pybullet raises an
:class:`ImportError` that names the extra.

A subclass (:class:`~ddmrc.plants.fammdd.FammddRobot`, :class:`~ddmrc.plants.torsional.TorsionalPlant`)
builds its world in ``_build(**pose)`` on the client that :meth:`PyBulletPlant._connect` gives, returns
its first measurement from ``_start(**pose)`` and advances one sample in ``_advance(u)``; the base
runs the protocol ``reset(seed) -> y0``, ``step(u) -> y`` around them and disconnects the client on
:meth:`PyBulletPlant.close` or when the plant is garbage-collected.
"""

import functools
import math
import os
import sys
from contextlib import contextmanager

import numpy as np

from .. import montecarlo
from ..exceptions import InputError
from ..montecarlo import rng

__all__ = ["PyBulletPlant", "BoundClient", "pybullet", "quiet", "cached_run"]

#: How to install the optional dependency of the robot plants.
INSTALL_HINT = "pip install ddmrc[robots]"


@contextmanager
def quiet(*fds):
    """Silence the file descriptors ``fds`` (PyBullet prints a banner on import and on connect from C).

    Parameters
    ----------
    *fds : int
        File descriptors to silence (1: stdout, 2: stderr).

    Yields
    ------
    None
        Inside the ``with`` block, whatever is written to ``fds`` is discarded.

    Notes
    -----
    Not in T: keeps the notebooks' output free of PyBullet's build-time banner.
    """
    saved = []
    try:
        for s in (sys.stdout, sys.stderr):
            try:
                s.flush()
            except (AttributeError, ValueError):
                pass
        null = os.open(os.devnull, os.O_WRONLY)
        for fd in fds:
            saved.append((fd, os.dup(fd)))
            os.dup2(null, fd)
        os.close(null)
    except OSError:                 # no real file descriptors (an embedded interpreter): print as it is
        pass
    try:
        yield
    finally:
        for fd, old in saved:
            os.dup2(old, fd)
            os.close(old)


def pybullet():
    """The pybullet module, imported without its build-time banner.

    Returns
    -------
    module
        :mod:`pybullet`.

    Raises
    ------
    ImportError
        If pybullet is not installed; the message names the extra ``ddmrc[robots]``.

    Notes
    -----
    Not in T: pybullet is an optional dependency of ddmrc, needed only by the simulated robots.
    """
    if sys.modules.get("pybullet") is None:
        try:
            with quiet(1, 2):
                import pybullet as _pb  # noqa: F401, PLC0415 - optional dependency
        except ImportError as err:
            raise ImportError(f"the PyBullet plants need pybullet, an optional dependency of ddmrc: "
                              f"`{INSTALL_HINT}` (or `pip install pybullet`).") from err
    return sys.modules["pybullet"]


def cached_run(fn, args, memory, location):
    """``fn(*args)``, through a ``joblib.Memory`` cache: the experiments of the PyBullet plants.

    Parameters
    ----------
    fn : callable
        A module-level function of plain (hashable) arguments: a simulated run.
    args : tuple
        Its arguments; with the version hash of the model's code among them, they are the cache key.
    memory : bool, str or joblib.Memory
        ``True``: cache in ``location()``; a path: cache there; a ``joblib.Memory``: that one; ``False``
        or None: no cache.
    location : callable
        Returns the default folder (called only for ``memory=True``).

    Returns
    -------
    object
        What ``fn`` returns (from the cache when the run was made before).

    Notes
    -----
    Not in T: the simulated experiments of T §2.5 and §3.6.3 take minutes; :func:`ddmrc.montecarlo.memory`.
    """
    if memory is False or memory is None:
        return fn(*args)
    if memory is True:
        memory = montecarlo.memory(location())
    elif isinstance(memory, str):
        memory = montecarlo.memory(memory)
    return memory.cache(fn)(*args)


class BoundClient:
    """One PyBullet physics client: every pybullet function, with ``physicsClientId`` bound.

    Parameters
    ----------
    pb : module
        :mod:`pybullet`.
    cid : int
        The client id returned by ``pybullet.connect``.

    Notes
    -----
    Not in T.  What ``pybullet_utils.bullet_client.BulletClient`` does, for a client this module connected:
    ``client.stepSimulation()`` is ``pybullet.stepSimulation(physicsClientId=cid)``.
    """

    def __init__(self, pb, cid):
        self.pb = pb
        self.cid = cid

    def __getattr__(self, name):
        attribute = getattr(self.pb, name)
        if callable(attribute):
            attribute = functools.partial(attribute, physicsClientId=self.cid)
        return attribute

    def disconnect(self):
        """Disconnect the client.

        Returns
        -------
        None
            The client is gone; further calls on it fail in pybullet.
        """
        self.pb.disconnect(physicsClientId=self.cid)


class PyBulletPlant:
    """Base class of the PyBullet plants: client lifecycle (connect, reset, step, disconnect).

    A subclass sets ``Ts`` and implements ``_build(**pose)`` (the world, on :meth:`_connect`'s client),
    ``_start(**pose) -> y0`` (the state after a reset and the first measurement) and ``_advance(u) -> y``
    (one sample with the input ``u`` held).  The random stream of the plant is ``self._rng``, drawn
    from the seed of :meth:`reset` (:func:`ddmrc.montecarlo.rng`); ``n_saturated`` counts the samples
    with a saturated input.

    Notes
    -----
    Not in T: the simulated plants of T §2.5 (FAMMDD) and §3.6.3 (ECP 205) follow the plant protocol of
    ddmrc (``Ts``, ``reset(seed)``, ``step(u)``), so the experiments of T Fig 2.1 and 2.2 run on them
    unchanged.
    """

    _client = None
    #: reconnect at every reset (a fresh world) rather than reset the simulation of one client
    fresh_client = False

    def _connect(self):
        """The physics client (a :class:`BoundClient`), connected in DIRECT mode if needed.

        Returns
        -------
        BoundClient
            The client; with :attr:`fresh_client` a new one at every call.
        """
        pb = pybullet()
        if self.fresh_client:
            self.close()
        if self._client is None:
            with quiet(1, 2):
                self._client = BoundClient(pb, pb.connect(pb.DIRECT))
        return self._client

    @property
    def _cid(self):
        """The id of the physics client (None when disconnected)."""
        return None if self._client is None else self._client.cid

    def close(self):
        """Disconnect the PyBullet client.

        Returns
        -------
        None
            The plant is disconnected; :meth:`reset` connects it again.
        """
        if getattr(self, "_client", None) is not None:
            try:
                self._client.disconnect()
            except Exception:        # noqa: BLE001 - already gone, or the interpreter is shutting down
                pass
            self._client = None

    def __del__(self):
        self.close()

    # pickling (joblib workers): the arguments of the plant, and a new PyBullet world on the other side
    def __getstate__(self):
        return self._init_kwargs()

    def __setstate__(self, state):
        self.__init__(**state)

    def reset(self, seed=None, **pose):
        """Rebuild the world at rest, start a new random stream, return the first measurement.

        Parameters
        ----------
        seed : int, SeedSequence or Generator, optional
            Seed of the plant's random stream (:func:`ddmrc.montecarlo.rng`).
        **pose
            Passed to the subclass's ``_build`` and ``_start`` (e.g. the initial angle).

        Returns
        -------
        float
            The first measurement ``y(0)``.
        """
        self._build(**pose)
        self._rng = rng(seed)
        self.n_saturated = 0
        return self._start(**pose)

    def step(self, u):
        """Apply ``u`` for one sample (zero-order hold); return the next measurement ``y(t+1)``.

        Parameters
        ----------
        u : float
            Input sample.

        Returns
        -------
        float
            The next measurement.

        Raises
        ------
        InputError
            If ``u`` is not finite.
        """
        u = float(u)
        if not math.isfinite(u):
            raise InputError(f"the input `u` must be finite, got {u!r}.")
        return self._advance(u)

    def _camera_image(self, width, height, view, proj, light):
        """RGB picture from PyBullet's TinyRenderer (no display needed)."""
        c = self._client
        img = c.getCameraImage(width, height, view, proj, renderer=c.pb.ER_TINY_RENDERER, shadow=1,
                               lightDirection=list(light))
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

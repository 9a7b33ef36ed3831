"""Linear plants given by a discrete transfer function, and LTI filters stepped one sample at a time."""

import control
import numpy as np
from scipy.signal import lfilter

from .. import montecarlo
from ..exceptions import InputError
from ..systems import as_tf, check_noise_model, qcoeffs

__all__ = ["LinearPlant", "LTIFilter", "StateSpaceFilter", "step_filter"]


class LTIFilter:
    """A discrete SISO filter stepped one sample at a time (direct form II transposed).

    Used to run controllers in loops with plants that only offer ``step`` (PyBullet models).

    Parameters
    ----------
    num : array_like or control.TransferFunction
        Numerator in powers of q^-1, or a transfer function (then ``den`` is ignored).
    den : array_like
        Denominator in powers of q^-1 (``den[0] != 0``).

    Notes
    -----
    Not in T: the implementation of ``K(rho)`` in the closed loop of T Fig. 2.2 on plants simulated
    sample by sample.

    Examples
    --------
    >>> f = LTIFilter([1.0], [1.0, -1.0])   # integrator
    >>> [f.step(1.0) for _ in range(3)]
    [1.0, 2.0, 3.0]
    """

    def __init__(self, num, den):
        if hasattr(num, "dt"):
            num, den = qcoeffs(num)
        b = np.asarray(num, dtype=float)
        a = np.asarray(den, dtype=float)
        n = max(b.size, a.size)
        self.b = np.pad(b, (0, n - b.size)) / a[0]
        self.a = np.pad(a, (0, n - a.size)) / a[0]
        self.z = np.zeros(n - 1)

    @classmethod
    def from_tf(cls, sys):
        """Filter from a :class:`control.TransferFunction`.

        Parameters
        ----------
        sys : control.TransferFunction
            A discrete SISO system.

        Returns
        -------
        LTIFilter
            The filter, at zero state.
        """
        return cls(*qcoeffs(sys))

    def reset(self):
        """Zero the state."""
        self.z[:] = 0.0

    def step(self, x):
        """Output for the input sample ``x``.

        Parameters
        ----------
        x : float
            Input sample.

        Returns
        -------
        float
            Output sample (the state is advanced).
        """
        b, a, z = self.b, self.a, self.z
        y = b[0] * x + (z[0] if z.size else 0.0)
        if z.size:
            z[:-1] = z[1:] + b[1:-1] * x - a[1:-1] * y
            z[-1] = b[-1] * x - a[-1] * y
        return float(y)


class StateSpaceFilter:
    """A discrete SISO state-space system ``(A, B, C, D)`` stepped one sample at a time.

    Parameters
    ----------
    A, B, C, D : array_like
        The realisation: ``x(t+1) = A x(t) + B e(t)``, ``u(t) = C x(t) + D e(t)``.

    Notes
    -----
    Not in T: runs controllers whose transfer function is numerically unusable (the Laguerre
    controller of order 30 of T §2.5, Fig. 2.10) in the closed loop of T Fig. 2.2.

    Examples
    --------
    >>> f = StateSpaceFilter([[1.0]], [[1.0]], [[1.0]], [[0.0]])   # delayed integrator
    >>> [f.step(1.0) for _ in range(3)]
    [0.0, 1.0, 2.0]
    """

    def __init__(self, A, B, C, D):
        A, B, C, D = (np.asarray(x, dtype=float) for x in (A, B, C, D))
        self.A, self.B, self.C, self.D = A, B[:, 0], C[0], float(D.ravel()[0])
        self.x = np.zeros(A.shape[0])

    def reset(self):
        """Zero the state.

        Returns
        -------
        None
            The state is zero.
        """
        self.x = np.zeros(self.A.shape[0])

    def step(self, e):
        """Output for the input sample ``e``.

        Parameters
        ----------
        e : float
            Input sample.

        Returns
        -------
        float
            Output sample (the state is advanced).
        """
        u = float(self.C @ self.x) + self.D * e
        self.x = self.A @ self.x + self.B * e
        return u


def step_filter(system, Ts=None):
    """A filter stepped one sample at a time for ``system``, at zero state.

    Parameters
    ----------
    system : control.TransferFunction, control.StateSpace, LTIFilter or StateSpaceFilter
        A discrete SISO system; a filter (anything with ``step``) is returned as it is.
    Ts : float, optional
        Sampling time the system must have (checked for transfer functions).

    Returns
    -------
    LTIFilter or StateSpaceFilter
        Direct form II transposed for a transfer function, the realisation for a state-space system.

    Notes
    -----
    Not in T: the implementation of ``K(rho)`` in the closed loop of T Fig. 2.2 on plants simulated
    sample by sample.
    """
    if hasattr(system, "step") and not isinstance(system, control.InputOutputSystem):
        return system
    if isinstance(system, control.StateSpace):
        return StateSpaceFilter(system.A, system.B, system.C, system.D)
    return LTIFilter.from_tf(system if Ts is None else as_tf(system, Ts, "controller"))


class LinearPlant:
    """Linear plant ``y = G u + H e`` with white noise ``e`` of standard deviation ``noise_std``.

    Follows the plant protocol of ddmrc (``Ts``, ``reset``, ``step``) and also simulates whole
    signals at once (:meth:`simulate`), which the experiment functions use for speed.

    Parameters
    ----------
    G : control.TransferFunction
        Discrete plant (may be unstable; then only closed-loop experiments apply).
    H : control.TransferFunction, optional
        Stable, monic noise model (default 1: white output noise).
    noise_std : float
        Standard deviation of ``e`` (0: noise free).

    Raises
    ------
    InputError
        If ``H`` is unstable or ``noise_std`` is negative.

    Notes
    -----
    T's plant model: ``y = G u + v`` with ``v = H_v e`` (assumption A2 of T §2.2.3), the noise
    uncorrelated with the excitation (A1).
    """

    def __init__(self, G, *, H=None, noise_std=0.0):
        self.G = as_tf(G, name="G")
        self.Ts = float(self.G.dt)
        self.H = None if H is None else check_noise_model(H, self.Ts, "H")     # monic, stable, stable inverse (A2)
        if not np.isfinite(noise_std) or noise_std < 0:
            raise InputError(f"`noise_std` must be a non-negative number, got {noise_std!r}.")
        self.noise_std = float(noise_std)
        self._g = qcoeffs(self.G)
        self._h = (np.ones(1), np.ones(1)) if self.H is None else qcoeffs(self.H)
        self.reset()

    def __repr__(self):
        return f"LinearPlant(G={self._g}, noise_std={self.noise_std})"

    def noise(self, n, rng, noise_std=None, warmup=500):
        """``n`` samples of ``v = H e`` (stationary: a warm-up of ``warmup`` samples is discarded).

        Parameters
        ----------
        n : int
            Number of samples.
        rng : int, numpy.random.Generator or None
            Seed or generator.
        noise_std : float, optional
            Standard deviation of ``e`` (default: the plant's).
        warmup : int, optional
            Samples discarded before ``v(0)``.

        Returns
        -------
        ndarray
            The noise (zeros if the standard deviation is 0).
        """
        s = self.noise_std if noise_std is None else noise_std
        if s == 0:
            return np.zeros(n)
        e = montecarlo.rng(rng).normal(0.0, s, n + warmup)
        return lfilter(*self._h, e)[warmup:]

    def simulate(self, u, *, noise_std=None, seed=None):
        """Output for the input ``u`` from zero initial state, plus noise.

        Parameters
        ----------
        u : array_like
            Input samples.
        noise_std : float, optional
            Standard deviation of ``e`` (default: the plant's).
        seed : int, numpy.random.Generator or None
            Seed of the noise.

        Returns
        -------
        ndarray
            ``G u + H e``.
        """
        u = np.asarray(u, dtype=float)
        return lfilter(*self._g, u) + self.noise(u.size, seed, noise_std)

    # --- plant protocol -------------------------------------------------------------------
    def reset(self, seed=None):
        """Zero state, new noise stream.

        Parameters
        ----------
        seed : int, numpy.random.Generator or None
            Seed of the noise stream.

        Returns
        -------
        float
            The first measurement ``y(0)`` (noise only).
        """
        self._fg = LTIFilter(*self._g)
        self._fh = LTIFilter(*self._h)
        self._rng = montecarlo.rng(seed)
        return self._meas_noise()

    def _meas_noise(self):
        if self.noise_std == 0:
            return 0.0
        return self._fh.step(self._rng.normal(0.0, self.noise_std))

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
            If the plant has a direct feedthrough (``b0 != 0``).
        """
        if self._g[0][0] != 0:
            raise InputError("step() needs a strictly proper plant (b0 = 0): with a direct feedthrough the "
                             "measurement would depend on the input of the same sample.")
        self._fg.step(float(u))          # advances the state; with b0 = 0 the next output is z[0]
        return float(self._fg.z[0]) + self._meas_noise()

"""The plants of the IFT thesis (B) that the book's IFT notebooks share.

:class:`Bindi3`, the nonlinear system of B §3 with the plant protocol; :func:`robot_joint`, the robot
joint model of B §5.5 with its reference model; B's PID ``(rho_1 s^2 + rho_2 s + rho_3)/(tau s^2 + s)``
(:func:`tustin_pid`) and the map between its gains and ``rho`` (:func:`pid_parameters`, :func:`pid_gains`);
:func:`zoh`, the zero-order-hold sampling that turns B's continuous-time plants into q^-1 models.
"""

import control
import numpy as np

from ..systems import qcoeffs, qtf
from .parameterisations import Rational

__all__ = ["Bindi3", "robot_joint", "tustin_pid", "pid_parameters", "pid_gains", "zoh"]


class Bindi3:
    """The nonlinear system of B §3, noise free, with the plant protocol.

    ``x(t+1) = x - 0.1 x^3 - 0.1 u``, ``z(t+1) = z - 0.2 x^3 - 0.2 z^3``, ``y = z``, from rest, with
    ``Ts = 1``.

    Attributes
    ----------
    Ts : float
        Sampling time (1).
    x, z : float
        The state (after :meth:`reset`).

    Notes
    -----
    Not in T: B §3 uses it to show IFT on a plant that is not linear; T's methods assume a linear
    plant (T §2.2).

    Examples
    --------
    >>> p = Bindi3()
    >>> p.reset(), p.step(1.0), round(p.step(1.0), 12)
    (0.0, 0.0, 0.0002)
    """

    Ts = 1.0

    def reset(self, seed=None):
        """Return to rest.

        Parameters
        ----------
        seed : optional
            Ignored (the system is noise free); part of the plant protocol.

        Returns
        -------
        float
            The output at rest, 0.
        """
        self.x = self.z = 0.0
        return self.z

    def step(self, u):
        """Apply ``u`` for one sample.

        Parameters
        ----------
        u : float
            Input.

        Returns
        -------
        float
            The next output ``z(t+1)``.
        """
        x, z = self.x, self.z
        self.x, self.z = x - 0.1 * x**3 - 0.1 * u, z - 0.2 * x**3 - 0.2 * z**3
        return self.z


def zoh(sys, Ts):
    """Zero-order-hold sampling of a continuous-time transfer function, as a q^-1 transfer function.

    Parameters
    ----------
    sys : control.TransferFunction
        Continuous-time system.
    Ts : float
        Sampling time.

    Returns
    -------
    control.TransferFunction
        The sampled system, built by :func:`ddmrc.qtf` from its q^-1 coefficients.

    Notes
    -----
    Not in T: B gives its plants in continuous time; T's plants are discrete (T §2.2).
    """
    return qtf(*qcoeffs(control.sample_system(sys, Ts, "zoh")), Ts)


def robot_joint(Ts=0.01):
    """The robot joint model of B §5.5 and its reference model, sampled with a zero-order hold.

    ``G = (1/s) (7/(s+1)) (s^2 + 12 s + 225)/(s^2 + 15.3 s + 289)``,
    ``M = 2.2/(s^2 + 3 s + 2.2)``.

    Parameters
    ----------
    Ts : float
        Sampling time (B's loop ran in continuous time; the book uses 10 ms).

    Returns
    -------
    G, M : control.TransferFunction
        Plant and reference model in q^-1.

    Notes
    -----
    Not in T: B §5.5 tunes a PID on it from the AMIGO controller (:func:`pid_parameters`).
    """
    s = control.tf("s")
    G = zoh((1 / s) * (7 / (s + 1)) * (s**2 + 12 * s + 225) / (s**2 + 15.3 * s + 289), Ts)
    M = zoh(2.2 / (s**2 + 3 * s + 2.2), Ts)
    return G, M


def tustin_pid(tau, Ts):
    """B's PID ``(rho_1 s^2 + rho_2 s + rho_3)/(tau s^2 + s)``, mapped to q^-1 by the Tustin transform.

    Parameters
    ----------
    tau : float
        Time constant of the derivative filter.
    Ts : float
        Sampling time.

    Returns
    -------
    Rational
        The parameterisation, affine in ``rho`` (:meth:`Rational.tustin`).

    Notes
    -----
    Not in T: the PID of B §4.1.1 (``tau = 2``) and B §5.5 (``tau = 0.01``).
    """
    return Rational.tustin(np.eye(3), den0=[tau, 1, 0], Ts=Ts)


def pid_parameters(kp, Ti, Td, tau):
    """``rho`` of :func:`tustin_pid` from the gains ``k_p (1 + 1/(T_i s) + T_d s)`` (filtered by ``tau``).

    Parameters
    ----------
    kp, Ti, Td : float
        Proportional gain, integral and derivative times.
    tau : float
        Time constant of the derivative filter.

    Returns
    -------
    ndarray
        ``(k_p T_d, k_p (1 + tau/T_i), k_p/T_i)``.

    Notes
    -----
    Not in T: B §5.5 (the AMIGO start ``k_p = 0.0825``, ``T_i = 8.008``, ``T_d = 0.5005``).
    """
    return np.array([kp * Td, kp * (1 + tau / Ti), kp / Ti])


def pid_gains(rho, tau):
    """The gains ``(k_p, T_i, T_d)`` of the PID :func:`tustin_pid` with parameters ``rho``.

    Parameters
    ----------
    rho : array_like
        The three parameters.
    tau : float
        Time constant of the derivative filter.

    Returns
    -------
    kp, Ti, Td : float
        The inverse of :func:`pid_parameters`.

    Notes
    -----
    Not in T: B §5.5 reports its result in these gains.
    """
    return rho[1] - tau * rho[2], (rho[1] - tau * rho[2]) / rho[2], rho[0] / (rho[1] - tau * rho[2])

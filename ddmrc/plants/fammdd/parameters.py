"""Physical parameters of the FAMMDD model (T §2.5), its linear mass-spring data and the wrist geometry.

The sources of the values are in the docstring of :mod:`ddmrc.plants.fammdd`.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ...exceptions import InputError
from .kinematics import linkage_mass_matrix

__all__ = ["FammddParameters", "wrist_distance", "ltilde_of_distance"]


@dataclass(frozen=True)
class FammddParameters:
    """Physical parameters of the FAMMDD model (SI units; the module docstring gives the sources).

    Attributes
    ----------
    upper_arm_length, forearm_length : float
        ``a`` and ``b`` (m).
    upper_arm_mass, forearm_mass : float
        Masses of one upper arm and one forearm (kg), uniform bars.
    wrist_mass : float
        Wrist with end-effector and wrist motors (kg), a point mass at the wrist, shared by the two
        forearm tips.
    rotor_inertia : float
        Inertia of one main axis (motor rotor) about the vertical axis (kg m^2).
    frame_inertia, frame_stiffness, frame_damping : float
        Base housing: inertia (kg m^2) and the rotational spring-damper of its mounting (N m/rad,
        N m s/rad).
    hub_stiffness, hub_damping : float
        Torsional compliance between each rotor and its upper arm (N m/rad, N m s/rad).
    torque_constant : float
        Motor torque per unit input (N m per unit of ``u_m``).
    coulomb_friction : float
        Coulomb friction torque of each main-axis bearing (N m).
    u_max : float
        Saturation of each motor input ``u_m`` (amplifier current limit).
    encoder_counts : int
        Encoder counts per revolution (0: no quantisation).
    encoder_noise : float
        Standard deviation of the white interpolation noise of each encoder (rad).
    nominal_ltilde : float
        ``l~`` of the nominal pose, held by ``K_l~`` (rad).
    ltilde_kp, ltilde_kd, ltilde_lowpass : float
        ``K_l~ = kp + kd s / (1 + s / w_f)`` (per rad, per rad/s, and ``w_f`` in rad/s), discretised
        with the Tustin rule.
    Ts : float
        Sampling time (s).
    substeps : int
        PyBullet steps per sample.
    solver_iterations : int
        PyBullet constraint-solver iterations per step (the closing constraint and the friction).

    Notes
    -----
    T §2.5 and P describe the robot (double SCARA, direct drive, the change of variables of T
    Fig 2.7, Ts = 1 ms) but give no physical parameters; these are chosen so that the model has
    T Fig 2.9's features (double integrator, first anti-resonance/resonance near 150 rad/s).
    """

    upper_arm_length: float = 0.25
    forearm_length: float = 0.35
    upper_arm_mass: float = 0.8
    forearm_mass: float = 0.5
    wrist_mass: float = 1.5
    rotor_inertia: float = 0.08
    frame_inertia: float = 1.1
    frame_stiffness: float = 1.1 * 155.0 ** 2
    frame_damping: float = 2 * 0.05 * math.sqrt(1.1 * 155.0 ** 2 * 1.1)
    hub_stiffness: float = 80000.0
    hub_damping: float = 3.2
    torque_constant: float = 10.0
    coulomb_friction: float = 0.3
    u_max: float = 10.0
    encoder_counts: int = 2 ** 19
    encoder_noise: float = 3e-6
    nominal_ltilde: float = 1.0
    ltilde_kp: float = 11.0
    ltilde_kd: float = 0.74
    ltilde_lowpass: float = 120.0
    Ts: float = 1e-3
    substeps: int = 3
    solver_iterations: int = 20

    def __post_init__(self):
        pos = ("upper_arm_length", "forearm_length", "upper_arm_mass", "forearm_mass", "rotor_inertia",
               "frame_inertia", "frame_stiffness", "hub_stiffness", "torque_constant", "u_max", "Ts")
        for name in pos:
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"`{name}` must be a positive number, got {v!r}.")
        nonneg = ("wrist_mass", "frame_damping", "hub_damping", "coulomb_friction", "encoder_noise", "ltilde_kp",
                  "ltilde_kd")
        for name in nonneg:
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InputError(f"`{name}` must be a non-negative number, got {v!r}.")
        if self.forearm_length <= self.upper_arm_length * 0.5:
            raise InputError("the forearm must be longer than half the upper arm for the five-bar to close.")
        if not 0 < self.nominal_ltilde < math.pi / 2:
            raise InputError(f"`nominal_ltilde` must lie in (0, pi/2) rad, got {self.nominal_ltilde!r}.")
        for name in ("encoder_counts", "substeps", "solver_iterations"):
            v = getattr(self, name)
            if int(v) != v or v < (0 if name == "encoder_counts" else 1):
                raise InputError(f"`{name}` must be a whole number, got {v!r}.")
        if not self.ltilde_lowpass > 0:
            raise InputError(f"`ltilde_lowpass` must be a positive frequency (rad/s), got {self.ltilde_lowpass!r}.")

    # --- rigid-body data ------------------------------------------------------------------------
    def forearm_body(self):
        """The rigid body of one forearm with half the wrist: mass, centre of mass and central inertia.

        Returns
        -------
        m : float
            Mass (kg): the forearm and half the wrist mass.
        xc : float
            Distance of the centre of mass from the elbow (m).
        inertia : float
            Moment of inertia about the centre of mass, in the plane of the arms (kg m^2).

        Notes
        -----
        Not in T: the forearm of the five-bar of T Fig. 1.1, a uniform rod with a point mass (half the wrist)
        at its end; used by :func:`~ddmrc.plants.fammdd.linkage_mass_matrix` and by the PyBullet model.
        """
        b, mf, mw = self.forearm_length, self.forearm_mass, self.wrist_mass / 2
        m = mf + mw
        xc = (mf * b / 2 + mw * b) / m
        inertia = mf * b * b / 12 + mf * (b / 2 - xc) ** 2 + mw * (b - xc) ** 2
        return m, xc, inertia

    def linkage_inertia(self, ltilde=None):
        """``(J_L, J_D)``: inertia of the arms (kg m^2) in rotation (``alpha``) and in the ``l~`` motion.

        The five-bar's mass matrix in the absolute upper-arm angles is ``[[A, B], [B, A]]`` at every
        symmetric pose; ``J_L = 2(A + B)`` multiplies the common rotation and ``J_D = 2(A - B)`` the
        difference.  Computed from the kinematics (independently of PyBullet).

        Parameters
        ----------
        ltilde : float, optional
            The pose ``l~`` (rad); default :attr:`nominal_ltilde`.

        Returns
        -------
        tuple of float
            ``(J_L, J_D)`` in kg m^2.
        """
        lt = self.nominal_ltilde if ltilde is None else float(ltilde)
        Mq = linkage_mass_matrix(self, lt)
        return 2 * (Mq[0, 0] + Mq[0, 1]), 2 * (Mq[0, 0] - Mq[0, 1])

    def state_space(self, ltilde=None, channel="alpha"):
        """Continuous-time linear model about rest at ``l~`` (no friction, quantisation or saturation).

        ``channel="alpha"``: the common motion, states ``[theta_f, alpha, h_c, d/dt ...]`` (frame angle,
        ``alpha``, mean hub twist), input ``u_k1``, output ``alpha``.  ``channel="ltilde"``: the differential
        motion, states ``[l~, h_d, d/dt ...]``, input ``u_k2``, output ``l~``.

        Parameters
        ----------
        ltilde : float, optional
            The pose ``l~`` (rad); default :attr:`nominal_ltilde`.
        channel : {"alpha", "ltilde"}
            Which loop (T Fig 2.7).

        Returns
        -------
        tuple of numpy.ndarray
            ``(A, B, C)`` of ``dx/dt = A x + B u``, ``y = C x``.
        """
        JL, JD = self.linkage_inertia(ltilde)
        ch = self.hub_damping
        g = 2 * self.torque_constant
        if channel not in ("alpha", "ltilde"):
            raise InputError(f"`channel` must be 'alpha' or 'ltilde', got {channel!r}.")
        M = _mass(self, channel, JL, JD)
        K = _stiffness(self, channel)
        if channel == "alpha":
            D = np.diag([self.frame_damping, 0.0, 2 * ch])
            f = np.array([0.0, g, 0.0])
            out = 1
        else:
            D = np.diag([0.0, 2 * ch])
            f = np.array([g, 0.0])
            out = 0
        n = M.shape[0]
        Mi = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ D]])
        B = np.concatenate([np.zeros(n), Mi @ f])[:, None]
        C = np.zeros((1, 2 * n))
        C[0, out] = 1.0
        return A, B, C

    def modes(self, ltilde=None, channel="alpha"):
        """``(resonances, anti_resonances)`` of ``u_k1 -> alpha`` (or ``u_k2 -> l~``) in rad/s, undamped.

        Resonances are the natural frequencies of the flexible modes, anti-resonances those of the
        transmission zeros (the system with the measured axis held fixed).

        Parameters
        ----------
        ltilde : float, optional
            The pose ``l~`` (rad); default :attr:`nominal_ltilde`.
        channel : {"alpha", "ltilde"}
            Which loop: ``u_k1 -> alpha`` or ``u_k2 -> l~`` (T Fig 2.7).

        Returns
        -------
        tuple of numpy.ndarray
            ``(resonances, anti_resonances)`` in rad/s, ascending.
        """
        A, B, C = self.state_space(ltilde, channel)
        n = A.shape[0] // 2
        K = -A[n:, :n]
        wn2 = np.linalg.eigvals(K)
        res = np.sort(np.sqrt(np.abs(wn2[np.abs(wn2) > 1e-6])))
        # zeros: hold the output coordinate fixed, i.e. remove it from the mass-spring system
        JL, JD = self.linkage_inertia(ltilde)
        i = 1 if channel == "alpha" else 0
        keep = [j for j in range(n) if j != i]
        Mr = _mass(self, channel, JL, JD)[np.ix_(keep, keep)]
        Kr = _stiffness(self, channel)[np.ix_(keep, keep)]
        z2 = np.linalg.eigvals(np.linalg.solve(Mr, Kr))
        anti = np.sort(np.sqrt(np.abs(z2[np.abs(z2) > 1e-6])))
        return res, anti


def _mass(P, channel, JL, JD):
    Jm = P.rotor_inertia
    if channel == "alpha":
        e = np.eye(3)
        rotor, arm = e[0] + e[1], e[0] + e[1] + e[2]
        return P.frame_inertia * np.outer(e[0], e[0]) + 2 * Jm * np.outer(rotor, rotor) + JL * np.outer(arm, arm)
    e = np.eye(2)
    arm = e[0] + e[1]
    return 2 * Jm * np.outer(e[0], e[0]) + JD * np.outer(arm, arm)


def _stiffness(P, channel):
    if channel == "alpha":
        return np.diag([P.frame_stiffness, 0.0, 2 * P.hub_stiffness])
    return np.diag([0.0, 2 * P.hub_stiffness])


# --- kinematics of the five-bar ------------------------------------------------------------------

def wrist_distance(ltilde, params=None):
    """Distance ``l`` (m) of the wrist from the main axis for ``l~ = (alpha1 - alpha2)/2`` (rad).

    With the upper arms at ``alpha +- l~`` the elbows are at ``a (cos l~, +-sin l~)`` in the frame of the
    bisector, and the wrist lies on the bisector at distance ``b`` from both:
    ``l = a cos l~ + sqrt(b^2 - a^2 sin^2 l~)``.

    Parameters
    ----------
    ltilde : float or array_like
        ``l~`` in rad.
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).

    Returns
    -------
    float or ndarray
        ``l`` in m.

    Notes
    -----
    T §2.5: "``l`` is a nonlinear function of the controlled variable ``l~``" (Fig. 2.6, Fig. 2.7); T
    gives no formula, this is the five-bar geometry of the model.

    Examples
    --------
    >>> round(float(wrist_distance(1.0)), 4)
    0.4148
    """
    P = FammddParameters() if params is None else params
    a, b = P.upper_arm_length, P.forearm_length
    lt = np.asarray(ltilde, dtype=float)
    s = (a * np.sin(lt)) ** 2
    if np.any(s > b * b):
        raise InputError("the arms cannot reach: |a sin l~| exceeds the forearm length.")
    return a * np.cos(lt) + np.sqrt(b * b - s)


def ltilde_of_distance(distance, params=None):
    """Inverse of :func:`wrist_distance` on ``0 < l~ < pi/2``.

    Parameters
    ----------
    distance : float
        Wrist distance ``l`` (m), inside the reach of the arms.
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).

    Returns
    -------
    float
        ``l~`` in rad.

    Raises
    ------
    InputError
        If ``distance`` is outside the range of :func:`wrist_distance` on ``(0, pi/2)``.

    Notes
    -----
    The pose for a given ``l``, to study how the plant of T §2.5 changes with the wrist distance.
    """
    P = FammddParameters() if params is None else params
    lmax, lmin = P.upper_arm_length + P.forearm_length, float(wrist_distance(math.pi / 2 - 1e-9, P))
    if not lmin < distance < lmax:
        raise InputError(f"`distance` must lie in ({lmin:.3f}, {lmax:.3f}) m, got {distance!r}.")
    return brentq(lambda x: float(wrist_distance(x, P)) - distance, 1e-9, math.pi / 2 - 1e-9, xtol=1e-14)

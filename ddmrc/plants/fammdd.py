r"""The FAMMDD double-SCARA direct-drive pick-and-place robot of T §2.5 (Fig 1.1, 2.5-2.8) in PyBullet.

The FAMMDD (Fast and Accurate Manipulator Module, Direct Drive; Philips CFT, T [76]) has two SCARA
arms whose upper arms sit on two concentric main axes.  Each axis is the rotor of a direct-drive
motor whose stator coils sit in the base; the forearms meet at the wrist, which carries the
end-effector and its two wrist motors.  The mechanism is a closed five-bar chain and moves in the
horizontal plane.  The motors' encoders measure the two axis angles ``alpha1``, ``alpha2``; the
controlled variables are the rotation ``alpha = (alpha1 + alpha2)/2`` and ``l~ = (alpha1 - alpha2)/2``,
which sets the wrist distance ``l`` from the main axis (:func:`wrist_distance`).  T Fig 2.7's change of
variables maps the two controller outputs to the motor inputs, ``u_m1 = u_k1 + u_k2`` and
``u_m2 = u_k1 - u_k2``; a PD controller with a low-pass filter, ``K_l~``, holds ``l~`` constant inside the
model, so that the plant seen by the ``alpha`` loop is the SISO system ``u_k1 -> alpha`` of T §2.5.

The model follows the plant protocol of ddmrc (``Ts``, ``reset(seed)``, ``step(u)``, with ``u = u_k1`` and
the measurement ``alpha``), so :func:`~ddmrc.plants.closed_loop_experiment` runs the tuning experiment of
T Fig 2.8 on it unchanged.  :func:`tuning_experiment` runs that experiment with T's signals and caches
it (``joblib.Memory``).

Structure of the PyBullet model (one multibody, all joints revolute about the vertical axis):

* the **frame**: the base housing that carries the stators, on a torsional spring-damper to the
  floor (its mounting);
* two **rotors** (the main axes with their magnets), on bearings in the frame; the motor torque
  ``K_t u_m`` acts between rotor and frame, and Coulomb friction in the bearing is a velocity motor of
  target speed 0 whose maximal torque is the friction torque (PyBullet's constraint solver then sticks
  and slips correctly);
* two **upper arms**, each clamped to its rotor through a torsionally compliant hub (spring-damper);
* two **forearms**, on free elbow bearings, each carrying half the wrist mass at its tip; a
  point-to-point constraint joins the two tips (the wrist) and closes the chain.

The springs are applied by PyBullet's ``pdControlPlugin`` at every physics step (explicit PD torque
with target 0 on the joint coordinate, i.e. a linear spring-damper across the joint).  The plugin
adds its torque without clearing between internal sub-steps, so the model calls ``stepSimulation``
once per sub-step (``numSubSteps = 1``) and sets the motor torques before each call (zero-order hold
over the sample).  PyBullet's semi-implicit Euler step is the leapfrog scheme with the velocities at
half steps, so the first physics step of a sample, which straddles the switching instant of the held
torque, gets the mean of the previous and the new torque: the ZOH input is then integrated exactly
(without this the response leads by half a physics step, an error of 25 % at 1000 rad/s).  Gravity acts
along the joint axes and does no work; it is set to zero so that the bearings carry no load through the
closing constraint.

Parameters and where they come from (:class:`FammddParameters`).  T and its source (Soemers 2001)
give no numbers beyond what T measured, so the values are plausible for a direct-drive SCARA of this
size; those marked *calibrated* are chosen to reproduce features T reports:

=======================  ===================  =========================================================
quantity                  value                source
=======================  ===================  =========================================================
upper arm, forearm        0.25 m, 0.35 m       chosen (reach 0.6 m, a table-top pick-and-place module)
upper arm mass            0.8 kg               hollow aluminium arm, uniform bar
forearm mass              0.5 kg               lighter arm, uniform bar
wrist mass                1.5 kg               end-effector with its two wrist motors (a point mass)
rotor inertia             0.08 kg m^2          axis with the magnets of a large-diameter torque motor
frame inertia             1.1 kg m^2           base housing with the stator coils (~50 kg)
frame stiffness           26 428 N m/rad       *calibrated*: frame resonance ``sqrt(k_f/J_f) = 155`` rad/s, the
                                               notch that T fixes in K1 (zeros ``0.98 +- 0.15i`` at 1 ms:
                                               152 rad/s); with the arms and rotors (0.55 kg m^2) the first
                                               anti-resonance falls at 126 rad/s (T: both "around 150 rad/s")
frame damping             17.0 N m s/rad       *calibrated*: damping ratio 0.05 of the frame mode (T's notch
                                               zeros have damping ratio 0.057)
hub stiffness             80 000 N m/rad       *calibrated*: second anti-resonance 738 rad/s and resonance
                                               1188 rad/s, above the 10-500 rad/s where P's Laguerre
                                               controller fits the FIR controller, and high enough that a
                                               4th-order K2 for T's M2 keeps a modulus margin (with a
                                               softer hub, ~900 rad/s, its max abs(S) is near 9)
hub damping               3.2 N m s/rad        damping ratio ~0.02 of the hub mode (structural damping)
torque constant           10 N m per unit      *calibrated*: u is the current command (A) and the PRBS of
                                               amplitude 0.24 (T) gives a well measurable response
Coulomb friction          0.3 N m per axis     bearings and seals; why T's experiments run with the robot
                                               moving (the friction torque then keeps its sign)
amplifier limit           +-10 per motor       current limit
encoder                   2^19 counts/rev      interpolated optical encoder, 12 urad steps, plus
                          + 3 urad noise       white interpolation noise
nominal l~                1.0 rad              wrist at l = 0.415 m
K_l~                      PD + low-pass        kp = 11, kd = 0.74, w_f = 120 rad/s: crossover 40 rad/s,
                                               52 degrees of phase margin (:func:`ltilde_controller`)
sampling                  Ts = 1 ms, 3 steps   ZOH; 0.33 ms physics steps resolve the stiffest mode
                                               (1276 rad/s, the differential hub mode: omega dt = 0.43,
                                               frequency error below 1 %)
=======================  ===================  =========================================================

Linearised about rest (:meth:`FammddParameters.state_space`) the model is symmetric about the
bisector of the two upper arms at every ``l~``, so the change of variables decouples ``alpha`` and ``l~``
exactly; the nonlinearity is the dependence of the arm inertia on ``l`` (the anti-resonance moves
with ``l``), the velocity terms of the five-bar, the friction and the encoder quantisation.

Examples
--------
>>> from ddmrc.plants.fammdd import FammddRobot
>>> robot = FammddRobot()
>>> robot.Ts, round(robot.reset(seed=0), 6)
(0.001, 0.0)
>>> y = [robot.step(1.0) for _ in range(50)]       # a push on both motors turns the arm
>>> bool(y[-1] > y[25] > 0)
True
"""

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from ..exceptions import InputError

__all__ = ["FammddParameters", "FammddRobot", "wrist_distance", "ltilde_of_distance", "initial_controller",
           "ltilde_controller", "linearized", "linearized_ss", "frequency_response", "closed_loop_poles",
           "stabilises_linearization", "reference_frequency", "reference_signal", "tuning_experiment",
           "robot_check", "RobotCheck", "tracking_run", "cache_location", "MODEL_VERSION"]

_FRAME, _ROTOR1, _UPPER1, _FORE1, _ROTOR2, _UPPER2, _FORE2 = range(7)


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
    def _forearm(self):
        """Mass, centre of mass (from the elbow) and central inertia of a forearm with half the wrist."""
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
        Mq = _linkage_mass_matrix(self, lt)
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
    from scipy.optimize import brentq

    P = FammddParameters() if params is None else params
    lmax, lmin = P.upper_arm_length + P.forearm_length, float(wrist_distance(math.pi / 2 - 1e-9, P))
    if not lmin < distance < lmax:
        raise InputError(f"`distance` must lie in ({lmin:.3f}, {lmax:.3f}) m, got {distance!r}.")
    return brentq(lambda x: float(wrist_distance(x, P)) - distance, 1e-9, math.pi / 2 - 1e-9, xtol=1e-14)


def _five_bar(P, beta1, beta2):
    """Elbows, wrist and forearm angles for absolute upper-arm angles ``beta1``, ``beta2``."""
    a, b = P.upper_arm_length, P.forearm_length
    E1 = a * np.array([math.cos(beta1), math.sin(beta1)])
    E2 = a * np.array([math.cos(beta2), math.sin(beta2)])
    d = E2 - E1
    dist = float(np.hypot(*d))
    mid = (E1 + E2) / 2
    h = math.sqrt(b * b - dist * dist / 4)
    n = np.array([-d[1], d[0]]) / dist          # unit normal pointing away from the main axis (beta1 > beta2)
    W = mid + h * n
    phi1 = math.atan2(W[1] - E1[1], W[0] - E1[0])
    phi2 = math.atan2(W[1] - E2[1], W[0] - E2[0])
    return E1, E2, W, phi1, phi2


def _linkage_mass_matrix(P, ltilde, h=1e-6):
    """Mass matrix of the arms in the absolute upper-arm angles, at the symmetric pose ``+-l~``."""
    m, xc, IF = P._forearm()

    def coords(b1, b2):
        E1, E2, W, p1, p2 = _five_bar(P, b1, b2)
        C1 = E1 + xc * np.array([math.cos(p1), math.sin(p1)])
        C2 = E2 + xc * np.array([math.cos(p2), math.sin(p2)])
        return np.array([C1[0], C1[1], p1, C2[0], C2[1], p2])

    J = np.zeros((6, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        J[:, j] = (coords(ltilde + e[0], -ltilde + e[1]) - coords(ltilde - e[0], -ltilde - e[1])) / (2 * h)
    Mb = np.diag([m, m, IF, m, m, IF])
    a = P.upper_arm_length
    return J.T @ Mb @ J + P.upper_arm_mass * a * a / 3 * np.eye(2)


# --- controllers -----------------------------------------------------------------------------------

def _tustin(num_s, den_s, Ts):
    from scipy.signal import cont2discrete

    from ..systems import qtf
    b, a, _ = cont2discrete((num_s, den_s), Ts, method="bilinear")
    b = np.atleast_1d(np.squeeze(b))
    return qtf(b / a[0], a / a[0], Ts)


def ltilde_controller(params=None):
    """``K_l~``: the PD controller with low-pass filter that holds ``l~`` (Tustin, as a transfer function).

    ``K_l~(s) = kp + kd s / (1 + s/w_f)`` with the gains of :class:`FammddParameters`: on the differential
    inertia this crosses over near 40 rad/s with ~50 degrees of phase margin.

    Parameters
    ----------
    params : FammddParameters, optional
        Default: the nominal parameters.

    Returns
    -------
    control.TransferFunction
        ``K_l~`` in discrete time (Tustin at ``Ts``).

    Notes
    -----
    The loop on ``l~`` of T Fig 2.7 / 2.8 is closed by a fixed controller during every experiment
    of T §2.5; only ``alpha`` is tuned.  T does not give ``K_l~``; ours is a plausible stand-in.
    """
    P = FammddParameters() if params is None else params
    wf = P.ltilde_lowpass
    # kp + kd s/(1 + s/wf) = (kp + (kp/wf + kd) s) / (1 + s/wf)
    return _tustin([P.ltilde_kp / wf + P.ltilde_kd, P.ltilde_kp], [1 / wf, 1.0], P.Ts)


def initial_controller(params=None, crossover=20.0):
    """``K_alpha``: an initial stabilising controller for ``alpha`` (T §2.5; not used by the designs).

    A lead filter with a second-order low-pass, designed on the rigid-body model ``2 K_t / (J s^2)``:
    crossover ``crossover`` rad/s, lead zero at a third and pole at three times the crossover (about
    50 degrees of phase), low-pass at 10 times the crossover.  Discretised with the Tustin rule.

    Parameters
    ----------
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    crossover : float, optional
        Crossover frequency (rad/s).

    Returns
    -------
    control.TransferFunction
        ``K_alpha``, sampled at ``params.Ts``.

    Notes
    -----
    T §2.5 says only that "an initial stabilizing controller ``K_alpha`` is available" for the
    closed-loop experiment of Fig. 2.8; this one is ours.
    """
    P = FammddParameters() if params is None else params
    JL, _ = P.linkage_inertia()
    g = 2 * P.torque_constant / (JL + 2 * P.rotor_inertia + 0.0)
    wc = float(crossover)
    wz, wp, wl = wc / 3, 3 * wc, 10 * wc
    # |k (1 + j wc/wz)/(1 + j wc/wp)| g / wc^2 = 1 (the low-pass is ~1 at wc)
    k = wc ** 2 / g / abs((1 + 1j * wc / wz) / (1 + 1j * wc / wp) / (1 + 1j * wc / wl) ** 2)
    num = k * np.array([1 / wz, 1.0])
    den = np.polymul([1 / wp, 1.0], np.polymul([1 / wl, 1.0], [1 / wl, 1.0]))
    return _tustin(num, den, P.Ts)


# --- the robot -----------------------------------------------------------------------------------

def _rng(seed):
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


_NOISE_BLOCK = 1 << 16


class FammddRobot:
    """PyBullet model of the FAMMDD robot with ``K_l~`` in the loop: the SISO plant ``u_k1 -> alpha``.

    Parameters
    ----------
    params : FammddParameters, optional
        Physical parameters (default: the documented nominal values).
    ltilde : float, optional
        Set point of ``l~`` held by ``K_l~`` and the pose of :meth:`reset` (default
        ``params.nominal_ltilde``).
    record : bool
        Keep the measured ``l~`` of every sample in :attr:`ltilde_log` (to show that ``K_l~`` holds it).
    **overrides
        Fields of :class:`FammddParameters` to change, e.g. ``coulomb_friction=0``.

    Notes
    -----
    :meth:`step` applies ``u = u_k1`` for one sample: ``u_k2`` comes from ``K_l~`` acting on the last
    measured ``l~``, the change of variables of T Fig 2.7 gives ``u_m1 = u_k1 + u_k2`` and
    ``u_m2 = u_k1 - u_k2`` (each saturated at ``u_max``), and the motor torques ``K_t u_m`` are held while
    PyBullet integrates ``substeps`` steps.  The encoders then read ``alpha1``, ``alpha2`` (quantised, with
    noise), and the step returns ``alpha``.  :meth:`reset` rebuilds the PyBullet world, so a run depends
    only on the seed (which drives the encoder noise).
    """

    def __init__(self, params=None, *, ltilde=None, record=False, **overrides):
        if params is None:
            params = FammddParameters()
        if not isinstance(params, FammddParameters):
            raise InputError(f"`params` must be a FammddParameters, got {type(params).__name__}.")
        self.params = replace(params, **overrides) if overrides else params
        P = self.params
        lt = P.nominal_ltilde if ltilde is None else float(ltilde)
        if not 0 < lt < math.pi / 2:
            raise InputError(f"`ltilde` must lie in (0, pi/2) rad, got {ltilde!r}.")
        self.ltilde_ref = lt
        self.Ts = float(P.Ts)
        self.substeps = int(P.substeps)
        self.record = bool(record)
        self._cid = None
        Kl = ltilde_controller(P)
        from ..systems import qcoeffs
        b, a = qcoeffs(Kl)
        b = np.pad(b, (0, 2 - b.size)) if b.size < 2 else b
        a = np.pad(a, (0, 2 - a.size)) if a.size < 2 else a
        self._kl = (float(b[0]), float(b[1]), float(a[1]))
        self.reset()

    def __repr__(self):
        return f"FammddRobot(ltilde={self.ltilde_ref}, params={self.params})"

    def __getstate__(self):
        return {"params": asdict(self.params), "ltilde": self.ltilde_ref, "record": self.record}

    def __setstate__(self, state):
        self.__init__(FammddParameters(**state["params"]), ltilde=state["ltilde"], record=state["record"])

    def close(self):
        """Disconnect the PyBullet client."""
        if getattr(self, "_cid", None) is not None:
            try:
                import pybullet as pb
                pb.disconnect(physicsClientId=self._cid)
            except Exception:        # noqa: BLE001 - already gone, or the interpreter is shutting down
                pass
            self._cid = None

    def __del__(self):
        self.close()

    # --- the world ---------------------------------------------------------------------------
    def _build(self, alpha0):
        import pybullet as pb

        self.close()
        cid = pb.connect(pb.DIRECT)
        self._cid = cid
        if pb.loadPlugin("pdControlPlugin", physicsClientId=cid) < 0:
            raise RuntimeError("PyBullet's pdControlPlugin is not available in this build of pybullet.")
        P = self.params
        pb.setGravity(0, 0, 0, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.Ts / self.substeps, numSubSteps=1,
                                     numSolverIterations=P.solver_iterations, deterministicOverlappingPairs=1,
                                     physicsClientId=cid)
        a, b = P.upper_arm_length, P.forearm_length
        mF, xc, IF = P._forearm()
        self._tip = b - xc                     # wrist, from the forearm's centre of mass
        vis = _visuals(pb, cid, P)
        masses = [40.0, 2.0, P.upper_arm_mass, mF, 2.0, P.upper_arm_mass, mF]
        izz = [P.frame_inertia, P.rotor_inertia, P.upper_arm_mass * a * a / 12, IF,
               P.rotor_inertia, P.upper_arm_mass * a * a / 12, IF]
        body = pb.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=vis["base"], basePosition=[0, 0, 0],
            linkMasses=masses, linkCollisionShapeIndices=[-1] * 7,
            linkVisualShapeIndices=[vis["frame"], vis["rotor1"], vis["upper1"], vis["fore1"], vis["rotor2"],
                                    vis["upper2"], vis["fore2"]],
            linkPositions=[[0, 0, 0], [0, 0, 0], [0, 0, 0], [a, 0, 0], [0, 0, 0], [0, 0, 0], [a, 0, 0]],
            linkOrientations=[[0, 0, 0, 1]] * 7,
            linkInertialFramePositions=[[0, 0, 0], [0, 0, 0], [a / 2, 0, 0], [xc, 0, 0], [0, 0, 0], [a / 2, 0, 0],
                                        [xc, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 7,
            linkParentIndices=[0, 1, 2, 3, 1, 5, 6], linkJointTypes=[pb.JOINT_REVOLUTE] * 7,
            linkJointAxis=[[0, 0, 1]] * 7, physicsClientId=cid)
        self._body = body
        for j in range(7):
            pb.changeDynamics(body, j, localInertiaDiagonal=[izz[j]] * 3, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, physicsClientId=cid)
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, force=0.0, physicsClientId=cid)
        lt = self.ltilde_ref
        E1, E2, W, phi1, phi2 = _five_bar(P, lt, -lt)
        pose = {_FRAME: 0.0, _ROTOR1: alpha0 + lt, _UPPER1: 0.0, _FORE1: phi1 - lt,
                _ROTOR2: alpha0 - lt, _UPPER2: 0.0, _FORE2: phi2 + lt}
        for j, q in pose.items():
            pb.resetJointState(body, j, q, 0.0, physicsClientId=cid)
        pb.createConstraint(body, _FORE1, body, _FORE2, pb.JOINT_POINT2POINT, [0, 0, 0], [self._tip, 0, 0],
                            [self._tip, 0, 0], physicsClientId=cid)
        # springs (explicit PD torque at every physics step, target 0 on the joint coordinate)
        pb.setJointMotorControl2(body, _FRAME, pb.PD_CONTROL, targetPosition=0.0, targetVelocity=0.0,
                                 positionGain=P.frame_stiffness, velocityGain=P.frame_damping, force=1e12,
                                 physicsClientId=cid)
        for j in (_UPPER1, _UPPER2):
            pb.setJointMotorControl2(body, j, pb.PD_CONTROL, targetPosition=0.0, targetVelocity=0.0,
                                     positionGain=P.hub_stiffness, velocityGain=P.hub_damping, force=1e12,
                                     physicsClientId=cid)
        # Coulomb friction of the main bearings
        for j in (_ROTOR1, _ROTOR2):
            pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, targetVelocity=0.0, force=P.coulomb_friction,
                                     physicsClientId=cid)

    # --- plant protocol ----------------------------------------------------------------------
    def reset(self, seed=None, alpha0=0.0):
        """Robot at rest at ``alpha = alpha0``, ``l~`` at its set point; new encoder-noise stream.

        Parameters
        ----------
        seed : int, SeedSequence or Generator, optional
            Seed of the encoder-noise stream.
        alpha0 : float
            Initial angle ``alpha`` (rad).

        Returns
        -------
        float
            The first measurement ``alpha(0)`` (rad).
        """
        self._build(float(alpha0))
        self._rng = _rng(seed)
        self._noise = np.zeros((0, 2))
        self._ni = 0
        self.n_saturated = 0
        self._e_prev = 0.0
        self._uk2 = 0.0
        self._tau = [0.0, 0.0]
        self.ltilde_log = [] if self.record else None
        self._q = (float(alpha0) + self.ltilde_ref, float(alpha0) - self.ltilde_ref)
        return self._measure()

    def _encoder(self):
        P = self.params
        if self._ni >= self._noise.shape[0]:
            self._noise = P.encoder_noise * self._rng.standard_normal((_NOISE_BLOCK, 2))
            self._ni = 0
        n1, n2 = self._noise[self._ni]
        self._ni += 1
        m1, m2 = self._q[0] + n1, self._q[1] + n2
        if P.encoder_counts:
            qz = 2 * math.pi / P.encoder_counts
            m1 = math.floor(m1 / qz + 0.5) * qz
            m2 = math.floor(m2 / qz + 0.5) * qz
        return m1, m2

    def _measure(self):
        m1, m2 = self._encoder()
        alpha, lt = 0.5 * (m1 + m2), 0.5 * (m1 - m2)
        # K_l~ (Tustin first-order filter): u_k2(t) = b0 e(t) + b1 e(t-1) - a1 u_k2(t-1)
        b0, b1, a1 = self._kl
        e = self.ltilde_ref - lt
        self._uk2 = b0 * e + b1 * self._e_prev - a1 * self._uk2
        self._e_prev = e
        if self.record:
            self.ltilde_log.append(lt)
        return alpha

    def step(self, u):
        """Apply ``u_k1 = u`` for one sample (zero-order hold); return the measured ``alpha(t+1)`` (rad).

        Parameters
        ----------
        u : float
            Controller output ``u_k1`` (saturated at ``u_max``).

        Returns
        -------
        float
            The measured ``alpha(t+1)`` (rad): encoder quantisation and noise included.
        """
        import pybullet as pb

        u = float(u)
        if not math.isfinite(u):
            raise InputError(f"the input `u` must be finite, got {u!r}.")
        P = self.params
        um1, um2 = u + self._uk2, u - self._uk2
        lim = P.u_max
        if abs(um1) > lim or abs(um2) > lim:
            self.n_saturated += 1
            um1 = max(-lim, min(lim, um1))
            um2 = max(-lim, min(lim, um2))
        tau = [P.torque_constant * um1, P.torque_constant * um2]
        cid, body, joints = self._cid, self._body, (_ROTOR1, _ROTOR2)
        ctrl, stepsim, torque = pb.setJointMotorControlArray, pb.stepSimulation, pb.TORQUE_CONTROL
        # PyBullet's semi-implicit Euler step is the leapfrog scheme with velocities at half steps: the
        # first step of the sample straddles the switching instant of the held torque and gets the mean of
        # the old and the new torque (the exact integral of the zero-order-hold input), the others the new
        tp = self._tau
        ctrl(body, joints, torque, forces=[0.5 * (tp[0] + tau[0]), 0.5 * (tp[1] + tau[1])], physicsClientId=cid)
        stepsim(physicsClientId=cid)
        for _ in range(self.substeps - 1):
            ctrl(body, joints, torque, forces=tau, physicsClientId=cid)
            stepsim(physicsClientId=cid)
        self._tau = tau
        s = pb.getJointStates(body, joints, physicsClientId=cid)
        self._q = (s[0][0], s[1][0])
        return self._measure()

    # --- inspection --------------------------------------------------------------------------
    def joint_states(self):
        """Positions and velocities of the seven joints: frame, rotor 1, hub 1, elbow 1, rotor 2, hub 2, elbow 2.

        Returns
        -------
        positions, velocities : ndarray, shape (7,)
            Joint angles (rad) and angular velocities (rad/s).
        """
        import pybullet as pb
        s = pb.getJointStates(self._body, list(range(7)), physicsClientId=self._cid)
        return np.array([x[0] for x in s]), np.array([x[1] for x in s])

    @property
    def alpha_true(self):
        """True (unquantised) ``(alpha, l~)`` from the motor angles."""
        q1, q2 = self._q
        return 0.5 * (q1 + q2), 0.5 * (q1 - q2)

    def wrist_position(self):
        """World positions (x, y) of the two forearm tips; they coincide when the chain is closed.

        Returns
        -------
        list of two ndarray, shape (2,)
            ``(x, y)`` of each forearm tip (m).
        """
        import pybullet as pb
        out = []
        for link in (_FORE1, _FORE2):
            st = pb.getLinkState(self._body, link, computeForwardKinematics=True, physicsClientId=self._cid)
            R = np.array(pb.getMatrixFromQuaternion(st[1])).reshape(3, 3)
            out.append((np.array(st[0]) + R @ np.array([self._tip, 0.0, 0.0]))[:2])
        return out

    def constraint_error(self):
        """Distance between the two forearm tips (m): how well PyBullet keeps the five-bar closed.

        Returns
        -------
        float
            The distance (m).
        """
        p1, p2 = self.wrist_position()
        return float(np.hypot(*(p1 - p2)))

    def wrist_distance(self):
        """Present distance ``l`` of the wrist from the main axis (m).

        Returns
        -------
        float
            ``l`` of the mean of the two forearm tips (m).
        """
        p1, p2 = self.wrist_position()
        return float(np.hypot(*((p1 + p2) / 2)))

    def linearized(self, ltilde=None, Ts=None):
        """Zero-order-hold sampled linear model ``u_k1 -> alpha`` about rest at ``l~``.

        No friction, quantisation or saturation; ``K_l~`` does not enter (the channels are decoupled).

        Parameters
        ----------
        ltilde : float, optional
            Pose (default: the set point of ``K_l~``).
        Ts : float, optional
            Sampling time (default: the robot's).

        Returns
        -------
        control.TransferFunction
            In powers of ``q^-1`` (:func:`linearized`).
        """
        return linearized(self.params, self.ltilde_ref if ltilde is None else ltilde, Ts)

    def render(self, width=640, height=480, *, yaw=40.0, pitch=-32.0, distance=1.2, target=(0.18, 0.0, 0.0),
               top=False):
        """Picture of the robot (PyBullet's TinyRenderer, no display needed).

        Parameters
        ----------
        width, height : int
            Image size in pixels.
        yaw, pitch : float
            Camera angles (degrees).
        distance : float
            Camera distance to ``target`` (m).
        target : tuple of float
            Point the camera looks at (m).
        top : bool
            Look straight down from far away (nearly orthographic, x to the right, y up), for the top
            view of T Fig. 2.6.

        Returns
        -------
        ndarray of uint8, shape (height, width, 3)
            RGB image.
        """
        import pybullet as pb

        cid = self._cid
        if top:
            view = pb.computeViewMatrix(cameraEyePosition=[target[0], target[1], 3.0],
                                        cameraTargetPosition=list(target), cameraUpVector=[0, 1, 0],
                                        physicsClientId=cid)
            proj = pb.computeProjectionMatrixFOV(fov=11.5, aspect=width / height, nearVal=1.0, farVal=5.0,
                                                 physicsClientId=cid)
        else:
            view = pb.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=list(target), distance=distance,
                                                        yaw=yaw, pitch=pitch, roll=0, upAxisIndex=2,
                                                        physicsClientId=cid)
            proj = pb.computeProjectionMatrixFOV(fov=40, aspect=width / height, nearVal=0.05, farVal=6.0,
                                                 physicsClientId=cid)
        img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, shadow=1,
                                lightDirection=[1.0, -1.2, 3.0], physicsClientId=cid)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()


def _visuals(pb, cid, P):
    """Visual shapes (they do not enter the dynamics: masses and inertias are set explicitly)."""
    a, b = P.upper_arm_length, P.forearm_length
    dark, grey, alu, blue, steel = ([0.18, 0.18, 0.2, 1], [0.45, 0.46, 0.5, 1], [0.8, 0.82, 0.86, 1],
                                    [0.25, 0.4, 0.62, 1], [0.6, 0.62, 0.66, 1])
    V = {}
    V["base"] = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[0.3, 0.3, 0.01], visualFramePosition=[0.15, 0, -0.37],
                                     rgbaColor=[0.55, 0.55, 0.52, 1], physicsClientId=cid)
    V["frame"] = pb.createVisualShapeArray(
        shapeTypes=[pb.GEOM_CYLINDER, pb.GEOM_CYLINDER], radii=[0.1, 0.13], lengths=[0.3, 0.04],
        halfExtents=[[0, 0, 0]] * 2, visualFramePositions=[[0, 0, -0.2], [0, 0, -0.34]], rgbaColors=[dark, dark],
        physicsClientId=cid)
    V["rotor2"] = pb.createVisualShape(pb.GEOM_CYLINDER, radius=0.06, length=0.06, visualFramePosition=[0, 0, -0.02],
                                       rgbaColor=grey, physicsClientId=cid)
    V["rotor1"] = pb.createVisualShape(pb.GEOM_CYLINDER, radius=0.035, length=0.16,
                                       visualFramePosition=[0, 0, 0.03], rgbaColor=steel, physicsClientId=cid)
    # upper arm 2 on the outer (lower) axis, upper arm 1 on the inner (upper) axis
    V["upper2"] = pb.createVisualShapeArray(
        shapeTypes=[pb.GEOM_BOX, pb.GEOM_CYLINDER], halfExtents=[[a / 2, 0.022, 0.012], [0, 0, 0]],
        radii=[0, 0.03], lengths=[0, 0.03], visualFramePositions=[[a / 2, 0, 0.0], [a, 0, 0.0]],
        rgbaColors=[alu, grey], physicsClientId=cid)
    V["upper1"] = pb.createVisualShapeArray(
        shapeTypes=[pb.GEOM_BOX, pb.GEOM_CYLINDER], halfExtents=[[a / 2, 0.022, 0.012], [0, 0, 0]],
        radii=[0, 0.03], lengths=[0, 0.03], visualFramePositions=[[a / 2, 0, 0.09], [a, 0, 0.09]],
        rgbaColors=[alu, grey], physicsClientId=cid)
    V["fore2"] = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[b / 2, 0.016, 0.01],
                                      visualFramePosition=[b / 2, 0, 0.025], rgbaColor=blue, physicsClientId=cid)
    # forearm 1 carries the wrist: its housing, the two wrist motors and the end-effector
    V["fore1"] = pb.createVisualShapeArray(
        shapeTypes=[pb.GEOM_BOX, pb.GEOM_CYLINDER, pb.GEOM_BOX, pb.GEOM_CYLINDER],
        halfExtents=[[b / 2, 0.016, 0.01], [0, 0, 0], [0.03, 0.03, 0.03], [0, 0, 0]],
        radii=[0, 0.04, 0, 0.008], lengths=[0, 0.1, 0, 0.14],
        visualFramePositions=[[b / 2, 0, 0.065], [b, 0, 0.04], [b, 0, 0.12], [b, 0, -0.07]],
        rgbaColors=[blue, dark, dark, steel], physicsClientId=cid)
    return V


# --- linear model ------------------------------------------------------------------------------------

def linearized(params=None, ltilde=None, Ts=None, channel="alpha"):
    """ZOH-sampled linear model of the ``alpha`` channel (``u_k1 -> alpha``) or the ``l~`` channel.

    Parameters
    ----------
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).
    Ts : float, optional
        Sampling time (default ``params.Ts``).
    channel : {"alpha", "ltilde"}
        Which channel.

    Returns
    -------
    control.TransferFunction
        In powers of ``q^-1``; the rigid-body double integrator appears as a double pole at 1.

    Notes
    -----
    The model behind the measured FRF of T Fig. 2.9 ("the first anti-resonance and resonance are
    situated around 150 rad/s"); the designs use only the data.
    """
    from scipy.signal import cont2discrete, ss2tf

    from ..systems import qtf

    P = FammddParameters() if params is None else params
    Ts = P.Ts if Ts is None else float(Ts)
    A, B, C = P.state_space(ltilde, channel)
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), Ts, "zoh")
    num, den = ss2tf(Ad, Bd, Cd, Dd)
    num = np.asarray(num[0], dtype=float)
    num[np.abs(num) < 1e-14 * np.abs(num).max()] = 0.0
    return qtf(num, np.asarray(den, dtype=float), Ts)


def linearized_ss(params=None, ltilde=None, Ts=None, channel="alpha"):
    """The same linear model as :func:`linearized` as a discrete :class:`control.StateSpace` (ZOH).

    Parameters
    ----------
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).
    Ts : float, optional
        Sampling time (default ``params.Ts``).
    channel : {"alpha", "ltilde"}
        Which channel.

    Returns
    -------
    control.StateSpace
        The sampled model (better conditioned than the transfer function for closed-loop poles).

    Notes
    -----
    See :func:`linearized` (T Fig. 2.9).
    """
    import control
    from scipy.signal import cont2discrete

    P = FammddParameters() if params is None else params
    Ts = P.Ts if Ts is None else float(Ts)
    A, B, C = P.state_space(ltilde, channel)
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), Ts, "zoh")
    return control.ss(Ad, Bd, Cd, Dd, Ts)


def frequency_response(system, w):
    """``H(e^{jw})`` at ``w`` (rad/sample) of a discrete transfer function or state-space system.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        A discrete SISO system.
    w : array_like
        Frequencies in rad/sample.

    Returns
    -------
    ndarray of complex
        The response.

    Notes
    -----
    Not in T: evaluates state-space controllers (the Laguerre controller of order 30 of T §2.5,
    Fig. 2.10) where their transfer function is numerically unusable.
    """
    import control

    from ..systems import freqresp
    w = np.atleast_1d(np.asarray(w, dtype=float))
    if isinstance(system, control.StateSpace):
        A, B, C, D = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C, system.D))
        z = np.exp(1j * w)
        n = A.shape[0]
        out = np.empty(w.size, dtype=complex)
        for i, zi in enumerate(z):
            out[i] = (C @ np.linalg.solve(zi * np.eye(n) - A, B))[0, 0] + D[0, 0]
        return out
    return freqresp(system, w)


def closed_loop_poles(controller, params=None, ltilde=None):
    """Poles of the loop of ``controller`` (transfer function or state space) with the linear model.

    Computed as eigenvalues of the closed-loop state matrix (the Laguerre network's triangular state
    matrix keeps them accurate where the roots of a characteristic polynomial would not be).

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        The controller ``K_alpha``, sampled at ``params.Ts``.
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).

    Returns
    -------
    ndarray of complex
        The closed-loop poles (z-plane).

    Notes
    -----
    Not in T: the model-based check of the controllers of T §2.5 (which T verified on the robot).
    """
    import control

    P = FammddParameters() if params is None else params
    G = linearized_ss(P, ltilde)
    if isinstance(controller, control.StateSpace):
        K = controller
    else:
        import warnings

        from scipy.signal import BadCoefficients
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BadCoefficients)     # leading zero coefficients, harmless here
            K = control.tf2ss(controller)
    Ag, Bg, Cg = (np.asarray(x, dtype=float) for x in (G.A, G.B, G.C))
    Ak, Bk, Ck, Dk = (np.asarray(x, dtype=float) for x in (K.A, K.B, K.C, K.D))
    # u = K(-y): x_k+ = Ak x_k - Bk Cg x_g, u = Ck x_k - Dk Cg x_g (G strictly proper)
    top = np.hstack([Ag - Bg @ Dk @ Cg, Bg @ Ck])
    bot = np.hstack([-Bk @ Cg, Ak])
    return np.linalg.eigvals(np.vstack([top, bot]))


def stabilises_linearization(controller, params=None, ltilde=None):
    """True if ``controller`` stabilises the linear model (:func:`closed_loop_poles` inside the unit circle).

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        The controller.
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).

    Returns
    -------
    bool
        Whether every closed-loop pole has modulus below 1.

    Notes
    -----
    Not in T (see :func:`closed_loop_poles`).
    """
    return bool(np.all(np.abs(closed_loop_poles(controller, params, ltilde)) < 1.0))


# --- the tuning experiment of T §2.5 ---------------------------------------------------------------

def reference_frequency(periods, Np=4095, Ts=1e-3, target=0.25):
    """Frequency (Hz) of the sinusoid ``alpha_d`` of T §2.5 for a record of ``periods`` periods of ``Np``.

    The sinusoid makes a whole number ``m`` of cycles over the record, so that it and its harmonics
    lie on the DFT grid of the record, and ``m`` is coprime with ``periods``, so that none of its first
    ``periods - 1`` harmonics falls on a line ``k periods`` excited by the PRBS: they all lie in
    between (T).  ``m`` is the coprime integer closest to ``target * periods * Np * Ts``; for 150 periods
    of 4095 samples at 1 ms, ``m = 151`` and ``f = 0.2458`` Hz.  Period averaging then removes the
    sinusoid and its harmonics exactly from the data the designs use.

    Parameters
    ----------
    periods : int
        Number of PRBS periods in the record.
    Np : int
        PRBS period (samples).
    Ts : float
        Sampling time (s).
    target : float
        Wanted frequency (Hz); T's is about 0.25 Hz.

    Returns
    -------
    float
        The frequency ``m / (periods * Np * Ts)`` in Hz.

    Notes
    -----
    T §2.5: the reference ``alpha_d`` is a sinusoid of about 0.25 Hz and 0.6 rad whose frequency lies
    between the lines excited by the PRBS (T Fig 2.9).
    """
    periods = int(periods)
    if periods < 2:
        raise InputError("`periods` must be at least 2 for alpha_d to fall between the excited lines.")
    x = target * periods * Np * Ts
    cands = sorted(range(max(1, int(x) - periods), int(x) + periods + 2), key=lambda m: (abs(m - x), m))
    m = next(m for m in cands if math.gcd(m, periods) == 1)
    return m / (periods * Np * Ts), m


def reference_signal(n, periods, Np=4095, Ts=1e-3, amplitude=0.6, target=0.25):
    """``alpha_d = amplitude sin(2 pi f t)`` over ``n`` samples, ``f`` from :func:`reference_frequency`.

    Parameters
    ----------
    n : int
        Number of samples.
    periods : int
        Periods of the record (sets ``f``).
    Np : int, optional
        Period of the PRBS.
    Ts : float, optional
        Sampling time (s).
    amplitude : float, optional
        Amplitude (rad).
    target : float, optional
        Approximate frequency (Hz).

    Returns
    -------
    ndarray
        ``alpha_d``.

    Notes
    -----
    T §2.5: "a sinusoid of about 0.25 Hz with amplitude 0.6 radians is applied to ``alpha_d(t)``",
    at a frequency chosen between the lines excited by ``r``.
    """
    f, _ = reference_frequency(periods, Np, Ts, target)
    t = np.arange(n) * Ts
    return amplitude * np.sin(2 * np.pi * f * t)


def cache_location(start=None):
    """``.ddmrc_cache/fammdd`` in the repository root, or ``$DDMRC_CACHE_DIR/fammdd``.

    The folder :func:`ddmrc.montecarlo.cache_dir` gives, with the subfolder ``fammdd``: the repository
    root is the folder with ``pyproject.toml`` above ``start``; outside a checkout,
    ``./.ddmrc_cache/fammdd``.  ``make distclean`` removes it.

    Parameters
    ----------
    start : str or path-like, optional
        Where to start looking upwards (default: the current working directory).

    Returns
    -------
    str
        The folder.

    Notes
    -----
    Not in T: where :func:`tuning_experiment` keeps its runs.
    """
    from ..montecarlo import cache_dir

    return str(cache_dir("fammdd", start))


class _Controller:
    """A discrete SISO controller stepped one sample at a time: a transfer function (direct form II
    transposed, :class:`~ddmrc.plants.LTIFilter`) or a state-space realisation ``(A, B, C, D)``."""

    def __init__(self, spec):
        from .linear import LTIFilter
        kind, data = spec
        self.kind = kind
        if kind == "tf":
            self._f = LTIFilter(*data)
        else:
            A, B, C, D = (np.asarray(x, dtype=float) for x in data)
            self.A, self.B, self.C, self.D = A, B[:, 0], C[0], float(D.ravel()[0])
            self.x = np.zeros(A.shape[0])

    def step(self, e):
        if self.kind == "tf":
            return self._f.step(e)
        u = float(self.C @ self.x) + self.D * e
        self.x = self.A @ self.x + self.B * e
        return u


def _controller_spec(controller, Ts):
    """``("tf", (num, den))`` or ``("ss", (A, B, C, D))``: hashable data that define the controller."""
    import control

    from ..systems import as_tf, qcoeffs
    if isinstance(controller, control.StateSpace):
        if controller.dt is None or controller.dt is True or abs(float(controller.dt) - Ts) > 1e-12:
            raise InputError(f"the state-space controller must be discrete with dt = {Ts}.")
        if controller.ninputs != 1 or controller.noutputs != 1:
            raise InputError("the controller must be SISO.")
        return ("ss", tuple(np.asarray(x, dtype=float) for x in (controller.A, controller.B, controller.C,
                                                                  controller.D)))
    num, den = qcoeffs(as_tf(controller, Ts, "controller"))
    return ("tf", (np.asarray(num, dtype=float), np.asarray(den, dtype=float)))


def _run(robot, spec, r, ref, seed, stop=None):
    """The loop of T Fig 2.2/2.8 (as :func:`~ddmrc.plants.closed_loop_experiment`): ``u1 = K(alpha_d - y)``,
    ``u2 = u1 + r``.  ``stop``: abandon the run once ``|alpha_d - y|`` exceeds it (an unstable loop)."""
    K = _Controller(spec)
    n = r.size
    y = np.empty(n)
    u1 = np.empty(n)
    ref = np.zeros(n) if ref is None else ref
    ym = robot.reset(seed)
    for t in range(n):
        y[t] = ym
        e = ref[t] - ym
        if stop is not None and abs(e) > stop:
            return y[:t + 1], u1[:t], t
        u1[t] = K.step(e)
        if t + 1 < n:
            ym = robot.step(u1[t] + r[t])
    return y, u1, n


def _signals(P, nbits, periods, amplitude, ref_amplitude, ref_target, warmup_periods):
    from ..signals import prbs
    Np = 2 ** nbits - 1
    W = int(warmup_periods)
    n, nw = periods * Np, W * Np
    r_all = prbs(nbits, periods + W, amplitude=amplitude) if amplitude else np.zeros(n + nw)
    ref_all = None
    if ref_amplitude:
        # the sinusoid runs on through the warm-up (no jump where the record starts) and fades in over the
        # first warm-up period, so that the robot starts at rest; the record holds exactly m cycles
        f, _ = reference_frequency(periods, Np, P.Ts, ref_target)
        t = (np.arange(n + nw) - nw) * P.Ts
        fade = np.clip(np.arange(n + nw) / max(Np, 1), 0.0, 1.0) if W else np.ones(n + nw)
        fade = 0.5 - 0.5 * np.cos(np.pi * fade)
        ref_all = ref_amplitude * fade * np.sin(2 * np.pi * f * t)
    return Np, n, nw, r_all, ref_all


def _simulate(params, ltilde, spec, nbits, periods, amplitude, ref_amplitude, ref_target, seed, warmup_periods,
              version):
    """One closed-loop experiment (T Fig 2.8) on the robot; every argument is part of the cache key."""
    from ..data import Experiment

    P = FammddParameters(**params)
    robot = FammddRobot(P, ltilde=ltilde, record=True)
    Np, n, nw, r_all, ref_all = _signals(P, nbits, periods, amplitude, ref_amplitude, ref_target, warmup_periods)
    y, u1, _ = _run(robot, spec, r_all, ref_all, seed)
    lt = np.asarray(robot.ltilde_log)[nw:nw + n]
    info = {"reference": None if ref_all is None else ref_all[nw:], "ltilde": lt.astype(np.float32),
            "n_saturated": robot.n_saturated, "constraint_error": robot.constraint_error(), "model_version": version,
            "controller_spec": spec, "warmup_periods": int(warmup_periods), "seed": seed}
    robot.close()
    return Experiment(r_all[nw:], y[nw:], u1=u1[nw:], Ts=P.Ts, period=Np, info=info)


def _memory(memory):
    if memory is True:
        from ..montecarlo import memory as _mem
        return _mem(cache_location())
    if isinstance(memory, str):
        from ..montecarlo import memory as _mem
        return _mem(memory)
    return memory


def tuning_experiment(controller, *, periods=150, nbits=12, amplitude=0.24, reference_amplitude=0.6,
                      reference_target=0.25, params=None, ltilde=None, seed=0, warmup_periods=2, memory=True):
    """The closed-loop experiment of T §2.5 (Fig. 2.8) on the robot, cached.

    ``r``: a PRBS of period ``2^nbits - 1`` (T: 4095) and amplitude ``amplitude`` (T: 0.24) added at the
    controller output; ``alpha_d``: a sinusoid of amplitude ``reference_amplitude`` (T: 0.6 rad) near
    ``reference_target`` Hz (T: about 0.25 Hz) between the excited lines (:func:`reference_frequency`);
    ``periods`` periods recorded (T: 150) after ``warmup_periods`` periods of transient; ``controller``
    in the loop as ``K_alpha``.  The encoder noise comes from ``seed``.

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        The controller in the loop, sampled at ``params.Ts``; a state-space realisation (e.g.
        :meth:`ddmrc.structures.Structure.realization`) for controllers such as the Laguerre controller of
        order 30, whose transfer function is numerically unusable.
    periods : int
        Periods recorded.
    nbits : int
        PRBS register length (period ``2^nbits - 1``).
    amplitude : float
        PRBS amplitude.
    reference_amplitude : float
        Amplitude of ``alpha_d`` (rad).
    reference_target : float
        Approximate frequency of ``alpha_d`` (Hz).
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).
    seed : int
        Seed of the encoder noise.
    warmup_periods : int
        Periods run before recording.
    memory : bool, str or joblib.Memory
        ``True``: cache in :func:`cache_location`; a path: cache there; ``False``: no cache.

    Returns
    -------
    Experiment
        Periodic closed-loop data (``r``, ``y = alpha``, ``u1``, ``u2 = u_k1``); ``info`` also holds
        ``reference`` (``alpha_d``), ``ltilde`` (measured), ``n_saturated`` and ``constraint_error``.

    Raises
    ------
    InputError
        If ``params`` is not a :class:`FammddParameters`.

    Notes
    -----
    T §2.5: ``N = 150 Np`` samples with ``Np = 4095`` at 1 ms, recorded "according to the scheme of
    Figure 2.2".  The loop is that of :func:`~ddmrc.plants.closed_loop_experiment`
    (``u1 = K(alpha_d - y)``, ``u2 = u1 + r``), run here so that the controller may also be a state-space
    realisation.  The cache key includes :data:`MODEL_VERSION`.
    """
    P = FammddParameters() if params is None else params
    if not isinstance(P, FammddParameters):
        raise InputError(f"`params` must be a FammddParameters, got {type(P).__name__}.")
    spec = _controller_spec(controller, P.Ts)
    lt = P.nominal_ltilde if ltilde is None else float(ltilde)
    args = (asdict(P), lt, spec, int(nbits), int(periods), float(amplitude), float(reference_amplitude),
            float(reference_target), None if seed is None else int(seed), int(warmup_periods), MODEL_VERSION)
    if memory is False or memory is None:
        return _simulate(*args)
    return _memory(memory).cache(_simulate)(*args)


@dataclass
class RobotCheck:
    """Outcome of :func:`robot_check`: does a controller stabilise the PyBullet robot?

    Attributes
    ----------
    stable : bool
        The verdict.
    reason : str
        Why (the first test that failed, or the RMS error of a bounded run).
    seconds : float
        How long the loop ran (shorter when abandoned).
    rms_error : tuple of float
        RMS tracking error over each third of the run (rad).
    max_error : float
        Largest tracking error (rad).
    n_saturated : int
        Samples with a saturated amplifier.

    Notes
    -----
    Not in T, which tested its controllers on the robot itself (T §2.5).
    """

    stable: bool
    reason: str
    seconds: float
    rms_error: tuple
    max_error: float
    n_saturated: int

    def __repr__(self):
        return f"RobotCheck(stable={self.stable}, {self.reason})"


def robot_check(controller, *, seconds=12.0, params=None, ltilde=None, amplitude=0.24, reference_amplitude=0.6,
                seed=0, bound=0.2, memory=True):
    """Run ``controller`` on the robot with the signals of T §2.5 and say whether the loop is stable.

    The loop runs ``seconds`` from rest with the PRBS (``nbits = 12``) and the sinusoid ``alpha_d``.
    Unstable means: the tracking error ``|alpha_d - alpha|`` exceeds ``bound`` rad (the run is then
    abandoned), the amplifiers saturate in more than 1 % of the samples, or the RMS error of the last
    third of the run exceeds twice that of the middle third (a growing oscillation; ``alpha_d`` fades in
    over the first 4.1 s, so keep ``seconds`` >= 12).  The
    long experiments of the notebooks confirm the verdict for the controllers they use.

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        The controller, sampled at ``params.Ts``.
    seconds : float
        Length of the run (s).
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).
    amplitude : float
        PRBS amplitude.
    reference_amplitude : float
        Amplitude of ``alpha_d`` (rad).
    seed : int
        Seed of the encoder noise.
    bound : float
        Tracking error (rad) beyond which the run is abandoned as unstable.
    memory : bool, str or joblib.Memory
        Cache, as in :func:`tuning_experiment`.

    Returns
    -------
    RobotCheck
        The verdict and the numbers behind it.

    Notes
    -----
    Not in T: a check of the nonlinear robot for the controllers of T §2.5 (``K_1``, ``K_2``), whose
    stability Theorem 3.1 guarantees only for the linear plant and asymptotically.
    """
    P = FammddParameters() if params is None else params
    spec = _controller_spec(controller, P.Ts)
    lt = P.nominal_ltilde if ltilde is None else float(ltilde)
    args = (asdict(P), lt, spec, float(seconds), float(amplitude), float(reference_amplitude), int(seed),
            float(bound), MODEL_VERSION)
    if memory is False or memory is None:
        return _check(*args)
    return _memory(memory).cache(_check)(*args)


def _check(params, ltilde, spec, seconds, amplitude, ref_amplitude, seed, bound, version):
    P = FammddParameters(**params)
    robot = FammddRobot(P, ltilde=ltilde)
    n = int(round(seconds / P.Ts))
    Np = 4095
    periods = max(2, int(np.ceil(n / Np)))
    _, _, _, r_all, ref_all = _signals(P, 12, periods, amplitude, ref_amplitude, 0.25, 1)
    r_all, ref_all = r_all[:n], (ref_all[:n] if ref_all is not None else None)
    y, u1, done = _run(robot, spec, r_all, ref_all, seed, stop=bound)
    robot.close()
    ref = np.zeros(n) if ref_all is None else ref_all
    e = ref[:y.size] - y
    q = max(1, n // 3)
    rms = tuple(float(np.sqrt(np.mean(e[i * q:(i + 1) * q] ** 2))) if (i + 1) * q <= e.size else float("nan")
                for i in range(3))
    sat = robot.n_saturated
    if done < n:
        return RobotCheck(False, f"tracking error beyond {bound} rad after {done * P.Ts:.2f} s", done * P.Ts, rms,
                          float(np.max(np.abs(e))), sat)
    if sat > 0.01 * n:
        return RobotCheck(False, f"amplifiers saturated in {sat} of {n} samples", seconds, rms,
                          float(np.max(np.abs(e))), sat)
    if rms[2] > 2 * rms[1]:
        return RobotCheck(False, "growing oscillation", seconds, rms, float(np.max(np.abs(e))), sat)
    return RobotCheck(True, f"bounded: RMS tracking error {rms[2]:.1e} rad in the last {seconds / 3:.0f} s", seconds,
                      rms, float(np.max(np.abs(e))), sat)


def tracking_run(controller, *, seconds=1.0, params=None, ltilde=None, reference_amplitude=0.6, periods=150,
                 amplitude=0.0, seed=0, memory=True):
    """The robot from rest tracking ``alpha_d`` (T Fig. 2.14, 2.17) over ``seconds``.

    ``alpha_d`` is the sinusoid of :func:`tuning_experiment` for a record of ``periods`` periods (the same
    frequency as in that experiment), starting at 0 at ``t = 0`` with the robot at rest; ``amplitude``
    adds the PRBS (default: none, to see the tracking alone).  Compare ``alpha`` with the response of
    the reference model to ``alpha_d`` (both start from rest).

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        The controller, sampled at ``params.Ts``.
    seconds : float
        Length of the run (s).
    params : FammddParameters, optional
        Physical parameters (default: the nominal values).
    ltilde : float, optional
        Pose (default: the nominal ``l~``).
    reference_amplitude : float
        Amplitude of ``alpha_d`` (rad).
    periods : int
        Record length that sets the frequency of ``alpha_d``.
    amplitude : float
        PRBS amplitude (0: none).
    seed : int
        Seed of the encoder noise.
    memory : bool, str or joblib.Memory
        Cache, as in :func:`tuning_experiment`.

    Returns
    -------
    t, alpha_d, alpha : ndarray
        Time (s), reference and measured angle (rad).

    Notes
    -----
    T Fig. 2.14 and 2.17 show these responses (normalised) for ``K_1`` and ``K_2``.
    """
    P = FammddParameters() if params is None else params
    spec = _controller_spec(controller, P.Ts)
    lt = P.nominal_ltilde if ltilde is None else float(ltilde)
    args = (asdict(P), lt, spec, float(seconds), float(reference_amplitude), int(periods), float(amplitude),
            int(seed), MODEL_VERSION)
    if memory is False or memory is None:
        return _tracking(*args)
    return _memory(memory).cache(_tracking)(*args)


def _tracking(params, ltilde, spec, seconds, ref_amplitude, periods, amplitude, seed, version):
    from ..signals import prbs
    P = FammddParameters(**params)
    n = int(round(seconds / P.Ts))
    f, _ = reference_frequency(periods, 4095, P.Ts)
    t = np.arange(n) * P.Ts
    ref = ref_amplitude * np.sin(2 * np.pi * f * t)
    r = np.resize(prbs(12, 1, amplitude=amplitude), n) if amplitude else np.zeros(n)
    robot = FammddRobot(P, ltilde=ltilde)
    y, _, _ = _run(robot, spec, r, ref, seed)
    robot.close()
    return t, ref, y


def _dynamics_hash():
    """Hash of the code of everything that determines a simulated run (not of the pictures or the docs)."""
    import hashlib
    import inspect
    parts = (FammddParameters, _five_bar, _tustin, ltilde_controller, FammddRobot.__init__, FammddRobot._build,
             FammddRobot.reset, FammddRobot._encoder, FammddRobot._measure, FammddRobot.step, _Controller,
             _controller_spec, _run, _signals, _simulate, reference_frequency, _check, _tracking)
    import ast
    import textwrap

    h = hashlib.sha1()
    for obj in parts:
        # the code without its docstrings: editing documentation keeps the cached experiments
        tree = ast.parse(textwrap.dedent(inspect.getsource(obj)))
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and body
                    and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                node.body = body[1:] or [ast.Pass()]
        h.update(ast.dump(tree, include_attributes=False).encode())
    return h.hexdigest()[:16]


#: Hash of the source of the simulation code: part of every cache key, so that a change of the model's
#: dynamics or of the experiment invalidates the cached experiments (pictures and docs do not).
MODEL_VERSION = "fammdd-" + _dynamics_hash()

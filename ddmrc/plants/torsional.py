"""The ECP Model 205 torsional setup of T §3.6.3 (Fig 3.4) as a PyBullet model.

Three discs on a torsionally flexible shaft, stacked vertically.  Each disc turns in its bearing
(a revolute joint to the frame) and carries two brass weights; the two shaft segments between
consecutive discs are torsional springs with light damping, whose torques are applied at every
physics sub-step.  The bottom disc is driven through a belt by a brushless servo motor; the angle
of the top disc is read by an incremental encoder and reported in degrees.  Nonlinearities of the
real apparatus that a linear model does not have: the saturation and offset of the amplifier,
static (stick-slip) and Coulomb friction in every bearing, and the encoder quantisation.

The model follows the plant protocol of ddmrc (``Ts``, ``reset(seed)``, ``step(u)``), so
:func:`~ddmrc.plants.open_loop_experiment` and :func:`~ddmrc.plants.closed_loop_experiment` run on it
unchanged.  The input ``u`` is the command of the servo amplifier in volts (saturated at +-10 V), the
output ``y`` the encoder angle of the top disc in degrees; the input is held for one sampling period
``Ts`` (zero-order hold) while PyBullet integrates ``substeps`` sub-steps.

Parameters and where they come from (:class:`TorsionalParameters`):

=========================  ===================  ===============================================
quantity                    value                source
=========================  ===================  ===============================================
bare disc inertias          0.0025, 0.0018,      ECP Model 205 manual, identified values of the
                            0.0018 kg m^2        three-disc plant (disc 1 includes the motor,
                                                 belt and pulleys)
brass weights               2 x 0.5 kg a disc    ECP (500 g weights); cylinders of radius 2.5 cm
weight radius               9, 4, 4 cm           calibrated (below); at 9 cm the model gives the
                                                 ECP's identified inertia with weights,
                                                 J = 0.0109 against 0.0108 kg m^2
shaft stiffness             2.7, 2.6 N m/rad     ECP manual (lower, upper segment); their series
                                                 value 1.32 matches the 1.37 N m/rad identified
                                                 for the two-disc plant (middle disc removed)
bearing viscous damping     0.007, 0.001,        ECP manual
                            0.001 N m s/rad
shaft damping               0.0005 N m s/rad     assumed (light: the ECP lumps all damping into
                                                 the bearings)
torque constant             0.70 N m/V           ECP hardware gain ``ka kt kp`` (amplifier,
                                                 motor torque constant, belt ratio)
drive damping               0.12 N m s/rad       calibrated (below)
amplifier saturation        +-10 V               ECP DAC range (``kc = 10/32768`` V/count)
amplifier offset            5 mV                 assumed (typical of a DAC and servo amplifier)
Coulomb friction            0.010, 0.002,        assumed; set so that the static friction
                            0.002 N m            lowers the closed-loop static gain (T Fig 3.5)
static friction             0.015, 0.003,        for small references without dominating the
                            0.003 N m            50 deg experiments
torque disturbance          0.005 N m (std)      assumed (amplifier noise, torque ripple)
encoder                     16000 counts/rev     ECP (4000 lines, quadrature)
=========================  ===================  ===============================================

(The ECP values are those of the manual's parameter sheet as reproduced in course material for the
apparatus, github.com/ac-pate/ELEC-481-Linear-Systems; the ``ka kt kp``, DAC and encoder gains enter ECP's
"hardware gain" ``khw = kc ka kt kp ke ks``.)

**Calibration to T.**  T reports an integrator and two strong resonances below the Nyquist frequency
(``pi/Ts = 52.4`` rad/s at ``Ts = 60`` ms), and a closed loop that follows a PRBS reference of
+-50 deg with the bandwidth of its reference model ``M1`` (Fig 3.5).  Two parameters are set for this:

* the drive.  With the motor in torque (current) mode and only the ECP's bearing damping, the
  rigid-body mode is a double integrator from about 0.3 rad/s on.  An integrator needs a drive whose
  torque falls with speed: a voltage-mode amplifier, whose motor back-EMF acts on disc 1 as the viscous
  torque ``-c_d omega_1``.  ``c_d = 0.12`` N m s/rad (``drive_damping``; ``c_d = k_u k_e`` with a
  back-EMF constant ``k_e = 0.17`` V s/rad at the disc) puts the mechanical corner near 7.5 rad/s: the
  amplitude falls at -20 dB/decade below it, with about 310 deg/s per volt;
* the radius of the weights.  With all weights at 9 cm the resonances lie at 15 and 27 rad/s, and
  following a +-50 deg PRBS with the closed loop ``M1`` would need commands of up to 90 V: the
  experiments of Fig 3.5 and 3.6 would be pure saturation.  With the weights of the two upper discs at 4 cm the
  discs are lighter, the resonances move to 20.4 and 43.9 rad/s (damping ratios 0.10 and 0.013;
  amplitude peaks at 19.9 and 43.8 rad/s), both below the Nyquist frequency, and the same reference
  needs at most 3.4 V (2.3 V with the controller ``K1`` of the notebook).

T also assumes the sampled model minimum phase.  A chain of three discs driven at one end and
measured at the other has no finite zero: it has no antiresonance (the amplitude minima of its
frequency response, at 14 and 37 rad/s, lie between poles, not at zeros).  Sampled with a zero-order
hold, its relative degree of 6 gives five sampling zeros on the negative real axis, two of them outside
the unit circle (-2.7 and -30.5), and no plausible choice of the parameters that keeps both
resonances below the Nyquist frequency removes them.  They sit at the Nyquist frequency, where both
reference models of T are small: ``|M(z0)|`` bounds ``delta`` from below for a zero ``z0`` outside the
unit circle, and it is at most 0.09 here, far below ``delta_N = 0.8``; so the assumption does not
change the design.  :meth:`TorsionalPlant.linearized` gives the sampled model.

**Experiments** (the lab sessions of T §3.6.3), cached with ``joblib.Memory`` in
:func:`cache_location`: :func:`open_loop_run` (T Fig 2.1 with a PRBS) and :func:`loop_run` (the loop
``u = K (reference - y)`` of Fig 3.5/3.6, with the ECP's safety limit), both keyed by the parameters, the
signals, the seed and :data:`MODEL_VERSION`; :func:`remove_drift` is the lab engineer's correction of
the integrating plant's open-loop output, :func:`bounded` the verdict on a closed-loop run.

Examples
--------
>>> from ddmrc.plants.torsional import TorsionalPlant
>>> plant = TorsionalPlant()
>>> plant.Ts, plant.reset(seed=0)
(0.06, 0.0)
>>> y = [plant.step(1.0) for _ in range(20)]       # 1 V: the top disc turns (degrees)
>>> bool(y[-1] > y[10] > 0)
True
"""

import hashlib
import inspect
import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.signal import cont2discrete, ss2tf

from .. import montecarlo
from ..exceptions import InputError
from ..systems import qcoeffs, qtf
from . import experiments, linear, pybullet_base, simulate
from .linear import LTIFilter
from .pybullet_base import PyBulletPlant, cached_run

__all__ = ["TorsionalParameters", "TorsionalPlant", "open_loop_run", "loop_run", "remove_drift", "bounded",
           "cache_location", "MODEL_VERSION"]


@dataclass(frozen=True)
class TorsionalParameters:
    """Physical parameters of the ECP Model 205 model (SI units; the table in the module docstring
    gives the source of each).

    Attributes
    ----------
    disc_inertia : tuple of float
        Bare inertias of the discs about the shaft, bottom to top (kg m^2); disc 1 includes the
        drive motor, belt and pulleys.
    weight_mass : float
        Mass of one brass weight (kg); each disc carries two.
    weight_radius : tuple of float
        Radius at which the two weights of each disc are fixed (m).
    weight_size : float
        Radius of a weight (a brass cylinder, m): its own inertia ``m a^2 / 2``.
    stiffness : tuple of float
        Torsional stiffness of the lower and upper shaft segment (N m/rad).
    shaft_damping : tuple of float
        Internal damping of the two shaft segments (N m s/rad).
    bearing_damping : tuple of float
        Viscous damping of each disc's bearing (N m s/rad).
    torque_constant : float
        Torque on disc 1 per volt of amplifier command at standstill (N m/V).
    drive_damping : float
        Back-EMF damping of the voltage-mode drive on disc 1 (N m s/rad).
    u_max : float
        Saturation of the amplifier command (V).
    u_offset : float
        Offset of the DAC and amplifier (V), added to the saturated command: through the integrator it
        makes the discs drift in open loop.
    coulomb : tuple of float
        Coulomb (sliding) friction torque of each bearing (N m).
    static : tuple of float
        Static (breakaway) friction torque of each bearing (N m), at least the Coulomb value.
    stribeck_velocity : float
        Speed over which the friction falls from its static to its Coulomb value (rad/s).
    encoder_counts : int
        Encoder counts per revolution of the top disc.
    torque_noise_std : float
        Standard deviation of a white torque disturbance on disc 1, held over each sample (N m):
        amplifier current noise and torque ripple.

    Notes
    -----
    Not in T: T §3.6.3 gives no parameters of its setup.  These come from the ECP manual and the
    other sources listed in the module docstring; the drive damping and the weight radius are
    calibrated so that the model shows what T reports (an integrator, two resonances below the
    Nyquist frequency, the closed loop of Fig. 3.5).
    """

    disc_inertia: tuple = (0.0025, 0.0018, 0.0018)
    weight_mass: float = 0.5
    weight_radius: tuple = (0.09, 0.04, 0.04)
    weight_size: float = 0.025
    stiffness: tuple = (2.7, 2.6)
    shaft_damping: tuple = (5e-4, 5e-4)
    bearing_damping: tuple = (0.007, 0.001, 0.001)
    torque_constant: float = 0.70
    drive_damping: float = 0.12
    u_max: float = 10.0
    u_offset: float = 0.005
    coulomb: tuple = (0.01, 0.002, 0.002)
    static: tuple = (0.015, 0.003, 0.003)
    stribeck_velocity: float = 0.02
    encoder_counts: int = 16000
    torque_noise_std: float = 0.005

    def __post_init__(self):
        for name, n in (("disc_inertia", 3), ("weight_radius", 3), ("stiffness", 2), ("shaft_damping", 2),
                        ("bearing_damping", 3), ("coulomb", 3), ("static", 3)):
            v = getattr(self, name)
            a = np.atleast_1d(np.asarray(v, dtype=float))
            if a.size != n or not np.all(np.isfinite(a)) or np.any(a < 0):
                raise InputError(f"`{name}` must be {n} non-negative numbers (bottom to top), got {v!r}.")
            object.__setattr__(self, name, tuple(float(x) for x in a))
        if any(s < c for s, c in zip(self.static, self.coulomb)):
            raise InputError("the static friction must be at least the Coulomb friction of each bearing.")
        for name in ("weight_mass", "weight_size", "torque_constant", "drive_damping", "u_max", "stribeck_velocity",
                     "torque_noise_std"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InputError(f"`{name}` must be a non-negative number, got {v!r}.")
        if not np.isfinite(self.u_offset):
            raise InputError(f"`u_offset` must be a finite number of volts, got {self.u_offset!r}.")
        if min(self.disc_inertia) <= 0 or min(self.stiffness) <= 0 or self.u_max <= 0 or self.torque_constant <= 0:
            raise InputError("inertias, stiffnesses, `u_max` and `torque_constant` must be positive.")
        if int(self.encoder_counts) != self.encoder_counts or self.encoder_counts < 0:
            raise InputError(f"`encoder_counts` must be a whole number (0: no quantisation), got "
                             f"{self.encoder_counts!r}.")

    @property
    def inertia(self):
        """Total inertia of each disc with its two weights (kg m^2)."""
        m, a = self.weight_mass, self.weight_size
        return tuple(J + 2 * m * (r * r + a * a / 2) for J, r in zip(self.disc_inertia, self.weight_radius))

    def state_space(self):
        """Linear continuous-time model (no friction, saturation, offset or quantisation).

        State ``x = [theta_1, theta_2, theta_3, omega_1, omega_2, omega_3]`` (rad, rad/s), input ``u``
        (V), output ``y = theta_3`` in degrees.

        Returns
        -------
        A : ndarray, shape (6, 6)
            State matrix.
        B : ndarray, shape (6, 1)
            Input matrix.
        C : ndarray, shape (1, 6)
            Output matrix (degrees).
        """
        J = np.array(self.inertia)
        K = np.zeros((3, 3))
        D = np.diag(self.bearing_damping) + np.diag([self.drive_damping, 0.0, 0.0])
        e = np.array([[1.0, -1.0], [-1.0, 1.0]])
        for i in range(2):
            K[i:i + 2, i:i + 2] += self.stiffness[i] * e
            D[i:i + 2, i:i + 2] += self.shaft_damping[i] * e
        A = np.block([[np.zeros((3, 3)), np.eye(3)], [-K / J[:, None], -D / J[:, None]]])
        B = np.zeros((6, 1))
        B[3, 0] = self.torque_constant / J[0]
        C = np.zeros((1, 6))
        C[0, 2] = 180.0 / np.pi
        return A, B, C

    def modes(self):
        """Natural frequencies (rad/s) and damping ratios of the two shaft modes, and the real poles.

        Returns
        -------
        wn : ndarray
            Natural frequencies of the two shaft modes (rad/s).
        zeta : ndarray
            Their damping ratios.
        real_poles : ndarray
            The real poles of :meth:`state_space`, in descending order (the rigid-body mode
            gives the integrator, a pole at 0).
        """
        ev = np.linalg.eigvals(self.state_space()[0])
        cx = ev[ev.imag > 1e-9]
        o = np.argsort(np.abs(cx))
        real = np.sort(ev[np.abs(ev.imag) <= 1e-9].real)[::-1]
        return np.abs(cx[o]), -cx[o].real / np.abs(cx[o]), real


# geometry of the picture (m); the dynamics use only the inertias above
_Z = (0.12, 0.36, 0.60)          # heights of the discs
_DISC_R, _DISC_T = 0.115, 0.012
_W_H = 0.03                      # height of a weight


class TorsionalPlant(PyBulletPlant):
    """PyBullet model of the ECP Model 205 torsional setup (T §3.6.3, Fig 3.4).

    Parameters
    ----------
    params : TorsionalParameters, optional
        Physical parameters (default: the documented nominal values).
    Ts : float
        Sampling time (s), default 0.06 as in T.
    substeps : int
        PyBullet steps per sample (default 40: 1.5 ms, about 95 steps per period of the faster shaft
        mode; the response to a PRBS then differs from that with 240 steps by 0.3 % of its range).
    **overrides
        Fields of :class:`TorsionalParameters` to change, e.g. ``torque_noise_std=0.002``.

    Notes
    -----
    Each disc is a link on a revolute joint about the vertical axis (its bearing); its two brass
    weights are rigid links fixed to it, so PyBullet's multibody dynamics carries their inertia.  At
    every sub-step the model reads the joint states and applies as joint torques: the drive torque
    ``k_u (sat(u) + u_0) - c_d omega_1`` (plus the torque disturbance), the bearing damping, and the spring and
    damping torques of the two shaft segments.  Friction is a velocity motor of target speed 0 on each
    joint, whose maximal torque follows the Stribeck curve
    ``F_c + (F_s - F_c) exp(-(omega/omega_s)^2)``: PyBullet's constraint solver then holds a disc
    exactly while the other torques stay below the breakaway value (stick) and opposes its motion
    with the friction torque otherwise (slip).  The physics is deterministic: :meth:`reset` rebuilds the
    world, and the only random element, the torque disturbance, is drawn from the seed.

    T §3.6.3 describes the setup in words only (the top disc's angle in degrees, an integrator, two
    strong resonances, ``Ts`` = 60 ms, a minimum-phase sampled model); the parameters come from the
    sources in the module docstring, not from T.
    """

    def __init__(self, params=None, *, Ts=0.06, substeps=40, **overrides):
        self._client = None
        if params is None:
            params = TorsionalParameters()
        if not isinstance(params, TorsionalParameters):
            raise InputError(f"`params` must be a TorsionalParameters, got {type(params).__name__}.")
        self.params = replace(params, **overrides) if overrides else params
        if not np.isfinite(Ts) or Ts <= 0:
            raise InputError(f"`Ts` must be a positive sampling time, got {Ts!r}.")
        if int(substeps) != substeps or substeps < 1:
            raise InputError(f"`substeps` must be a positive integer, got {substeps!r}.")
        self.Ts = float(Ts)
        self.substeps = int(substeps)
        self._client = None
        self.reset()

    def __repr__(self):
        return f"TorsionalPlant(Ts={self.Ts}, substeps={self.substeps}, params={self.params})"

    def _init_kwargs(self):
        return {"params": self.params, "Ts": self.Ts, "substeps": self.substeps}

    # --- the world ---------------------------------------------------------------------------
    def _build(self):
        c = self._connect()
        pb = c.pb
        c.resetSimulation()
        c.setGravity(0, 0, -9.81)
        c.setTimeStep(self.Ts / self.substeps)
        c.setPhysicsEngineParameter(numSubSteps=0, numSolverIterations=20, deterministicOverlappingPairs=1)
        P = self.params
        steel, alu, brass, dark = [0.55, 0.57, 0.6, 1], [0.78, 0.8, 0.84, 1], [0.8, 0.62, 0.2, 1], [0.15, 0.15, 0.17, 1]
        # frame: base plate, rear column, motor below disc 1, the shaft (visual only: its flexibility is modelled
        # by the spring torques)
        # frame: base plate, rear column with a bearing bracket below each disc, motor and belt housing below
        # disc 1, and the shaft (drawn only: its flexibility is the spring torques)
        types = [pb.GEOM_BOX, pb.GEOM_BOX, pb.GEOM_CYLINDER, pb.GEOM_CYLINDER, pb.GEOM_BOX]
        half = [[0.22, 0.2, 0.01], [0.02, 0.02, 0.36], [0, 0, 0], [0, 0, 0], [0.1, 0.012, 0.006]]
        radii, lengths = [0, 0, 0.045, 0.006, 0], [0, 0, 0.08, 0.62, 0]
        where = [[0, 0, 0.0], [0, -0.17, 0.36], [0, 0, 0.05], [0, 0, 0.36], [0, -0.085, 0.05]]
        colours = [dark, dark, dark, steel, dark]
        for z in _Z:
            types.append(pb.GEOM_BOX)
            half.append([0.012, 0.085, 0.006])
            radii.append(0)
            lengths.append(0)
            where.append([0, -0.085, z - 0.035])
            colours.append(dark)
        frame = c.createVisualShapeArray(shapeTypes=types, halfExtents=half, radii=radii, lengths=lengths,
                                         visualFramePositions=where, rgbaColors=colours)
        masses, vis, pos, parents, jtypes, inert = [], [], [], [], [], []
        m, a = P.weight_mass, P.weight_size
        disc_vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=_DISC_R, length=_DISC_T, rgbaColor=alu)
        w_vis = c.createVisualShape(pb.GEOM_CYLINDER, radius=a, length=_W_H, rgbaColor=brass)
        for i in range(3):                                     # disc i, then its two weights (depth-first order,
            masses.append(1.0)                                 # as PyBullet numbers the links); the disc's mass
            vis.append(disc_vis)                               # does not enter the rotation about z
            pos.append([0, 0, _Z[i]])
            parents.append(0)
            jtypes.append(pb.JOINT_REVOLUTE)
            inert.append(P.disc_inertia[i])
            disc = len(masses)                                 # 1-based index of this disc's link
            for s in (1.0, -1.0):
                masses.append(m)
                vis.append(w_vis)
                pos.append([s * P.weight_radius[i], 0, (_DISC_T + _W_H) / 2])
                parents.append(disc)
                jtypes.append(pb.JOINT_FIXED)
                inert.append(m * a * a / 2)
        n = len(masses)
        self._body = c.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=frame, basePosition=[0, 0, 0],
            linkMasses=masses, linkCollisionShapeIndices=[-1] * n, linkVisualShapeIndices=vis,
            linkPositions=pos, linkOrientations=[[0, 0, 0, 1]] * n, linkInertialFramePositions=[[0, 0, 0]] * n,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n, linkParentIndices=parents, linkJointTypes=jtypes,
            linkJointAxis=[[0, 0, 1]] * n)
        self._joints = [j for j in range(n) if c.getJointInfo(self._body, j)[2] == pb.JOINT_REVOLUTE]
        if self._joints != [0, 3, 6]:
            raise RuntimeError(f"unexpected PyBullet link order {self._joints}")
        for j in range(n):
            c.changeDynamics(self._body, j, localInertiaDiagonal=[inert[j]] * 3, linearDamping=0.0, angularDamping=0.0,
                             jointDamping=0.0)
        for j in self._joints:
            c.resetJointState(self._body, j, 0.0, 0.0)
        self._friction = list(P.static)                        # at rest: the breakaway torques
        c.setJointMotorControlArray(self._body, self._joints, pb.VELOCITY_CONTROL, targetVelocities=[0.0] * 3,
                                    forces=self._friction)

    # --- plant protocol ----------------------------------------------------------------------
    def _start(self):
        self._theta = [0.0, 0.0, 0.0]
        self._omega = [0.0, 0.0, 0.0]
        return self._measure()

    def _measure(self):
        th = math.degrees(self._theta[2])
        n = self.params.encoder_counts
        if n:
            q = 360.0 / n
            th = math.floor(th / q + 0.5) * q
        return th

    def _advance(self, u):
        pb = self._client.pb
        P = self.params
        if abs(u) > P.u_max:
            self.n_saturated += 1
            u = math.copysign(P.u_max, u)
        tau_u = P.torque_constant * (u + P.u_offset)
        if P.torque_noise_std:
            tau_u += P.torque_noise_std * float(self._rng.standard_normal())
        cid, body, J = self._cid, self._body, self._joints
        get, motor, advance = pb.getJointStates, pb.setJointMotorControlArray, pb.stepSimulation
        VEL, TORQUE = pb.VELOCITY_CONTROL, pb.TORQUE_CONTROL
        k1, k2 = P.stiffness
        s1, s2 = P.shaft_damping
        b1, b2, b3 = P.bearing_damping
        cd = P.drive_damping
        Fc, Fs, ws = P.coulomb, P.static, P.stribeck_velocity
        zeros = [0.0, 0.0, 0.0]
        fr_prev = self._friction
        for _ in range(self.substeps):
            st = get(body, J, physicsClientId=cid)
            t1, t2, t3 = st[0][0], st[1][0], st[2][0]
            w1, w2, w3 = st[0][1], st[1][1], st[2][1]
            m1 = k1 * (t2 - t1) + s1 * (w2 - w1)               # torque of the lower segment on disc 1
            m2 = k2 * (t3 - t2) + s2 * (w3 - w2)               # torque of the upper segment on disc 2
            tau = [tau_u - (cd + b1) * w1 + m1, -b2 * w2 - m1 + m2, -b3 * w3 - m2]
            if ws > 0:                                         # Stribeck curve at the current speeds
                fr = [Fc[0] + (Fs[0] - Fc[0]) * math.exp(-(w1 / ws) ** 2),
                      Fc[1] + (Fs[1] - Fc[1]) * math.exp(-(w2 / ws) ** 2),
                      Fc[2] + (Fs[2] - Fc[2]) * math.exp(-(w3 / ws) ** 2)]
            else:
                fr = list(Fc)
            if fr != fr_prev:                                  # (unchanged while every disc slides fast)
                motor(body, J, VEL, targetVelocities=zeros, forces=fr, physicsClientId=cid)
                fr_prev = fr
            motor(body, J, TORQUE, forces=tau, physicsClientId=cid)
            advance(physicsClientId=cid)
        self._friction = fr_prev
        st = get(body, J, physicsClientId=cid)
        self._theta = [s[0] for s in st]
        self._omega = [s[1] for s in st]
        return self._measure()

    # --- inspection --------------------------------------------------------------------------
    @property
    def angles(self):
        """True angles of the three discs (deg), bottom to top, without quantisation."""
        return np.degrees(self._theta)

    @property
    def velocities(self):
        """Angular velocities of the three discs (deg/s)."""
        return np.degrees(self._omega)

    def modes(self):
        """``(wn, zeta, real_poles)`` of the linear model (:meth:`TorsionalParameters.modes`).

        Returns
        -------
        tuple of ndarray
            As :meth:`TorsionalParameters.modes`.
        """
        return self.params.modes()

    def linearized(self, Ts=None):
        """Zero-order-hold sampled linear model (no friction, saturation, offset or quantisation).

        Parameters
        ----------
        Ts : float, optional
            Sampling time (default: the plant's).

        Returns
        -------
        control.TransferFunction
            Degrees per volt, in powers of ``q^-1`` (use :func:`ddmrc.systems.qcoeffs`).
        """
        Ts = self.Ts if Ts is None else float(Ts)
        A, B, C = self.params.state_space()
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), Ts, "zoh")
        num, den = ss2tf(Ad, Bd, Cd, Dd)
        num = np.asarray(num[0], dtype=float)
        num[np.abs(num) < 1e-12 * np.abs(num).max()] = 0.0
        den = np.asarray(den, dtype=float)
        return qtf(np.trim_zeros(num, "b"), np.trim_zeros(den, "b"), Ts)

    def render(self, width=640, height=480, *, yaw=160.0, pitch=-20.0, distance=1.15, target=(0.0, 0.0, 0.34)):
        """Picture of the model (PyBullet's TinyRenderer, no display needed).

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

        Returns
        -------
        ndarray of uint8, shape (height, width, 3)
            RGB image (the analogue of T Fig. 3.4).
        """
        c = self._client
        view = c.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=list(target), distance=distance, yaw=yaw,
                                                   pitch=pitch, roll=0, upAxisIndex=2)
        proj = c.computeProjectionMatrixFOV(fov=40, aspect=width / height, nearVal=0.05, farVal=5.0)
        return self._camera_image(width, height, view, proj, (1.0, -1.5, 2.5))


# --- the lab sessions of T §3.6.3, cached ------------------------------------------------------------

def cache_location(start=None):
    """``.ddmrc_cache/torsional`` in the repository root, or ``$DDMRC_CACHE_DIR/torsional``.

    Parameters
    ----------
    start : str or path-like, optional
        Where to start looking upwards for the repository root (default: the working directory).

    Returns
    -------
    str
        The folder (:func:`ddmrc.montecarlo.cache_dir` with the subfolder ``torsional``).

    Notes
    -----
    Not in T: where :func:`open_loop_run` and :func:`loop_run` keep their runs.
    """
    return str(montecarlo.cache_dir("torsional", start))


def _seed_key(seed):
    """A seed as plain numbers (hashable by joblib): ``(entropy, spawn_key)`` of its SeedSequence."""
    if isinstance(seed, np.random.Generator):
        raise InputError("`seed` must be an int or a SeedSequence (a Generator cannot be part of a cache key).")
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return (int(ss.entropy), tuple(int(k) for k in ss.spawn_key))


def _seed_sequence(key):
    return np.random.SeedSequence(key[0], spawn_key=key[1])


def _params(params):
    P = TorsionalParameters() if params is None else params
    if not isinstance(P, TorsionalParameters):
        raise InputError(f"`params` must be a TorsionalParameters, got {type(P).__name__}.")
    return asdict(P)


def _open_loop(params, r, period, warmup_periods, seed, Ts, version):
    plant = TorsionalPlant(TorsionalParameters(**params), Ts=Ts)
    exp = experiments.open_loop_experiment(plant, r, period=period, seed=_seed_sequence(seed),
                                           warmup_periods=warmup_periods)
    return exp.y


def open_loop_run(r, *, period, params=None, seed=0, warmup_periods=0, Ts=0.06, memory=True):
    """The open-loop experiment of T Fig 2.1 on the torsional plant: ``u = r``; the measured ``y`` (deg), cached.

    Parameters
    ----------
    r : array_like
        Amplifier command (V), a whole number of periods (e.g. a zero-mean PRBS).
    period : int
        Period of ``r`` (samples).
    params : TorsionalParameters, optional
        Physical parameters (default: the nominal values).
    seed : int or numpy.random.SeedSequence
        Seed of the torque disturbance.
    warmup_periods : int
        Periods run before recording (0: the record starts from rest).
    Ts : float
        Sampling time (s).
    memory : bool, str or joblib.Memory
        ``True``: cache in :func:`cache_location`; a path: cache there; ``False``: no cache.

    Returns
    -------
    ndarray
        The encoder angle of the top disc (deg), as long as ``r``: it drifts (the integrator and the
        amplifier offset; :func:`remove_drift`).

    Notes
    -----
    T §3.6.3: the open-loop experiment from which the controllers of Fig 3.5 and 3.6 are tuned, run with
    :func:`~ddmrc.plants.open_loop_experiment`; the cache key holds :data:`MODEL_VERSION`.
    """
    args = (_params(params), np.asarray(r, dtype=float), int(period), int(warmup_periods), _seed_key(seed),
            float(Ts), MODEL_VERSION)
    return cached_run(_open_loop, args, memory, cache_location)


def _loop(params, num, den, reference, seed, Ts, limit, version):
    plant = TorsionalPlant(TorsionalParameters(**params), Ts=Ts)
    run = simulate.closed_loop(plant, LTIFilter(num, den), reference=reference, seed=_seed_sequence(seed),
                               stop=limit)
    n = reference.size
    y, u = np.full(n, np.nan), np.zeros(n)
    y[:run.y.size], u[:run.u.size] = run.y, run.u
    return y, u, plant.n_saturated


def loop_run(controller, reference, *, params=None, seed=0, Ts=0.06, limit=1000.0, memory=True):
    """The plant in feedback with ``controller`` from rest, ``u = K (reference - y)`` (T Fig 3.5, 3.6), cached.

    As on the ECP, the run stops when the tracking error exceeds ``limit`` (the safety limit switches the
    drive off): ``y`` is NaN from the next sample on and ``u`` is 0.

    Parameters
    ----------
    controller : control.TransferFunction
        The controller ``K`` (V/deg), sampled at ``Ts``.
    reference : array_like
        Reference of the top disc (deg).
    params : TorsionalParameters, optional
        Physical parameters (default: the nominal values).
    seed : int or numpy.random.SeedSequence
        Seed of the torque disturbance.
    Ts : float
        Sampling time (s).
    limit : float
        Safety limit of the tracking error (deg).
    memory : bool, str or joblib.Memory
        Cache, as in :func:`open_loop_run`.

    Returns
    -------
    y : ndarray
        Encoder angle of the top disc (deg).
    u : ndarray
        Amplifier command (V), before the saturation.
    n_saturated : int
        Samples with a saturated command.

    Notes
    -----
    T §3.6.3 (Fig. 3.5, 3.6): the closed-loop tests of ``K1``, ``K2`` and ``K3``, run with
    :func:`~ddmrc.plants.simulate.closed_loop`.
    """
    num, den = qcoeffs(controller)
    args = (_params(params), num, den, np.asarray(reference, dtype=float), _seed_key(seed), float(Ts),
            float(limit), MODEL_VERSION)
    return cached_run(_loop, args, memory, cache_location)


def remove_drift(y, period):
    """Remove the linear drift of an integrating plant's periodic open-loop output, and its mean.

    Parameters
    ----------
    y : array_like
        Output, a whole number of periods.
    period : int
        Period (samples).

    Returns
    -------
    y : ndarray
        ``y`` minus the straight line of slope (mean change over one period) / ``period``, then minus its
        mean.
    drift : float
        The drift per period.

    Notes
    -----
    T §3.6.3: the correction a lab engineer makes to the open-loop data of the integrating torsional
    plant, whose amplifier offset makes it drift; without it, the data are not periodic (T A5).
    """
    y = np.asarray(y, dtype=float)
    slope = np.mean(y[period:] - y[:-period]) / period
    yd = y - slope * np.arange(y.size)
    return yd - yd.mean(), slope * period


def bounded(y, reference, period):
    """Is a closed-loop run bounded: the tracking-error envelope of the last period not above the first's?

    Parameters
    ----------
    y : array_like
        Output of :func:`loop_run` (NaN after the safety limit tripped).
    reference : array_like
        Its reference, a whole number of periods.
    period : int
        Period (samples).

    Returns
    -------
    stable : bool
        No NaN, and the last period's maximal error is at most 1.05 times the first's plus 1 deg and below
        5 times the largest reference.
    envelope : ndarray
        Maximal absolute tracking error of each period.

    Notes
    -----
    T §3.6.3: "stable on the plant" in the sense of the experiments of Fig. 3.5 and 3.6.
    """
    y, reference = np.asarray(y, dtype=float), np.asarray(reference, dtype=float)
    env = np.abs(reference - y).reshape(-1, period).max(axis=1)
    if np.isnan(y).any():
        return False, env
    return bool(env[-1] <= 1.05 * env[0] + 1.0 and env[-1] < 5 * np.abs(reference).max()), env


def _model_version():
    """Hash of the source of everything that determines a simulated run of this plant."""
    h = hashlib.sha1()
    for module in (inspect.getmodule(TorsionalPlant), pybullet_base, linear, simulate, experiments):
        h.update(inspect.getsource(module).encode())
    return h.hexdigest()[:16]


#: Hash of the source of the plant and of the code that runs its experiments: part of every cache key.
MODEL_VERSION = "torsional-" + _model_version()

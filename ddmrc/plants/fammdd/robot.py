"""The PyBullet model of the FAMMDD robot (T §2.5): the SISO plant ``u_k1 -> alpha`` with ``K_l~`` inside.

The structure of the model and the sources of its parameters are in the docstring of
:mod:`ddmrc.plants.fammdd`.  pybullet is imported when a robot is built (``pip install ddmrc[robots]``).
"""

import math
from dataclasses import replace

import numpy as np

from ...exceptions import InputError
from ...systems import qcoeffs
from ..pybullet_base import PyBulletPlant
from .controllers import linearized, ltilde_controller
from .kinematics import five_bar
from .parameters import FammddParameters

__all__ = ["FammddRobot"]

_FRAME, _ROTOR1, _UPPER1, _FORE1, _ROTOR2, _UPPER2, _FORE2 = range(7)
_NOISE_BLOCK = 1 << 16


class FammddRobot(PyBulletPlant):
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

    fresh_client = True                     # every reset connects a new physics client (a fresh world)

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
        Kl = ltilde_controller(P)
        b, a = qcoeffs(Kl)
        b = np.pad(b, (0, 2 - b.size)) if b.size < 2 else b
        a = np.pad(a, (0, 2 - a.size)) if a.size < 2 else a
        self._kl = (float(b[0]), float(b[1]), float(a[1]))
        self.reset()

    def __repr__(self):
        return f"FammddRobot(ltilde={self.ltilde_ref}, params={self.params})"

    def _init_kwargs(self):
        return {"params": self.params, "ltilde": self.ltilde_ref, "record": self.record}

    # --- the world ---------------------------------------------------------------------------
    def _build(self, alpha0):
        client = self._connect()              # a fresh world at every reset (fresh_client)
        pb, cid = client.pb, client.cid
        if pb.loadPlugin("pdControlPlugin", physicsClientId=cid) < 0:
            raise RuntimeError("PyBullet's pdControlPlugin is not available in this build of pybullet.")
        P = self.params
        pb.setGravity(0, 0, 0, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=self.Ts / self.substeps, numSubSteps=1,
                                     numSolverIterations=P.solver_iterations, deterministicOverlappingPairs=1,
                                     physicsClientId=cid)
        a, b = P.upper_arm_length, P.forearm_length
        mF, xc, IF = P.forearm_body()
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
        E1, E2, W, phi1, phi2 = five_bar(P, lt, -lt)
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
        return super().reset(seed, alpha0=float(alpha0))

    def _start(self, alpha0):
        self._noise = np.zeros((0, 2))
        self._ni = 0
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

    def _advance(self, u):
        pb = self._client.pb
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
        s = self._client.getJointStates(self._body, list(range(7)))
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
        pb = self._client.pb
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
        pb, cid = self._client.pb, self._cid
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
        return self._camera_image(width, height, view, proj, (1.0, -1.2, 3.0))


#: The methods of :class:`FammddRobot` that determine a simulated run (the world, the reset, the encoder, one
#: sample): :data:`ddmrc.plants.fammdd.MODEL_VERSION` hashes their code, with that of the PyBullet base class.
DYNAMICS_CODE = (FammddRobot.__init__, FammddRobot._build, FammddRobot.reset, FammddRobot._start,
                 FammddRobot._encoder, FammddRobot._measure, FammddRobot._advance)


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


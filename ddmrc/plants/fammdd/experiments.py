"""The experiments of T §2.5 on the FAMMDD robot (Fig. 2.8, 2.14, 2.17), cached with ``joblib.Memory``.

:func:`tuning_experiment` runs the closed-loop tuning experiment of T Fig 2.8 with T's signals,
:func:`robot_check` says whether a controller stabilises the robot, :func:`tracking_run` records the
tracking of ``alpha_d``.  Every cache key holds :data:`MODEL_VERSION`, a hash of the code that
determines a simulated run.
"""

import ast
import hashlib
import inspect
import math
import textwrap
from dataclasses import asdict, dataclass

import control
import numpy as np

from ...data import Experiment
from ...exceptions import InputError
from ...montecarlo import cache_dir
from ...signals import prbs
from ...systems import as_tf, qcoeffs
from ..linear import LTIFilter, StateSpaceFilter
from ..pybullet_base import PyBulletPlant, cached_run
from ..simulate import closed_loop
from .controllers import ltilde_controller, tustin
from .kinematics import five_bar, linkage_mass_matrix
from .parameters import FammddParameters
from .robot import DYNAMICS_CODE, FammddRobot

__all__ = ["reference_frequency", "reference_signal", "cache_location", "tuning_experiment", "RobotCheck",
           "robot_check", "tracking_run", "MODEL_VERSION"]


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
    return str(cache_dir("fammdd", start))


def _controller(spec):
    """The controller of ``spec`` stepped one sample at a time: a transfer function (direct form II
    transposed, :class:`~ddmrc.plants.LTIFilter`) or a state-space realisation ``(A, B, C, D)``."""
    kind, data = spec
    return LTIFilter(*data) if kind == "tf" else StateSpaceFilter(*data)


def _controller_spec(controller, Ts):
    """``("tf", (num, den))`` or ``("ss", (A, B, C, D))``: hashable data that define the controller."""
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
    """The loop of T Fig 2.2/2.8 (:func:`~ddmrc.plants.simulate.closed_loop`): ``u1 = K(alpha_d - y)``,
    ``u2 = u1 + r``.  ``stop``: abandon the run once ``|alpha_d - y|`` exceeds it (an unstable loop)."""
    return tuple(closed_loop(robot, _controller(spec), r, ref, seed=seed, stop=stop))


def _signals(P, nbits, periods, amplitude, ref_amplitude, ref_target, warmup_periods):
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
    return cached_run(_simulate, args, memory, cache_location)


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
    return cached_run(_check, args, memory, cache_location)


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
    return cached_run(_tracking, args, memory, cache_location)


def _tracking(params, ltilde, spec, seconds, ref_amplitude, periods, amplitude, seed, version):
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
    """Hash of the code of everything that determines a simulated run (not of the robot's pictures or the docs)."""
    # the robot's methods that determine a run (robot.DYNAMICS_CODE) and the whole PyBullet base class (its
    # client lifecycle, reset and step)
    parts = (FammddParameters, five_bar, linkage_mass_matrix, tustin, ltilde_controller, *DYNAMICS_CODE,
             PyBulletPlant, LTIFilter, StateSpaceFilter, _controller, _controller_spec, closed_loop, _run, _signals,
             _simulate, reference_frequency, _check, _tracking)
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

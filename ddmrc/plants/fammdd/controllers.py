"""The fixed controllers of the FAMMDD model (``K_l~``, an initial ``K_alpha``) and its sampled linear model.

Both controllers are discretised with the Tustin rule through :func:`control.sample_system`; the linear
model (T Fig. 2.9) is the zero-order-hold sampling of :meth:`FammddParameters.state_space`.
"""

import warnings

import control
import numpy as np
from scipy.signal import BadCoefficients, cont2discrete, ss2tf

from ...systems import freqresp, qcoeffs, qtf
from .parameters import FammddParameters

__all__ = ["tustin", "ltilde_controller", "initial_controller", "linearized", "linearized_ss", "frequency_response",
           "closed_loop_poles", "stabilises_linearization"]


def tustin(num_s, den_s, Ts):
    """``num_s / den_s`` discretised with the Tustin (bilinear) rule, through :func:`control.sample_system`.

    Parameters
    ----------
    num_s, den_s : array_like
        Numerator and denominator in descending powers of ``s``.
    Ts : float
        Sampling time (s).

    Returns
    -------
    control.TransferFunction
        The discrete system, with coefficients in powers of ``q^-1`` and a monic denominator.

    Notes
    -----
    Not in T: the discretisation of the continuous-time controllers of the model (``K_l~`` and the
    initial ``K_alpha`` of T §2.5).
    """
    return qtf(*qcoeffs(control.sample_system(control.tf(num_s, den_s), Ts, method="tustin")), Ts)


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
    return tustin([P.ltilde_kp / wf + P.ltilde_kd, P.ltilde_kp], [1 / wf, 1.0], P.Ts)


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
    return tustin(num, den, P.Ts)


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
    sys = linearized_ss(params, ltilde, Ts, channel)
    num, den = ss2tf(sys.A, sys.B, sys.C, sys.D)
    num = np.asarray(num[0], dtype=float)
    num[np.abs(num) < 1e-14 * np.abs(num).max()] = 0.0
    return qtf(num, np.asarray(den, dtype=float), sys.dt)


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
    P = FammddParameters() if params is None else params
    G = linearized_ss(P, ltilde)
    if isinstance(controller, control.StateSpace):
        K = controller
    else:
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

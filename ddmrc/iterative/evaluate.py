"""One controller on a plant: its response, its IFT criterion and one IFT gradient estimate (B (4), (6))."""

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError
from ..polynomials import trim_q
from .descent import criterion_terms, gauss_newton
from .gradient import admissible
from .inputs import check_rho, check_scale, check_signal, desired_output, prepare_run, weight_array
from .parameterisations import as_rational
from .runner import Runner
from .tuning import TwoDOFProblem

__all__ = ["response", "criterion", "gradient_estimate"]


def loop_parts(structure, Cy):
    """``(C_r, C_y)`` as parameterisations: the 1-DOF loop if ``Cy`` is None."""
    C = as_rational(structure, "structure")
    if Cy is None:
        return C, C
    Cyr = as_rational(Cy, "Cy")
    if Cyr.n_params != C.n_params:
        raise InputError("`structure` (C_r) and `Cy` must have the same number of parameters.")
    return C, Cyr


def response(plant, structure, rho, r, *, Cy=None, seed=None, noise=False):
    """Closed-loop output and input for the reference ``r`` from rest: ``u = C_r r - C_y y``.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant.
    structure : Structure or Rational
        The controller (``C_r``, and ``C`` of the 1-DOF loop).
    rho : array_like
        Parameters.
    r : array_like
        Reference.
    Cy : Structure or Rational, optional
        Feedback controller; None for the 1-DOF loop (``C_y = C_r = C``).
    seed : int, SeedSequence or Generator, optional
        Seed of the plant's noise (with ``noise=True``).
    noise : bool
        False (linear plants): the noise-free response; True: one experiment with the plant's
        noise (any plant).

    Returns
    -------
    y, u : ndarray
        Output and input.

    Raises
    ------
    InputError
        If the loop is unstable or diverges.

    Notes
    -----
    Not in T: the normal experiment of B §2.1.
    """
    Cr, Cyr = loop_parts(structure, Cy)
    rho = check_rho(rho, Cr.n_params, "rho")
    r = check_signal(r, "r")
    runner = Runner(plant, seed, np.inf)
    br, ar = Cr.coeffs(rho)
    out = runner.run(lfilter(trim_q(br), trim_q(ar), r), Cyr.coeffs(rho), nominal=not noise)
    if out is None:
        raise InputError("the closed loop is unstable (or the experiment diverged) at this `rho`.")
    return out


def criterion(plant, structure, rho, *, r, M=None, yd=None, Cy=None, lam=0.0, weights=None, weights_u=None,
              scale="mean", seed=None, noise=False):
    """The IFT criterion (B (4), §4.1) of one controller, noise-free on a linear plant.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant.
    structure : Structure or Rational
        The controller (``C_r`` if ``Cy`` is given).
    rho : array_like
        Parameters.
    r : array_like
        Reference (``N`` samples, from rest).
    M : control.TransferFunction, optional
        Reference model: ``y^d = M r`` (B (3)).
    yd : array_like, optional
        Desired output, instead of ``M``.
    Cy : Structure or Rational, optional
        Feedback controller of a 2-DOF loop ``u = C_r r - C_y y`` (``structure`` is then ``C_r``);
        None for the 1-DOF loop ``u = C (r - y)``.
    lam : float
        Weight of the control effort.
    weights, weights_u : array_like, optional
        Time weights of the output error and of the control effort (arrays here, not callables).
    scale : {"mean", "half-mean", "sum"} or float
        As in :func:`ift`.
    seed : int, SeedSequence or Generator, optional
        Seed of the plant's noise (with ``noise=True``).
    noise : bool
        Evaluate on one noisy experiment instead of the noise-free response.

    Returns
    -------
    float
        ``J``; ``inf`` if the loop is unstable.

    Notes
    -----
    Not in T: B (4).  T's criteria are ``J_mr`` (2.1) and ``J`` (2.6), in the frequency domain.
    """
    Ts = float(plant.Ts)
    r = check_signal(r, "r")
    ydes = desired_output(r, M, yd, Ts)
    try:
        y, u = response(plant, structure, rho, r, Cy=Cy, seed=seed, noise=noise)
    except InputError:
        return np.inf
    N = r.size
    return criterion_terms(y - ydes, u, None, None, check_scale(scale, N), lam, weight_array(weights, N, "weights"),
                 weight_array(weights_u, N, "weights_u"), None, None)[0]


def gradient_estimate(plant, structure, rho, *, r, M=None, yd=None, Cy=None, lam=0.0, weights=None,
                      weights_u=None, scale="mean", seed=None, reuse_normal=False, hessian="biased"):
    """One IFT gradient estimate at ``rho`` from the experiments of one iteration (B (6)).

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant.
    structure : Structure or Rational
        The controller (``C_r`` if ``Cy`` is given).
    rho : array_like
        Parameters (must stabilise the plant).
    r : array_like
        Reference (``N`` samples, from rest).
    M : control.TransferFunction, optional
        Reference model: ``y^d = M r`` (B (3)).
    yd : array_like, optional
        Desired output, instead of ``M``.
    Cy : Structure or Rational, optional
        Feedback controller of a 2-DOF loop ``u = C_r r - C_y y`` (``structure`` is then ``C_r``);
        None for the 1-DOF loop ``u = C (r - y)``.
    lam, weights, weights_u, scale
        As in :func:`ift` (weights of iteration 0 if callables).
    seed : int, SeedSequence or Generator, optional
        Root of the noise of the experiments.
    reuse_normal : bool
        For a 2-DOF loop, use the normal experiment in place of the third one (as in :func:`ift2`).
    hessian : {"biased", "unbiased"}
        As in :func:`ift`.

    Returns
    -------
    J : float
        The measured criterion.
    grad : ndarray
        The gradient estimate.
    R : ndarray
        The Gauss-Newton matrix (8).
    experiments : int
        Plant experiments used.

    Raises
    ------
    InputError
        If ``rho`` is not admissible or does not stabilise the plant, or ``hessian`` is unknown.

    Notes
    -----
    Not in T: B (6) and (8).  With a noise-free linear plant the estimate is the exact gradient of
    ``J``; with noise it is unbiased (B §2.1).  With ``hessian="unbiased"`` the gradient experiments are
    repeated with independent noise, ``grad`` is the mean of the two estimates and ``R`` the symmetrised
    cross product (unbiased, not necessarily positive definite); otherwise ``R`` is (8) from one set
    (biased upwards by the noise).
    """
    Cr, Cyr = loop_parts(structure, Cy)
    rho = check_rho(rho, Cr.n_params, "rho")
    Ts, r, ydes, N, s, wy_of, wu_of, _, _, lim = prepare_run(plant, r, M, yd, weights, weights_u, None, None, scale,
                                                             None)
    runner = Runner(plant, seed, lim)
    prob = TwoDOFProblem(runner, Cr, Cyr, Cy is None, r, ydes, Cr.num_delay, reuse_normal)
    reason = admissible(Cr, [Cr, Cyr], rho)
    if reason:
        raise InputError(f"`rho` is not admissible: {reason}.")
    st = prob.normal(rho, 0)
    if st is None:
        raise InputError("`rho` does not stabilise the plant.")
    if hessian not in ("biased", "unbiased"):
        raise InputError(f"`hessian` must be 'biased' or 'unbiased', got {hessian!r}.")
    a = prob.gradient(rho, st)
    J, g, _ = criterion_terms(st["e"], st["u"], a[0], a[1], s, lam, wy_of(0), wu_of(0), None, None)
    b = a
    if hessian == "unbiased":
        b = prob.gradient(rho, st)
        g = 0.5 * (g + criterion_terms(st["e"], st["u"], b[0], b[1], s, lam, wy_of(0), wu_of(0), None, None)[1])
    R = gauss_newton(s, lam, wy_of(0), wu_of(0), a, b, None, None)
    return J, g, R, runner.count

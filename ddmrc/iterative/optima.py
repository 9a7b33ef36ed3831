"""Known-plant optima: of the IFT criterion (B (4)) and of T's model reference criterion ``J_mr`` (2.1)."""

import numpy as np
from scipy.optimize import least_squares

from ..exceptions import InputTypeError
from ..plants.linear import LinearPlant
from ..polynomials import polyval_q
from ..systems import as_tf, is_stabilizing, qcoeffs
from .evaluate import loop_parts
from .gradient import admissible
from .inputs import check_rho, prepare_run
from .parameterisations import as_rational
from .runner import Runner
from .tuning import TwoDOFProblem

__all__ = ["known_plant_optimum", "model_reference_optimum"]


def known_plant_optimum(plant, structure, rho0, *, r, M=None, yd=None, Cy=None, lam=0.0, weights=None,
                        weights_u=None, scale="mean", max_nfev=200):
    """Minimiser of the noise-free IFT criterion computed with the known (linear) plant.

    Parameters
    ----------
    plant : LinearPlant
        The plant (its noise is ignored).
    structure : Structure or Rational
        The controller (``C_r`` if ``Cy`` is given).
    rho0 : array_like
        Starting point.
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
    max_nfev : int
        Evaluations of Levenberg-Marquardt.

    Returns
    -------
    rho : ndarray
        The minimiser found.
    J : float
        The criterion there.

    Raises
    ------
    InputTypeError
        If ``plant`` is not a :class:`~ddmrc.plants.LinearPlant`.

    Notes
    -----
    Not in T.  Levenberg-Marquardt on the residuals ``sqrt(s w_y) ytilde`` and ``sqrt(s lam w_u) u``
    with the exact Jacobian (the noise-free IFT gradient signals).  This is the point IFT converges to
    on a noise-free plant from a close enough start; with noise, IFT minimises the expected criterion,
    which also contains the noise term of B (4).
    """
    if not isinstance(plant, LinearPlant):
        raise InputTypeError("`plant` must be a ddmrc.plants.LinearPlant (the optimum needs the known plant).")
    Cr, Cyr = loop_parts(structure, Cy)
    rho0 = check_rho(rho0, Cr.n_params)
    Ts, r, ydes, N, s, wy_of, wu_of, _, _, lim = prepare_run(plant, r, M, yd, weights, weights_u, None, None, scale,
                                                             None)
    nz = LinearPlant(plant.G)                                 # noise free
    runner = Runner(nz, 0, lim)
    prob = TwoDOFProblem(runner, Cr, Cyr, Cy is None, r, ydes, Cr.num_delay, True)
    wy = wy_of(0)
    wu = wu_of(0)
    sy = np.sqrt(s * (np.ones(N) if wy is None else wy))
    su = np.sqrt(s * lam * (np.ones(N) if wu is None else wu))
    big = 1e6 * (1 + np.sqrt(s * np.sum(ydes ** 2)))
    cache = {}

    def signals(rho):
        key = rho.tobytes()
        if key not in cache:
            st = prob.normal(rho, 0) if admissible(Cr, [Cr, Cyr], rho) is None else None
            cache.clear()
            cache[key] = st
        return cache[key]

    def fun(rho):
        st = signals(rho)
        if st is None:
            return np.full(2 * N if lam else N, big)
        return np.concatenate([sy * st["e"], su * st["u"]]) if lam else sy * st["e"]

    def jac(rho):
        st = signals(rho)
        if st is None:
            return np.zeros((2 * N if lam else N, rho.size))
        psi, phi = prob.gradient(rho, st)
        Jm = (sy * psi).T
        return np.vstack([Jm, (su * phi).T]) if lam else Jm

    sol = least_squares(fun, rho0, jac=jac, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=max_nfev)
    return sol.x, float(np.sum(sol.fun ** 2))


def model_reference_optimum(G, M, structure, rho0, *, F=None, n=4096, max_nfev=200):
    """Minimiser of T's model reference criterion ``J_mr = ||F (M - C G/(1 + C G))||_2^2`` (T (2.1)).

    Parameters
    ----------
    G : control.TransferFunction
        The known plant.
    M : control.TransferFunction
        Reference model.
    structure : Structure or Rational
        The controller parameterisation.
    rho0 : array_like
        Starting point.
    F : control.TransferFunction, optional
        Weighting filter of (2.1).
    n : int
        Number of equally spaced frequencies (the rectangle rule of
        :func:`ddmrc.evaluation.criterion_Jmr`).
    max_nfev : int
        Evaluations of Levenberg-Marquardt.

    Returns
    -------
    rho : ndarray
        The minimiser found.
    J_mr : float
        ``J_mr`` there; ``inf`` if ``K(rho)`` does not stabilise ``G``.

    Notes
    -----
    The non-convex criterion (2.1), minimised by Levenberg-Marquardt with the exact Jacobian
    ``dT/drho_j = G S^2 dC/drho_j``, from ``rho0``: the floor that both CbT (through its convex
    approximation (2.6)) and IFT (with a white reference and a long horizon) approach.  The frequency
    response of a destabilised loop can still match ``M`` closely, so the unconstrained minimiser may
    lie outside the stabilising set (restrict the structure, e.g. drop an integral term, and minimise
    again).
    """
    C = as_rational(structure, "structure")
    rho0 = check_rho(rho0, C.n_params)
    G = as_tf(G, name="G")
    bg, ag = qcoeffs(G)
    w = 2 * np.pi * (np.arange(n) + 0.5) / n            # off DC: a pole of C or G at 1 stays finite
    Gw = polyval_q(bg, w) / polyval_q(ag, w)
    def resp(sys, name):
        b, a = qcoeffs(as_tf(sys, G.dt, name))
        return polyval_q(b, w) / polyval_q(a, w)
    Mw = resp(M, "M")
    Fw = np.ones(n) if F is None else resp(F, "F")
    sq = np.sqrt(1.0 / n)

    def parts(rho):
        Cw = C.freqresp(rho, w)
        S = 1.0 / (1.0 + Cw * Gw)
        return Cw, S

    def fun(rho):
        Cw, S = parts(rho)
        e = sq * Fw * (Mw - Cw * Gw * S)
        return np.concatenate([e.real, e.imag])

    def jac(rho):
        b, a = C.coeffs(rho)
        _, S = parts(rho)
        A = polyval_q(a, w)
        B = polyval_q(b, w)
        dn, dd = C.dnum(rho), C.dden(rho)
        dC = (np.array([polyval_q(dn[j], w) for j in range(C.n_params)]) * A
              - B * np.array([polyval_q(dd[j], w) for j in range(C.n_params)])) / A ** 2
        dT = -sq * Fw * Gw * S ** 2 * dC
        return np.hstack([dT.real, dT.imag]).T

    sol = least_squares(fun, rho0, jac=jac, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=max_nfev)
    if not is_stabilizing(G, C.controller(sol.x, G.dt)):
        return sol.x, np.inf
    return sol.x, float(np.sum(sol.fun ** 2))

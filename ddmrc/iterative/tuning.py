"""1-DOF and 2-DOF Iterative Feedback Tuning: :func:`ift` and :func:`ift2` (B §2.1)."""

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError
from ..polynomials import trim_q
from .descent import Problem, descend
from .gradient import admissible, cross_deriv, rel_deriv
from .inputs import check_common, check_rho, prepare_run
from .parameterisations import as_rational
from .runner import Runner

__all__ = ["ift", "ift2"]


class TwoDOFProblem(Problem):
    """The experiments of 1-DOF (``C_r = C_y``) and 2-DOF IFT (B §2.1) for :func:`descend`."""
    def __init__(self, runner, Cr, Cy, one_dof, r, yd, lead, reuse_normal):
        self.runner, self.Cr, self.Cy, self.one = runner, Cr, Cy, one_dof
        self.N = r.size
        self.r_ext = np.concatenate([r, np.full(lead, r[-1])]) if lead else r
        self.yd = yd
        self.reuse = reuse_normal

    def _run(self, rho, ref, nominal=False):
        br, ar = self.Cr.coeffs(rho)
        cy = self.Cy.coeffs(rho)
        return self.runner.run(lfilter(trim_q(br), trim_q(ar), ref), cy, nominal=nominal)

    def admissible(self, rho):
        return admissible(self.Cr, [self.Cr, self.Cy], rho)

    def normal(self, rho, i):
        out = self._run(rho, self.r_ext)
        if out is None:
            return None
        y, u = out
        N = self.N
        return {"y": y, "u_full": u, "e": y[:N] - self.yd, "u": u[:N]}

    def nominal(self, rho):
        out = self._run(rho, self.r_ext, nominal=True)
        if out is None:
            return np.full(self.N, np.inf), np.full(self.N, np.inf)
        y, u = out
        return y[:self.N] - self.yd, u[:self.N]

    def gradient(self, rho, st):
        N = self.N
        out2 = self._run(rho, self.r_ext - st["y"])
        if out2 is None:       # cannot happen for a linear loop that was stable; a diverging nonlinear plant can
            raise InputError("the gradient experiment diverged; reduce the step size.")
        y2, u2 = out2
        if self.one:
            psi = rel_deriv(self.Cr, rho, y2)
            phi = rel_deriv(self.Cr, rho, u2)
        else:
            if self.reuse:
                y3, u3 = st["y"], st["u_full"]
            else:
                out3 = self._run(rho, self.r_ext)
                if out3 is None:
                    raise InputError("the third experiment diverged; reduce the step size.")
                y3, u3 = out3
            psi = rel_deriv(self.Cr, rho, y3) + cross_deriv(self.Cr, self.Cy, rho, y2 - y3)
            phi = rel_deriv(self.Cr, rho, u3) + cross_deriv(self.Cr, self.Cy, rho, u2 - u3)
        return psi[:, :N], phi[:, :N]


def ift(plant, structure, rho0, *, r, M=None, yd=None, iterations=10, step=1.0, direction="gauss-newton", lam=0.0,
        weights=None, seed=None, weights_u=None, Ly=None, Lu=None, scale="mean", hessian="biased",
        bfgs_init="identity", max_halvings=10, tol=None, y_limit=None, nominal=True, progress=False):
    """Iterative Feedback Tuning of a 1-DOF controller ``u = C(rho)(r - y)`` (B §2.1, Fig. 2.2).

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        Linear plants are simulated a whole signal at a time (the closed loop from its transfer
        functions); any other plant one sample at a time with ``reset(seed)`` and ``step(u)``.
    structure : Structure or Rational
        The controller parameterisation (linear in ``rho``, or affine numerator and denominator).
    rho0 : array_like
        Initial, stabilising controller.
    r : array_like
        Reference of the normal experiment (``N`` samples, from rest).
    M : control.TransferFunction, optional
        Reference model: ``y^d = M r`` (B (3)).
    yd : array_like, optional
        Desired output, instead of ``M``.
    iterations : int
        Number of parameter updates.
    step : float, sequence or callable
        Step size ``gamma_i`` (B (7)); a callable gets the iteration ``i``.  A decreasing sequence with
        ``sum gamma_i = inf``, ``sum gamma_i^2 < inf`` gives the convergence of B §2.2 under noise.
    direction : {"gauss-newton", "gradient", "bfgs"}
        ``R_i`` in (7): the Gauss-Newton approximation (8), the identity, or BFGS (B §4.2).
    lam : float
        Weight ``lambda`` of the control effort in (4).
    weights : array_like or callable, optional
        Time weights ``w_y(t)`` of B §4.1 (one per sample; zeros form a *mask*); a callable
        ``weights(i)`` gives the weights of iteration ``i`` (a decreasing mask, :func:`decreasing_mask`).
    seed : int, SeedSequence or Generator, optional
        Root of the noise: every experiment gets its own child ``SeedSequence`` (independent
        realisations, B §2.1), reproducibly.
    weights_u : array_like or callable, optional
        Time weights ``w_u(t)`` of the control effort.
    Ly, Lu : control.TransferFunction, optional
        Frequency weights ``L_y`` and ``L_u`` of (4).
    scale : {"mean", "half-mean", "sum"} or float
        ``s`` in ``J = s sum(...)``: ``1/N`` (default), ``1/(2N)`` (B (4)), ``1`` (B §2.1.1, §3).
    hessian : {"biased", "unbiased"}
        ``"biased"``: (8) from the one gradient experiment (two experiments per iteration for 1-DOF);
        ``"unbiased"``: a second gradient experiment with independent noise, ``R`` the symmetrised
        cross product (three experiments per iteration).
    bfgs_init : {"identity", "gauss-newton"}
        ``B^(0)`` of BFGS (B §4.2: usually the identity).
    max_halvings : int
        An iterate that is not admissible (unstable gradient filters: a zero of ``C`` within 1e-8 of the
        unit circle or outside it) or whose normal experiment is unstable (linear plant: a closed-loop
        pole within 1e-8 of the unit circle or outside it) or diverges (``|y| > y_limit``, other plants)
        is rejected and the step halved, at most this many times; the aborted experiments are counted.
        When no halving helps, the run stops with status ``"stalled: ..."`` and keeps the last iterate.
    tol : float, optional
        Stop when ``|J_i - J_{i+1}| < tol`` (the stopping rule of B §4.3).
    y_limit : float, optional
        Divergence bound of the normal experiment (default ``1000 max(|r|, |y^d|)``).
    nominal : bool
        Also record the noise-free ``J`` of every iterate (linear plants only).
    progress : bool
        Show a tqdm bar.

    Returns
    -------
    IFTResult

    Raises
    ------
    InputError
        On bad arguments, or if ``rho0`` does not stabilise the plant.
    InputTypeError
        If ``plant`` or ``structure`` has the wrong type.

    Notes
    -----
    Not in T: IFT is the iterative alternative that T chapter 1 (§1.2.1) contrasts with its one-shot
    methods; the algorithm follows B §2.1-§2.2.  Each iteration runs the normal experiment ``r^1 = r``
    and the gradient experiment
    ``r^2 = r - y^1(rho_i)`` with the controller ``C(rho_i)`` (B §2.1, one-degree-of-freedom case).
    ``ytilde = y^1 - y^d`` is a perfect realisation of the error, and
    ``est[dy/drho] = (1/C) dC/drho y^2``, ``est[du/drho] = (1/C) dC/drho u^2``, so
    ``est[dJ/drho]`` (B (6)) is unbiased: the noise of the gradient experiment is independent of
    ``ytilde``.  The update is (7) with ``R_i`` (8).  For a strictly proper ``C`` the filter ``1/C``
    is an advance; the experiments then run a few samples longer than ``r`` (the last value of ``r``
    held) and the criterion uses the first ``N`` samples.

    The normal experiment of ``rho_{i+1}`` is the first experiment of iteration ``i+1``, so ``n``
    iterations cost ``2n + 1`` experiments (``3n + 1`` with ``hessian="unbiased"``), plus the
    experiments of rejected steps.

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import plants, structures, qtf

    A PI controller can make the first-order loop equal to ``M`` exactly:

    >>> G = qtf([0, 0.5], [1, -0.5], 1)
    >>> M = qtf([0, 0.6], [1, -0.4], 1)
    >>> res = ift(plants.LinearPlant(G), structures.pid(1.0, terms="pi"), [0.2, 0.1], r=np.ones(30), M=M,
    ...           iterations=8)
    >>> res.experiments, np.round(res.rho, 4)
    (17, array([0.6, 0.6]))
    """
    check_common(iterations, direction, lam, hessian, max_halvings)
    C = as_rational(structure, "structure")
    rho0 = check_rho(rho0, C.n_params)
    Ts, r, ydes, N, s, wy_of, wu_of, Lyc, Luc, lim = prepare_run(plant, r, M, yd, weights, weights_u, Ly, Lu, scale,
                                                            y_limit)
    runner = Runner(plant, seed, lim)
    prob = TwoDOFProblem(runner, C, C, True, r, ydes, C.num_delay, False)
    prob.admissible = lambda rho: admissible(C, [C], rho)
    settings = dict(direction=direction, hessian=hessian, lam=lam, scale=scale, N=N, experiment_length=N + C.num_delay,
                    experiments_per_iteration=2 if hessian == "biased" else 3)
    return descend(prob, rho0, iterations=int(iterations), step=step, direction=direction, lam=lam, wy_of=wy_of,
                    wu_of=wu_of, Ly=Lyc, Lu=Luc, s=s, hessian=hessian, max_halvings=int(max_halvings), tol=tol,
                    nominal=nominal, progress=progress, bfgs_init=bfgs_init, method="IFT 1-DOF",
                    make_controller=lambda rho: C.controller(rho, Ts), settings=settings, runner=runner,
                    desc="IFT")


def ift2(plant, Cr, Cy, rho0, *, r, M=None, yd=None, iterations=10, step=1.0, direction="gauss-newton", lam=0.0,
         weights=None, seed=None, weights_u=None, Ly=None, Lu=None, scale="mean", hessian="biased",
         reuse_normal=False, bfgs_init="identity", max_halvings=10, tol=None, y_limit=None, nominal=True,
         progress=False):
    """Iterative Feedback Tuning of a 2-DOF controller ``u = C_r(rho) r - C_y(rho) y`` (B §2.1, Fig. 2.1).

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
    Cr, Cy : Structure or Rational
        Feedforward and feedback controllers over one parameter vector (the same ``n_params``; use
        :meth:`Rational.from_structure` with ``indices`` to place separate parameters).
    rho0 : array_like
        Initial, stabilising parameters.
    reuse_normal : bool
        Use the normal experiment in place of the third experiment ``y^3`` (exact without noise,
        biased with noise; B §2.1.2 does so for a noise-free simulation).  Saves one experiment per
        iteration.
    r, M, yd, iterations, step, direction, lam, weights, seed, weights_u, Ly, Lu, scale, hessian, bfgs_init, \
max_halvings, tol, y_limit, nominal, progress
        As in :func:`ift`.

    Returns
    -------
    IFTResult
        ``controller`` is the pair ``(C_r, C_y)``.

    Notes
    -----
    Not in T (see :func:`ift`).  Three experiments per iteration (B §2.1): ``r^1 = r``,
    ``r^2 = r - y^1(rho_i)``, ``r^3 = r``.
    ``ytilde = y^1 - y^d``; with ``T_0 y ~ y^3 - y^2``,

        est[dy/drho] = (1/C_r) [ (dC_r/drho - dC_y/drho) y^3 + dC_y/drho y^2 ],

    and the same with ``u`` for ``du/drho``.  The noises of the three experiments are independent,
    so the gradient estimate is unbiased.  ``C_r`` must have a minimum-phase numerator (``1/C_r`` is a
    filter).

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import plants, qtf
    >>> from ddmrc.iterative import Rational

    ``C_r = rho_1/(1 - q^-1)``, ``C_y = (rho_2 + rho_3 q^-1)/(1 - q^-1)`` match ``M`` exactly at
    ``rho = (1.2, 2.2, -1)``:

    >>> G = qtf([0, 0.5], [1, -0.5], 1)
    >>> M = qtf([0, 0.6], [1, -0.4], 1)
    >>> Cr = Rational([[1, 0], [0, 0], [0, 0]], den0=[1, -1])
    >>> Cy = Rational([[0, 0], [1, 0], [0, 1]], den0=[1, -1])
    >>> res = ift2(plants.LinearPlant(G), Cr, Cy, [0.3, 0.5, -0.2], r=np.ones(40), M=M, iterations=8)
    >>> res.experiments, np.round(res.rho, 4)
    (25, array([ 1.2,  2.2, -1. ]))
    """
    check_common(iterations, direction, lam, hessian, max_halvings)
    Crr, Cyr = as_rational(Cr, "Cr"), as_rational(Cy, "Cy")
    if Crr.n_params != Cyr.n_params:
        raise InputError(f"`Cr` has {Crr.n_params} parameters and `Cy` {Cyr.n_params}: both must be written over the "
                         "same parameter vector (see Rational.from_structure(..., indices, n_params)).")
    rho0 = check_rho(rho0, Crr.n_params)
    Ts, r, ydes, N, s, wy_of, wu_of, Lyc, Luc, lim = prepare_run(plant, r, M, yd, weights, weights_u, Ly, Lu, scale,
                                                            y_limit)
    runner = Runner(plant, seed, lim)
    prob = TwoDOFProblem(runner, Crr, Cyr, False, r, ydes, Crr.num_delay, reuse_normal)
    per = (2 if reuse_normal else 3) if hessian == "biased" else (3 if reuse_normal else 5)
    settings = dict(direction=direction, hessian=hessian, lam=lam, scale=scale, N=N,
                    experiment_length=N + Crr.num_delay, experiments_per_iteration=per, reuse_normal=reuse_normal)
    return descend(prob, rho0, iterations=int(iterations), step=step, direction=direction, lam=lam, wy_of=wy_of,
                    wu_of=wu_of, Ly=Lyc, Lu=Luc, s=s, hessian=hessian, max_halvings=int(max_halvings), tol=tol,
                    nominal=nominal, progress=progress, bfgs_init=bfgs_init, method="IFT 2-DOF",
                    make_controller=lambda rho: (Crr.controller(rho, Ts), Cyr.controller(rho, Ts)),
                    settings=settings, runner=runner, desc="IFT 2-DOF")

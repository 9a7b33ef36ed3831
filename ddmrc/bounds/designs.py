"""The convex designs of T §3.5: CbT with the finite-data constraints of Theorems 3.6 and 3.7, and (3.32)."""

import time
from dataclasses import dataclass

import numpy as np

from ..correlation import correlation_problem
from ..exceptions import InfeasibleError, InputError, InputTypeError, SolverError
from ..plotting import new_axes, thesis_context
from ..results import TuningResult
from ..solve import solve_fir_bound, solve_line_bound
from ..stability import periodic_constraint
from ..structures import Structure
from .checks import check_experiment, decay_constants, integer_number, real_number
from .fir import fir_estimate, fir_hinfnorm, input_spectrum
from .realisation import fir_lmi_memory_bytes, km_hinfnorm, km_realisation
from .theorems import FiniteDataBound, line_radii, theorem36_bound, theorem37_bound

__all__ = ["BoundDesign", "design_theorem36", "design_theorem37", "design_fir_hinf"]


@dataclass(repr=False)
class BoundDesign(TuningResult):
    """Result of :func:`design_theorem36`, :func:`design_theorem37` or :func:`design_fir_hinf`: a :class:`TuningResult`.

    The fields of :class:`~ddmrc.results.TuningResult` with their meaning in these designs, and four more.

    Attributes
    ----------
    rho, controller, status, solve_time, structure, timings
        As in :class:`~ddmrc.results.TuningResult`.
    criterion : float
        Correlation criterion ``J_{N,l1}(rho)`` (2.31).
    delta_hat : float
        ``max_k |Delta-hat(e^{j w_k})|`` at the constraint lines.
    active : ndarray of bool
        Theorem 3.6: which constraint lines bind.  Theorem 3.7 and (3.32): one entry, whether the H-infinity
        constraint on the FIR model binds.
    frequencies : ndarray
        Constraint lines (rad/sample).
    Delta_hat : ndarray
        ``Delta-hat(e^{j w_k})`` at those lines.
    delta_N : float
        ``1 - c1 - c2 KM_inf``: the bound at the solution (for Theorem 3.6 at the lines with the
        largest grid term).
    method : str
        ``"Theorem 3.6"``, ``"Theorem 3.7"`` or ``"(3.32)"``.
    info : dict
        Design details (lines, ``Phi_r,min``, DC handling, FIR coefficients, ...).
    theorem : str
        ``"3.6"``, ``"3.7"`` or ``"(3.32)"``.
    bound : FiniteDataBound
        ``c1``, ``c2`` of the theorem.
    t : float
        The solver's bound ``t >= ||(1 - Ms)K(rho)||_inf`` (equal to it when a constraint is active;
        otherwise any feasible value is optimal and ``KM_inf`` is the one to read).
    KM_inf : float
        ``||(1 - Ms)K(rho)||_inf`` computed on a refined grid.
    fir_hinf : float or None
        ``||Delta-hat||_inf`` of the FIR model(s) (Theorem 3.7, (3.32)).

    Notes
    -----
    Stability is guaranteed with probability ``p`` (per line, see the module notes) by Theorem 3.6 or
    3.7 if the assumed ``A, gamma`` and ``sigma`` hold; ``delta_hat <= delta_N`` is what the solver
    enforced.
    """

    theorem: str = ""
    bound: FiniteDataBound = None
    t: float = float("nan")
    KM_inf: float = float("nan")
    fir_hinf: float = None

    def __repr__(self):
        rho = np.array2string(np.asarray(self.rho), precision=4, threshold=8)
        f = "" if self.fir_hinf is None else f", ||Delta-hat||_inf={self.fir_hinf:.4g}"
        return (f"BoundDesign(Theorem {self.theorem}: rho={rho}, delta_N={self.delta_N:.4g}, "
                f"delta_hat={self.delta_hat:.4g}{f}, ||(1-M)K||_inf={self.KM_inf:.4g}, status={self.status!r})")

    def plot(self, ax=None, Ts=None):
        """Plot ``|Delta-hat|`` against the bound the design enforced.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.
        Ts : float, optional
            Sampling time for the frequency axis in rad/s; by default the controller's ``dt``.

        Returns
        -------
        matplotlib.axes.Axes
            The axes.

        Notes
        -----
        Theorem 3.6: ``|Delta-hat(e^{j w_k})|`` at the lines against ``1 - c1_k - c2 t`` (active lines
        circled).  Theorem 3.7 and (3.32): the FIR model(s) ``|Gamma^T theta-hat|`` (3.31) at every frequency,
        the estimate at the lines, and ``delta_N``.
        """
        with thesis_context():
            ax = new_axes(ax, figsize=(6, 3.2))
            Ts = Ts if Ts is not None else (getattr(self.controller, "dt", 1.0) or 1.0)
            w = self.frequencies / Ts
            mag = np.abs(self.Delta_hat)
            if self.theorem == "3.6":
                ax.semilogx(w, mag, "k.-", ms=3, lw=0.8, label=r"$|\hat\Delta(e^{j\omega_k})|$")
                ax.semilogx(w, 1 - self.info["c1_lines"] - self.bound.c2 * self.t, color="0.5", ls="--",
                            label="bound of Theorem 3.6")
                if self.active is not None and self.active.any():
                    ax.plot(w[self.active], mag[self.active], "o", mfc="none", ms=7, color="k", label="active")
            else:
                nfft = 1 << 14
                wf = 2 * np.pi * np.arange(1, nfft // 2 + 1) / nfft
                for j, th in enumerate(self.info.get("thetas", [])):
                    ax.semilogx(wf / Ts, np.abs(np.fft.fft(th, nfft))[1: nfft // 2 + 1], "k-", lw=0.8,
                                alpha=1.0 if j == 0 else 0.5, label="FIR model (3.31)" if j == 0 else None)
                ax.semilogx(w, mag, "k.", ms=3, label=r"$|\hat\Delta(e^{j\omega_k})|$ at the lines")
                ax.axhline(self.delta_N, color="0.5", ls="--", label=r"$\delta_N$")
            ax.set_xlabel("frequency [rad/s]")
            ax.set_ylabel("magnitude")
            ax.legend(frameon=False)
        return ax


def _infeasible_msg(what, bound, extra=""):
    return (f"no controller in the structure satisfies {what}: the finite-data bound delta_N = 1 - c1 - c2 "
            f"||(1-M)K(rho)||_inf with c1 = {bound.c1:.4g} and c2 = {bound.c2:.4g} is too small (it is negative for "
            f"||(1-M)K||_inf > {bound.max_KM:.4g}).{extra} Use more periods n_p (c2 ~ 1/sqrt(n_p)), a lower "
            "probability p, a better signal-to-noise ratio or a stronger excitation (larger Phi_r,min), a longer "
            "period Np, or check A and gamma; a reference model the plant cannot follow makes it infeasible too "
            "(T §3.6.1).")


def _setup(experiment, M, structure, l1, Ms, L, F, instruments):
    check_experiment(experiment)
    if not isinstance(structure, Structure):
        raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
    ms = M if Ms is None else Ms
    prob, _, _ = correlation_problem(experiment, M, structure, l1=l1, F=F, instruments=instruments, L=L)
    km = km_realisation(structure, ms, experiment.Ts)
    return prob, km, ms


def _noise_args(A, gamma, p, sigma, Hv_inf):
    A, gamma = decay_constants(A, gamma)
    p = real_number(p, "p", low=0.0, high=1.0, low_open=True, high_open=True, hint="p is a probability.")
    sigma = real_number(sigma, "sigma", low=0.0, hint="sigma is the standard deviation of the output noise.")
    Hv_inf = real_number(Hv_inf, "Hv_inf", low=0.0)
    return A, gamma, p, sigma, Hv_inf


def _check_norm(norm, n_grid):
    if norm not in ("lmi", "grid"):
        raise InputError(f"`norm` must be 'lmi' (bounded real lemma) or 'grid' (sampled), got {norm!r}.")
    if norm == "grid":
        integer_number(n_grid, "n_grid", low=2)


def _result(theorem, structure, experiment, prob, rho, t, bound, ms, w, Dh, active, delta_N_fn, solve_time, timings,
            info, fir_hinf=None):
    KM = km_hinfnorm(structure, ms, rho)
    status = "optimal (constraints active)" if np.any(active) else "optimal"
    return BoundDesign(rho=rho, controller=structure.controller(rho, experiment.Ts), status=status,
                       criterion=prob.criterion(rho), delta_hat=float(np.max(np.abs(Dh))), active=np.asarray(active),
                       solve_time=solve_time, frequencies=w, Delta_hat=Dh, delta_N=float(delta_N_fn(KM)),
                       structure=structure, method="Theorem " + theorem if theorem[0] != "(" else theorem,
                       timings=timings, info=info, theorem=theorem, bound=bound, t=float(t), KM_inf=float(KM),
                       fir_hinf=fir_hinf)


def design_theorem36(experiment, M, structure, *, l1, A, gamma, p, sigma, Hv_inf=1.0, Ms=None, L="1-M", F=None,
                     instruments="two-sided", frequencies=None, norm="lmi", n_grid=1024, solver="CLARABEL",
                     solver_options=None, tol=1e-6):
    """CbT with the finite-data stability constraint of Theorem 3.6, solved as one convex problem.

    Minimises ``J_{N,l1}(rho)`` (2.31) subject to::

        |Delta-hat(e^{j w_k}, rho)| <= 1 - c1_k - c2 t   at the constraint lines,
        t >= ||(1 - Ms)K(rho)||_inf,

    with ``c2`` = :func:`noise_factor` (``Phi_r,min`` over the constraint lines) and
    ``c1_k = A gamma/(1-gamma)^2 r_k``, ``r_k`` = :func:`line_radii` (``pi/Np`` for T's full set of
    lines; the line next to the DC gap covers twice as much when DC is left out).

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data.
    M : control.TransferFunction
        Reference model.
    structure : Structure
        The controller structure.
    l1 : int
        Instrument lags of the correlation criterion.
    A, gamma : float
        ``|d(k)| <= A gamma^k`` for the impulse response of ``Delta`` (assumed; check a posteriori
        with :func:`decay_fit`).
    p : float
        Probability of the guarantee.
    sigma : float
        Standard deviation of the white noise ``e`` (``v = H_v e``); a priori information.
    Hv_inf : float
        ``||H_v||_inf`` (1 for white output noise).
    Ms : control.TransferFunction, optional
        Model of the stability condition (default ``M``, Lemma 3.1).
    L, F, instruments
        As in :func:`ddmrc.cbt` (default ``L="1-M"``, as in T §3.6.2).
    frequencies : array_like, optional
        Constraint lines (rad/sample); default the well-excited lines
        (:func:`ddmrc.stability.default_lines`: for a PRBS all but DC).  T's theorem uses all lines
        ``k = 0..floor((Np-1)/2)``: pass ``ddmrc.systems.dft_frequencies(Np)``.
    norm : {"lmi", "grid"}
        ``t >= ||(1 - Ms)K(rho)||_inf`` by the bounded real lemma on :func:`km_realisation` (exact), or
        by ``|(1 - Ms)K(rho)(e^{jw})| <= t`` on ``n_grid`` frequencies in ``[0, pi]`` (slightly
        optimistic between the grid points).
    n_grid : int
        Number of frequencies of ``norm="grid"``.
    solver : str
        cvxpy solver (``"CLARABEL"`` or ``"SCS"``).
    solver_options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    tol : float
        A line is reported active within ``tol`` of its bound.

    Returns
    -------
    BoundDesign
        ``delta_N`` is the smallest line bound ``1 - max_k c1_k - c2 ||(1 - Ms)K(rho)||_inf``.

    Raises
    ------
    InfeasibleError
        When no controller meets the bound (e.g. ``c1 >= 1``, or the noise term leaves no room).
        When the LMI solve fails numerically, as interior-point solvers may on infeasible problems,
        the problem with the grid norm (a relaxation) is solved: if it is infeasible, so is the LMI
        problem.
    SolverError
        When the solver fails otherwise.

    Notes
    -----
    The design T §3.5 proposes after Theorem 3.6: (3.16) with the bound of the theorem, convex
    because ``||(1 - M)K(rho)||_inf`` enters through an LMI.
    """
    _check_norm(norm, n_grid)
    A, gamma, p, sigma, Hv_inf = _noise_args(A, gamma, p, sigma, Hv_inf)
    t_start = time.perf_counter()
    prob, km, ms = _setup(experiment, M, structure, l1, Ms, L, F, instruments)
    con = periodic_constraint(experiment, structure, Ms=ms, frequencies=frequencies)
    k = con.info["lines"]
    Np = experiment.period
    Phi = input_spectrum(experiment)
    bound = theorem36_bound(A, gamma, p, sigma, Hv_inf, experiment.n_periods, Np, float(Phi[k].min()))
    Lip = A * gamma / (1 - gamma) ** 2
    c1k = Lip * line_radii(k, Np)
    info = {"lines": k, "c1_lines": c1k, "Phi_r_min": float(Phi[k].min()), "norm": norm, "L": Lip}
    worst = int(k[np.argmax(c1k)])
    where = (f" The largest grid term, {np.max(c1k):.3g} at line k = {worst}"
             + (" (next to the unconstrained DC line, which doubles its radius)" if 0 not in k and worst == k.min()
                else "") + ",")
    if np.max(c1k) >= 1:
        raise InfeasibleError(_infeasible_msg("Theorem 3.6", bound, where + " leaves no bound for any controller."))
    t_build = time.perf_counter()
    msg = _infeasible_msg("the constraints of Theorem 3.6 at the lines", bound, where + " and the noise term")
    out = solve_line_bound(prob, con.c, con.D, 1 - c1k, bound.c2, km, norm=norm, n_grid=n_grid, solver=solver,
                           solver_options=solver_options, infeasible=msg)
    r, tv, st = out.rho, out.t, out.solve_time
    Dh = con.values(r)
    active = np.abs(Dh) >= (1 - c1k - bound.c2 * tv) * (1 - tol) - tol
    info.update(solver_status=out.status)
    timings = {"build": t_build - t_start, "solve": st, "total": time.perf_counter() - t_start}
    return _result("3.6", structure, experiment, prob, r, tv, bound, ms, con.w, Dh, active,
                   lambda KM: 1 - np.max(c1k) - bound.c2 * KM, st, timings, info)


def _fir_models(fe, dc, c2=0.0, half_width=0.0):
    """FIR models ``theta = a + B rho + e t``: T's (3.31) (``dc="data"``), the DC line replaced by
    ``Re Delta-hat_1`` (``"line1"``) or by the two ends of ``Re Delta-hat_1 +- (half_width + c2 t)`` (``"robust"``)."""
    Np = fe.Np
    if dc == "data":
        return [(fe.theta0, -fe.Theta, np.zeros(Np))]
    ones = np.ones(Np) / Np
    th0 = fe.theta0 - ones * np.real(fe.c[0])            # the DC line removed ...
    Th = -fe.Theta + np.outer(ones, np.real(fe.D[0]))
    s0, s1 = np.real(fe.c[1]), -np.real(fe.D[1])          # ... and replaced by s(rho) = Re Delta-hat_1
    if dc == "line1":
        return [(th0 + ones * s0, Th + np.outer(ones, s1), np.zeros(Np))]
    return [(th0 + ones * (s0 + sg * half_width), Th + np.outer(ones, s1), sg * c2 * ones) for sg in (1, -1)]


def _check_fir_args(dc, allowed, hinf, oversample, max_iter):
    if dc not in allowed:
        raise InputError(f"`dc` must be one of {', '.join(repr(a) for a in allowed)}, got {dc!r}.")
    if hinf not in ("lmi", "cutting-plane"):
        raise InputError(f"`hinf` must be 'lmi' (bounded real lemma) or 'cutting-plane', got {hinf!r}.")
    integer_number(oversample, "oversample", low=2)
    integer_number(max_iter, "max_iter", low=1)


def _fir_finish(theorem, experiment, structure, prob, ms, fe, models, out, bound, delta_fn, info, t_start, t_build):
    r, tv, sec = out.rho, out.t, out.solve_time
    thetas = [a + B @ r + e * (0.0 if np.isnan(tv) else tv) for a, B, e in models]
    fir_h = max(fir_hinfnorm(th) for th in thetas)
    kk = np.arange(1, (experiment.period - 1) // 2 + 1)
    w = 2 * np.pi * kk / experiment.period
    Dh = fe.line_values(r)[kk]
    dv = delta_fn(0.0 if np.isnan(tv) else tv)
    info.update(solver_status=out.status, iterations=out.iterations, thetas=thetas, fir=fe, n_cuts=out.n_cuts)
    timings = {"build": t_build - t_start, "solve": sec, "total": time.perf_counter() - t_start}
    return _result(theorem, structure, experiment, prob, r, tv, bound, ms, w, Dh,
                   np.array([fir_h >= dv * (1 - 1e-4) - 1e-6]), delta_fn, sec, timings, info,
                   fir_hinf=float(fir_h))


def _fir_solve(prob, Np, models, delta0, c2, km, norm, n_grid, hinf, solver, solver_options, tol, max_iter,
               oversample, max_memory, infeasible, theorem, dc):
    """:func:`ddmrc.solve.solve_fir_bound`, refused beforehand when the LMI would not fit in ``max_memory``."""
    if hinf == "lmi":
        need = len(models) * fir_lmi_memory_bytes(Np)
        if solver == "CLARABEL" and need > max_memory:
            raise SolverError(f"the bounded-real-lemma LMI of the FIR model has size {Np + 1} ({len(models)} of them); "
                              f"Clarabel would need about {need / 1e9:.1f} GB for its KKT system (limit "
                              f"{max_memory / 1e9:.1f} GB, `max_memory`). Use hinf='cutting-plane' (the same optimum "
                              "by second-order cones) or solver='SCS'.")
    if dc == "data":
        infeasible += (" The FIR model (3.31) uses the DC line, which a PRBS excites Np + 1 times less than the "
                       "others (Phi_r(0) = 1/Np): try dc='robust' (Theorem 3.7) or dc='line1'.")
    return solve_fir_bound(prob, Np, models, delta0, c2, km, norm=norm, n_grid=n_grid, hinf=hinf, solver=solver,
                           solver_options=solver_options, tol=tol, max_iter=max_iter, oversample=oversample,
                           infeasible=infeasible, what=f"the {theorem} design")


def design_theorem37(experiment, M, structure, *, l1, A, gamma, p, sigma, Hv_inf=1.0, Ms=None, L="1-M", F=None,
                     instruments="two-sided", dc="robust", hinf="cutting-plane", norm="lmi", n_grid=1024,
                     solver="CLARABEL", solver_options=None, tol=1e-6, max_iter=60, oversample=16, max_memory=6e9):
    """CbT with the finite-data stability constraint of Theorem 3.7 (FIR model, all frequencies).

    Minimises ``J_{N,l1}(rho)`` (2.31) subject to::

        ||Delta-hat(rho)||_inf <= 1 - c1 - c2 t,    t >= ||(1 - Ms)K(rho)||_inf,

    where ``Delta-hat(e^{jw}, rho) = Gamma(e^{jw})^T theta-hat(rho)`` is the FIR model (3.31)-(3.32) of
    length ``Np`` (:func:`fir_estimate`), ``c1`` = :func:`truncation_error` and ``c2`` = :func:`noise_factor`.

    Parameters
    ----------
    experiment, M, structure, l1, A, gamma, p, sigma, Hv_inf, Ms, L, F, instruments
        As in :func:`design_theorem36`.
    dc : {"robust", "data"}
        ``"data"``: the FIR model of all ``Np`` lines, as T defines it, with ``Phi_r,min`` over all
        lines.  For a PRBS ``Phi_r(0) = 1/Np``: the DC line is ``sqrt(Np)`` times noisier, and so is the
        noise term.  ``"robust"`` (default): the DC value of the FIR model is only known to lie in
        ``Re Delta-hat(e^{j w_1}) +- (c2 t + A gamma/(1-gamma)^2 w_1)`` (the noise at line 1 and the change
        of ``Delta`` over ``[0, w_1]``, ``w_1 = 2 pi/Np``); the constraint is imposed on the FIR models at
        both ends of the interval, which covers every value in it (the norm is convex in the DC
        value), and ``Phi_r,min`` is taken over the lines ``k != 0``.
    hinf : {"cutting-plane", "lmi"}
        ``"lmi"``: the bounded real lemma on the shift-register realisation of the FIR model
        (:func:`ddmrc.solve.fir_brl_constraints`), one LMI of size ``Np + 1`` per model (``O(Np^6)`` work for an
        interior-point solver).  ``"cutting-plane"`` (default): the same semi-infinite constraint
        ``|Delta-hat(e^{jw})| <= bound`` for all ``w``, imposed at a working set of frequencies (first the
        DFT lines) that grows by the violated local maxima of ``|Delta-hat|`` (found on an
        ``oversample * Np`` FFT grid and refined) until no frequency violates it by more than ``tol``
        (relative): the optimum of the LMI problem, by second-order cones.
    norm, n_grid
        ``t >= ||(1 - Ms)K(rho)||_inf``, as in :func:`design_theorem36`.
    solver : str
        cvxpy solver.  For the LMI ``"CLARABEL"`` (accurate; its dense KKT block needs about
        ``2 Np^4`` bytes) or ``"SCS"`` (first order).
    solver_options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    tol : float
        Relative tolerance of the cutting-plane scheme.
    max_iter : int
        Iterations of the cutting-plane scheme.
    oversample : int
        FFT oversampling of the frequency check of the cutting-plane scheme.
    max_memory : float
        With ``hinf="lmi"`` and Clarabel, refuse (:class:`~ddmrc.SolverError`) when the KKT system
        would need more bytes than this (:func:`fir_lmi_memory_bytes`).

    Returns
    -------
    BoundDesign
        ``fir_hinf`` holds ``||Delta-hat||_inf`` of the FIR model (the larger of the two with
        ``dc="robust"``), computed on a refined grid; ``info["thetas"]`` the FIR coefficients.

    Raises
    ------
    InfeasibleError
        When no controller meets the bound.
    SolverError
        When the solver fails or the cutting planes do not converge.

    Notes
    -----
    T's probability ``p`` is per frequency (the Rayleigh bound (A.3) at one line), and for the FIR
    model it relies on the asymptotic independence of the real and imaginary parts (T's remark after
    (A.8)).
    """
    _check_norm(norm, n_grid)
    _check_fir_args(dc, ("robust", "data"), hinf, oversample, max_iter)
    A, gamma, p, sigma, Hv_inf = _noise_args(A, gamma, p, sigma, Hv_inf)
    t_start = time.perf_counter()
    prob, km, ms = _setup(experiment, M, structure, l1, Ms, L, F, instruments)
    Np = experiment.period
    fe = fir_estimate(experiment, structure, Ms=ms)
    lines = np.arange(Np) if dc == "data" else np.arange(1, Np)
    bound = theorem37_bound(A, gamma, p, sigma, Hv_inf, experiment.n_periods, Np, float(fe.Phi_r[lines].min()))
    Lip = A * gamma / (1 - gamma) ** 2
    hw = Lip * 2 * np.pi / Np
    info = {"dc": dc, "hinf": hinf, "norm": norm, "Phi_r_min": float(fe.Phi_r[lines].min()), "L": Lip,
            "dc_half_width": hw if dc == "robust" else None}
    if bound.c1 >= 1:
        raise InfeasibleError(_infeasible_msg("Theorem 3.7", bound, f" Here the truncation term alone is "
                                              f"{bound.c1:.3g} >= 1."))
    models = _fir_models(fe, dc, bound.c2, hw)
    t_build = time.perf_counter()
    extra = (f" With dc='robust' the DC value is uncertain by +-(c2 t + {hw:.3g}) (A gamma/(1-gamma)^2 w_1), "
             "which the bound must also absorb at w = 0." if dc == "robust" else "")
    out = _fir_solve(prob, Np, models, 1 - bound.c1, bound.c2, km, norm, n_grid, hinf, solver, solver_options, tol,
                     max_iter, oversample, max_memory,
                     _infeasible_msg("||Delta-hat||_inf <= delta_N of Theorem 3.7 (FIR model)", bound, extra),
                     "3.7", dc)
    return _fir_finish("3.7", experiment, structure, prob, ms, fe, models, out, bound,
                       lambda KM: 1 - bound.c1 - bound.c2 * KM, info, t_start, t_build)


def design_fir_hinf(experiment, M, structure, *, l1, delta_N, Ms=None, L="1-M", F=None, instruments="two-sided",
                    dc="line1", hinf="cutting-plane", solver="CLARABEL", solver_options=None, tol=1e-6, max_iter=60,
                    oversample=16, max_memory=6e9):
    """CbT with ``||Delta-hat||_inf <= delta_N`` at *all* frequencies for the FIR model (3.31)-(3.32).

    A fixed bound, without the finite-data terms of Theorem 3.7 (:func:`design_theorem37`).

    Parameters
    ----------
    experiment, M, structure, l1, Ms, L, F, instruments
        As in :func:`design_theorem36`.
    delta_N : float
        Bound, in (0, 1].
    dc : {"line1", "data"}
        ``"data"``: T's model of all lines; ``"line1"`` (default): the DC line, which a PRBS hardly
        excites, replaced by ``Re Delta-hat(e^{j w_1})``.
    hinf, solver, solver_options, tol, max_iter, oversample, max_memory
        As in :func:`design_theorem37`.

    Returns
    -------
    BoundDesign
        With ``theorem="(3.32)"`` and ``bound.c1 = 1 - delta_N``, ``bound.c2 = 0``.

    Raises
    ------
    InfeasibleError
        When no controller satisfies the constraint.
    SolverError
        When the solver fails or the cutting planes do not converge.

    Notes
    -----
    T (3.32): "The constraint ``||Delta-hat||_inf < 1`` can be implemented using an LMI based on a
    state-space representation of the FIR model ([8], chapter 2, bounded real lemma)".
    """
    _check_fir_args(dc, ("line1", "data"), hinf, oversample, max_iter)
    delta_N = real_number(delta_N, "delta_N", low=0.0, high=1.0, low_open=True, hint="Theorem 3.1 needs delta_N <= 1.")
    t_start = time.perf_counter()
    prob, _, ms = _setup(experiment, M, structure, l1, Ms, L, F, instruments)
    fe = fir_estimate(experiment, structure, Ms=ms)
    models = _fir_models(fe, dc)
    bound = FiniteDataBound("(3.32)", 1 - delta_N, 0.0, {"delta_N": delta_N})
    t_build = time.perf_counter()
    out = _fir_solve(prob, experiment.period, models, delta_N, 0.0, None, "lmi", 256, hinf, solver, solver_options,
                     tol, max_iter, oversample, max_memory,
                     f"no controller in the structure satisfies ||Delta-hat||_inf <= {delta_N:.4g} for the FIR model "
                     "(3.32): reconsider the reference model (T §3.6.1) or delta_N.", "(3.32)", dc)
    return _fir_finish("(3.32)", experiment, structure, prob, ms, fe, models, out, bound, lambda KM: delta_N,
                       {"dc": dc, "hinf": hinf}, t_start, t_build)

"""Controller identification on the scheme of T Fig 2.4: PEM (T §2.3, §5.1.1) and the inverse controller (§5.1.3).

:func:`pem` identifies ``K(rho)`` from ``y_c = (1 - M)^2 y`` to ``s = (1 - M) M r`` with a Box-Jenkins or
the tailor-made noise model (2.22); :func:`inverse_controller` identifies ``K^{-1}(rho)`` from the
noise-free ``s`` to the noisy ``y_c`` (error (5.10)).  Both start from CbT or the least squares (2.23)
and finish with the engine of :mod:`ddmrc.identification.engine`; the result is a
:class:`~ddmrc.results.TuningResult` with the stability estimate ``delta-hat`` on the same data.
"""

import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from ..correlation import correlation_problem
from ..design import check_estimator_data
from ..exceptions import InputError, InputTypeError
from ..results import tuning_result
from ..solve import SolveOutcome
from ..stability import stability_constraint
from ..systems import (
    as_tf,
    check_model,
    check_one_minus,
    one_minus,
    polyval_q,
    qcoeffs,
    remove_unit_roots,
    roots_q,
)
from .engine import (
    check_length,
    check_noise_orders,
    filter_q,
    hannan_rissanen,
    is_stable_q,
    max_root,
    one_blas_thread,
    pem_fit,
)

__all__ = ["pem", "inverse_controller"]


class _LinearPart:
    """``w = phi^T rho`` (T (2.19)): the controller ``K(rho)`` acting on ``y_c``."""

    def __init__(self, phi, cyclic=False):
        self.phi = phi
        self.n = phi.shape[0]
        self.cyclic = cyclic

    def w(self, th):
        return th @ self.phi

    def dfilt(self, th, w, C, D):
        return filter_q(D, C, self.phi, self.cyclic)


class _InversePart:
    """``w = P / N(rho) x`` with ``N(rho) = rho^T nums``: ``K^{-1}(rho)`` (T §5.1.3), ``rho`` in the denominator."""

    def __init__(self, x, nums, P, cyclic=False):
        self.x, self.nums, self.P = x, nums, P
        self.n = nums.shape[0]
        self.cyclic = cyclic

    def w(self, th):
        Nr = th @ self.nums
        if Nr[0] == 0 or not np.isfinite(Nr).all() or not is_stable_q(Nr):
            return None
        return filter_q(self.P, Nr, self.x, self.cyclic)

    def dfilt(self, th, w, C, D):
        # dw/drho_i = -(nums_i / N) w
        Nr = th @ self.nums
        z = filter_q(D, np.convolve(C, Nr), w, self.cyclic)
        if not self.cyclic:
            return -np.array([lfilter(n, [1.0], z) for n in self.nums])
        N = z.size
        w = 2 * np.pi * np.arange(N // 2 + 1) / N
        resp = np.array([polyval_q(n, w) for n in self.nums])
        return -np.fft.irfft(resp * np.fft.rfft(z), N, axis=-1)



# ----------------------------------------------------------------------------------------------------------------
# controller identification on the scheme of T Fig 2.4


def _cyclic(num, den, x):
    N = x.size
    w = 2 * np.pi * np.arange(N) / N
    return np.real(np.fft.ifft(polyval_q(num, w) / polyval_q(den, w) * np.fft.fft(x)))


@dataclass
class _Scheme:
    """Signals of T Fig 2.4 for one experiment, and the model pieces."""

    exp: object
    mn: np.ndarray
    md: np.ndarray
    onum: np.ndarray
    oden: np.ndarray
    cyclic: bool


def _setup(experiment, M, structure, noise, cyclic, name):
    check_estimator_data(experiment, structure, "structures.integral(5)")
    if experiment.closed_loop:
        raise InputError(f"{name} needs open-loop data (T Fig 2.1, u = r; T §2.3 and §5.1 consider only "
                         "open-loop experiments on stable plants); the Experiment has closed-loop signals u1/u2. "
                         "Use ddmrc.cbt for closed-loop data.")
    nc, nd = check_noise_orders(noise)
    mn, md = check_model(M, experiment.Ts, "M")
    check_one_minus(mn, md, "M")
    onum, oden = one_minus(mn, md)
    structure.reduce_filter(onum, "1 - M")            # raises if 1 - M lacks the zeros at 1 the integrators need
    cyc = experiment.periodic if cyclic is None else bool(cyclic)
    if cyc and not experiment.periodic:
        raise InputError("`cyclic=True` needs periodic data (declare `period` in the Experiment).")
    return _Scheme(experiment, mn, md, onum, oden, cyc), nc, nd


def _filt(sc, num, den, x):
    """``num/den x``: in periodic steady state (cyclic) or from rest."""
    return _cyclic(num, den, x) if sc.cyclic else lfilter(num, den, x)


def _s_yc(sc):
    o2n, o2d = np.convolve(sc.onum, sc.onum), np.convolve(sc.oden, sc.oden)
    s = _filt(sc, np.convolve(sc.onum, sc.mn), np.convolve(sc.oden, sc.md), sc.exp.r)
    yc = _filt(sc, o2n, o2d, sc.exp.y)
    return s, yc


def _phi(sc, structure):
    o2n, o2d = np.convolve(sc.onum, sc.onum), np.convolve(sc.oden, sc.oden)
    if not sc.cyclic:
        return structure.filter(sc.exp.y, o2n, o2d, name="(1 - M)^2")
    N = sc.exp.N
    w = 2 * np.pi * np.arange(N) / N
    P = structure.freqresp_times(w, o2n, o2d, name="(1 - M)^2")
    return np.real(np.fft.ifft(P * np.fft.fft(sc.exp.y), axis=1))


def _initial_rho(sc, M, structure, init, l1, s, phi):
    """Initial controller: CbT (consistent), least squares (2.23), or given."""
    if isinstance(init, str):
        if init == "ls":
            return np.linalg.lstsq(phi.T, s, rcond=None)[0], "least squares (2.23)"
        if init == "cbt":
            n = structure.n_params
            if l1 is None:
                l1 = max(25, n)
                if sc.exp.periodic:
                    l1 = min(l1, (sc.exp.period - 1) // 2)
                else:
                    l1 = min(l1, sc.exp.N // 4)
            prob = correlation_problem(sc.exp, M, structure, l1=l1, L="1-M", instruments="two-sided").least_squares
            return np.linalg.lstsq(prob.A, prob.b, rcond=None)[0], f"CbT (2.31), l1 = {l1}"
        raise InputError(f"`init` must be 'cbt', 'ls' or an array of {structure.n_params} parameters, got {init!r}.")
    rho = np.asarray(init, dtype=float).ravel()
    if rho.size != structure.n_params or not np.all(np.isfinite(rho)):
        raise InputError(f"`init` must have {structure.n_params} finite entries (one per parameter), got "
                         f"{rho.size}.")
    return rho, "given"


def _finish(sc, M, structure, fit, rho_init, init_name, method, t0, t1, info, l2, status=None):
    exp = sc.exp
    rho = fit.theta
    ok = fit.converged
    if status is None:
        status = "optimal" if ok else f"not converged ({fit.message})"
    if not exp.periodic and l2 is None:
        # the reported Delta-hat only: a default window that the data cannot support (e.g. a repeated PRBS
        # whose windowed spectrum vanishes at some frequencies) is narrowed until the estimate exists
        l2 = max(structure.n_params, min(exp.N // 10, 100))
        while True:
            try:
                con = stability_constraint(exp, structure, delta_N=None, Ms=M, l2=l2)
                break
            except InputError:
                if l2 <= structure.n_params:
                    raise
                l2 = max(structure.n_params, l2 // 2)
        info = {**info, "l2": l2}
    else:
        con = stability_constraint(exp, structure, delta_N=None, Ms=M, l2=l2)
    t2 = time.perf_counter()
    out = SolveOutcome(rho=rho, status=status, criterion=fit.loss, active=None, iterations=fit.nfev,
                       working_set=None, solve_time=fit.time)
    extra = {"converged": ok, "nfev": fit.nfev, "njev": fit.njev, "message": fit.message, "loss": fit.loss,
             "noise_model": (fit.C, fit.D), "init": rho_init, "init_method": init_name,
             "cov": None if fit.cov is None else fit.cov[: structure.n_params, : structure.n_params],
             "cyclic": sc.cyclic}
    extra.update(info)
    return tuning_result(out, con, structure, exp.Ts, delta_N=None, method=method,
                         timings={"reduce": t1 - t0, "solve": fit.time, "total": t2 - t0}, info=extra)


@one_blas_thread
def pem(experiment, M, structure, *, noise=(2, 2), tailor_made=False, init="cbt", l1=None, cyclic=None,
        max_nfev=200, tol=1e-10, l2=None):
    """Controller identification by a prediction-error method on the scheme of T Fig 2.4.

    With open-loop data, ``F = 1`` and ``L = 1 - M`` (T §2.3), the ideal controller maps the
    noise-free ``y_c^*`` to ``s = (1 - M) M r``; the measured ``y_c = (1 - M)^2 y`` carries the noise
    ``(1 - M)^2 v`` (2.18).  The model is ``s(t) = K(rho) y_c(t) + H e(t)`` with ``K(rho)`` in
    ``structure`` and

    * ``tailor_made=False``: ``H = C/D`` independent of ``rho``, the Box-Jenkins structure T uses in
      Table 5.1; prediction error ``eps = (D/C)(s - phi^T rho)``, ``phi = beta y_c`` (2.19)-(2.20);
    * ``tailor_made=True``: ``H(eta, rho) = K(rho) H_p(eta)``, ``H_p = C/D`` (T (2.22));
      ``eps = (D/(C K(rho)))(s - K(rho) y_c) = (D/C)(K^{-1}(rho) s - y_c)``.

    Parameters
    ----------
    experiment : Experiment
        Open-loop data of a stable plant.  Non-periodic data are filtered from zero initial state,
        as T does (§5.2.2: "the first periods, i.e. from zero initial state").  Periodic data (in
        periodic steady state) are filtered cyclically, every filter including the ``rho``-dependent
        ones and the noise model (``cyclic``).
    M : control.TransferFunction
        Reference model.
    structure : Structure
        Controller parameterisation ``K(rho) = beta^T rho`` (integrators are cancelled against the
        zeros of ``(1 - M)^2`` at 1).
    noise : (int, int)
        Orders ``(nc, nd)`` of ``C`` and ``D``.
    tailor_made : bool
        Use T's tailor-made noise model ``K(rho) C/D``.
    init : {"cbt", "ls"} or array_like
        Initial controller: CbT (2.31) with two-sided instruments ``r(t+l1) .. r(t-l1)`` and
        ``L = 1 - M`` (consistent, the default), the least squares (2.23) (biased), or given
        parameters.  The noise model starts from Hannan-Rissanen on the initial residual.
    l1 : int, optional
        Lags of the CbT initialisation (default ``max(25, n_params)``, at most ``(Np - 1)/2`` for
        periodic data or ``N/4``).
    cyclic : bool, optional
        Filter the measured signals in periodic steady state (default for periodic data).
    max_nfev : int
        Largest number of residual evaluations.
    tol : float
        Solver tolerances (``ftol = xtol = gtol``).
    l2 : int, optional
        Spectral window half-width of the reported stability estimate for non-periodic data.

    Returns
    -------
    TuningResult
        ``criterion`` is the mean squared prediction error; ``status`` is ``"optimal"`` when the solver
        converged.  ``info`` holds ``converged``, ``nfev``, ``njev``, ``message``, ``noise_model``
        ``(C, D)``, ``init`` (the initial ``rho``), ``init_method`` and ``cov`` (asymptotic covariance
        of ``rho``).  ``delta_hat`` is the estimate of the stability condition (3.7)/(3.15) at the
        default frequencies, with ``Ms = M``.

    Raises
    ------
    InputError
        Closed-loop data; ``noise`` not a pair of non-negative integers; ``M`` unstable, improper, or
        without the zeros of ``1 - M`` at 1 that the structure's integrators need; too few data for
        the number of parameters; a bad ``init``; for ``tailor_made=True``, an initial controller
        with zeros outside the unit circle that cannot be mirrored inside within the structure.
    InputTypeError
        ``experiment`` or ``structure`` of the wrong type.

    Notes
    -----
    Both criteria are non-convex in ``rho`` (T §2.3.2).  In Case C1 the Box-Jenkins variant is
    consistent only if ``C/D`` can represent ``K^* (1 - M)^2 H_v`` (T: "if the order of the noise
    model is sufficiently large"); the tailor-made one is consistent for any ``C/D`` and reaches the
    Cramér-Rao bound (5.1)-(5.3) when ``C/D = (1 - M)^2 H_v``.  Its prediction error is, sample for
    sample, the error (5.10) of :func:`inverse_controller` with ``L_i = M (1 - M)`` (and the sign
    reversed), so the two give the same estimate; ``K^{-1}(rho)`` must be stable (the zeros of
    ``K(rho)`` inside the unit circle), which the optimiser enforces.

    Examples
    --------
    Case C1 of T §5.2.2 without noise, from a perturbed initial controller:

    >>> import numpy as np
    >>> from ddmrc import plants, signals, structures
    >>> from ddmrc.systems import closed_loop
    >>> G = plants.benchmarks.flexible_transmission_nmp()
    >>> K = structures.integral(5)
    >>> rho0 = np.array([0.2045, -0.2715, 0.2931, -0.2396, 0.1643, 0.0084])
    >>> M = closed_loop(G, K.controller(rho0))[0]
    >>> exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(7, 8))
    >>> res = pem(exp, M, K, tailor_made=True, init=1.1 * rho0)
    >>> res.status, bool(np.allclose(res.rho, rho0, atol=1e-8))
    ('optimal', True)
    """
    t0 = time.perf_counter()
    name = "pem"
    sc, nc, nd = _setup(experiment, M, structure, noise, cyclic, name)
    if not isinstance(tailor_made, (bool, np.bool_)):
        raise InputTypeError(f"`tailor_made` must be True or False, got {tailor_made!r}.")
    n = structure.n_params + nc + nd
    check_length(experiment.N, n, "the data")
    s, yc = _s_yc(sc)
    phi = _phi(sc, structure)
    rho0, iname = _initial_rho(sc, M, structure, init, l1, s, phi)
    if tailor_made:
        part, yy, rho0, info = _inverse_part(sc, structure, s, yc, rho0)
        method = "PEM (tailor-made)"
    else:
        part = _LinearPart(phi, sc.cyclic)
        yy = s
        info = {}
        method = "PEM (Box-Jenkins)"
    C0, D0 = hannan_rissanen(yy - part.w(rho0), nc, nd)
    t1 = time.perf_counter()
    fit = pem_fit(part, yy, nc, nd, rho0, C0, D0, cyclic=sc.cyclic, max_nfev=max_nfev, tol=tol)
    status = None
    if tailor_made:
        status = _inverse_status(fit, structure, info)
    return _finish(sc, M, structure, fit, rho0, iname, method, t0, t1, info, l2, status)


def _common_delay(nums):
    d = 0
    while d < nums.shape[1] and np.all(nums[:, d] == 0):
        d += 1
    return d


def _mirror_numerator(rho, nums):
    """Parameters whose numerator has the zeros of ``rho^T nums`` outside the unit circle mirrored inside.

    ``|N(e^{jw})|`` is kept (each mirrored zero ``z`` scales the gain by ``|z|``); the result is
    projected on the structure's span.  Returns ``(rho, changed)``.
    """
    Nr = rho @ nums
    r = roots_q(Nr)
    if not r.size or np.all(np.abs(r) < 1):
        return rho, False
    out = np.abs(r) >= 1
    gain = Nr[0] * np.prod(np.abs(r[out]))
    r2 = np.where(out, 1 / np.conj(r), r)
    r2 = np.where(np.abs(r2) > 0.99, 0.99 * r2 / np.abs(r2), r2)
    Nn = gain * np.real(np.poly(r2))
    Nn = np.concatenate([Nn, np.zeros(nums.shape[1] - Nn.size)])
    rho2 = np.linalg.lstsq(nums.T, Nn, rcond=None)[0]
    return rho2, True


def _inverse_part(sc, structure, x, yout, rho0, P=None):
    """Plant part ``w = P/N(rho) x(t + d)`` for the output ``yout`` (and the possibly mirrored initial rho)."""
    nums = structure.nums
    d = _common_delay(nums)
    nums = nums[:, d:]
    if P is None:
        P = structure.full_den()
    if d and sc.cyclic:
        x = np.roll(x, -d)                               # K^{-1} = P q^d / N'(rho): advance the known input
    elif d:
        x = x[d:]
        yout = yout[: yout.size - d]
    info = {"inverse_delay": d}
    rho_m, changed = _mirror_numerator(rho0, nums)
    if changed:
        if max_root(rho_m @ nums) >= 1:
            raise InputError("the initial controller has zeros outside the unit circle, so K^{-1}(rho) is unstable "
                             "(T §5.1.3: the inverse of the controller needs to be stable), and mirroring them "
                             "inside leaves the structure's span. Give `init` with a minimum-phase controller, or "
                             "use ddmrc.cbt / ddmrc.vrft.")
        info["init_mirrored"] = True
        info["init_unmirrored"] = rho0
        rho0 = rho_m
    part = _InversePart(x, nums, P, sc.cyclic)
    return part, yout, rho0, info


def _inverse_status(fit, structure, info):
    nums = structure.nums[:, info["inverse_delay"]:]
    mr = max_root(fit.theta @ nums)
    info["inverse_max_pole"] = mr
    info["inverse_stable"] = bool(mr < 1 - 1e-6)
    if not fit.converged:
        return f"not converged ({fit.message})"
    if mr > 1 - 1e-4:
        return "stopped at the stability boundary of K^-1 (zeros of K on the unit circle)"
    return "optimal"


@one_blas_thread
def inverse_controller(experiment, M, structure, *, noise=(2, 2), L=None, init="cbt", l1=None, cyclic=None,
                       max_nfev=200, tol=1e-10, l2=None):
    """Identify the inverse of the controller, ``K^{-1}(rho)``, by a Box-Jenkins PEM (T §5.1.3, "Inv").

    The input ``s = (1 - M) M r`` is noise-free and the output ``y_c = (1 - M)^2 y`` noisy, so
    ``y_c = K^{-1}(rho) s + (C/D) e`` is a standard open-loop identification problem.  With
    ``K(rho) = rho^T n(q^-1) / (d(q^-1)(1 - q^-1)^m)`` (the structure's numerators over its full
    denominator), ``K^{-1}(rho) = d (1 - q^-1)^m / (rho^T n)``: ``rho`` enters the denominator, and the
    prediction error is ``eps = (D/C) L (y_c - K^{-1}(rho) s)``, the error (5.10) up to its sign.

    Parameters
    ----------
    experiment : Experiment
        Open-loop data (filtered from zero initial state unless periodic, as in :func:`pem`).
    M : control.TransferFunction
        Reference model.
    structure : Structure
        Controller parameterisation; if all its numerators start with ``k`` zero coefficients
        (a delay), ``K^{-1}`` contains ``q^k``, applied by advancing the known ``s``.
    noise : (int, int)
        Orders ``(nc, nd)`` of the noise model ``C/D``.
    L : None, "plant" or control.TransferFunction
        Filter of the error, ``eps = L (K^{-1} s - y_c)``: T's ``L_i / (M (1 - M))`` in (5.10).
        ``None``: ``L = 1``, i.e. ``L_i = M (1 - M)``.  ``"plant"``: ``L = 1/(1 - M)^2``, i.e.
        ``L_i = M/(1 - M)``: the directly parameterised plant model ``G(rho) = M/((1 - M) K(rho))``
        of the remark in T §5.1.3, ``eps = G(rho) r - y``, whose noise model is ``H_v`` itself (so
        ``noise=(0, 0)`` is efficient for white output noise); it needs ``1 - M`` to have no other
        zeros on or outside the unit circle than the ones at 1 that the integrators cancel.  A
        transfer function (stable) filters ``s`` and ``y_c``.
    init, l1, cyclic, max_nfev, tol, l2
        As in :func:`pem`.  An initial controller with zeros outside the unit circle is replaced by
        the one with those zeros mirrored inside (same ``|K(e^{jw})|``), noted in ``info``.

    Returns
    -------
    TuningResult
        ``status`` is ``"optimal"``, ``"not converged (...)"`` or
        ``"stopped at the stability boundary of K^-1 ..."`` (the estimate's numerator has zeros on
        the unit circle: the data ask for a non-minimum-phase controller, whose inverse this method
        cannot represent; use CbT or EIV then, T §5.2.1).  ``info`` holds ``inverse_stable``,
        ``inverse_max_pole`` (largest zero modulus of ``K``) and the items of :func:`pem`.

    Raises
    ------
    InputError
        As :func:`pem`; also an unstable ``L``, ``L="plant"`` with ``1 - M`` non-minimum-phase, or an
        initial controller whose non-minimum-phase zeros cannot be mirrored within the structure.
    InputTypeError
        ``experiment``, ``structure`` or ``L`` of the wrong type.

    Notes
    -----
    In Case C1 the estimate is consistent whatever the noise model (the input ``s`` is noise-free),
    and efficient, with the covariance ``P_i = P_p`` (5.13)-(5.14) of the Cramér-Rao bound, when
    ``C/D`` matches the noise filter ``H_i^* = L_i H_ytilde/(M (1 - M))`` (5.11).  The criterion is
    non-convex (T §5.1.3, remarks); in Case C2 the estimate does not converge to ``rho_0`` (5.16).
    """
    t0 = time.perf_counter()
    sc, nc, nd = _setup(experiment, M, structure, noise, cyclic, "inverse_controller")
    n = structure.n_params + nc + nd
    check_length(experiment.N, n, "the data")
    s, yc = _s_yc(sc)
    P = None
    lname = "1 (L_i = M(1 - M))"
    if L is None:
        x, yout = s, yc
    elif isinstance(L, str):
        if L != "plant":
            raise InputError(f"`L` must be None, 'plant' or a transfer function, got {L!r}.")
        m = structure.n_int
        ored = remove_unit_roots(sc.onum, m)
        if ored.size > 1 and max_root(ored) >= 1:
            raise InputError("L='plant' needs 1 - M without zeros on or outside the unit circle other than the "
                             f"{m} at 1 that the integrators cancel (its other zeros have modulus up to "
                             f"{max_root(ored):.4g}); use L=None.")
        # G(rho) r = d (1 - q^-1)^m / N(rho) * M/(1 - M) r = d / N(rho) * mn / ored r
        x = _filt(sc, sc.mn, ored, sc.exp.r)
        yout = sc.exp.y
        P = structure.den
        lname = "1/(1 - M)^2 (L_i = M/(1 - M), direct plant model)"
    else:
        ln, ld = qcoeffs(as_tf(L, experiment.Ts, "L"))
        if ld.size > 1 and max_root(ld) >= 1:
            raise InputError("`L` must be stable (poles inside the unit circle).")
        x, yout = _filt(sc, ln, ld, s), _filt(sc, ln, ld, yc)
        lname = "given"
    phi = _phi(sc, structure) if (isinstance(init, str) and init == "ls") else None
    rho0, iname = _initial_rho(sc, M, structure, init, l1, s, phi)
    part, yy, rho0, info = _inverse_part(sc, structure, x, yout, rho0, P=P)
    info["L"] = lname
    C0, D0 = hannan_rissanen(yy - part.w(rho0), nc, nd)
    t1 = time.perf_counter()
    fit = pem_fit(part, yy, nc, nd, rho0, C0, D0, cyclic=sc.cyclic, max_nfev=max_nfev, tol=tol)
    status = _inverse_status(fit, structure, info)
    if not info["inverse_stable"]:
        warnings.warn("inverse_controller: the estimate's numerator has zeros on the unit circle (K^-1 at its "
                      "stability limit); see result.status.", RuntimeWarning, stacklevel=2)
    return _finish(sc, M, structure, fit, rho0, iname, "Inverse controller (Box-Jenkins)", t0, t1, info, l2, status)


"""Data-driven stability test: controller validation (T chapter 4).

Theorem 4.1: ``K`` stabilises ``G`` iff there is a stable, strictly proper ``Ms`` such that
``Ks = Ms / (G (1 - Ms))`` stabilises ``G``, ``Delta = Ms - K G (1 - Ms)`` is stable and
``||Delta||_inf <= delta_N < 1``.  Lemma 4.1 chooses the structure of ``Ms`` from a stable filter
``X(rho) = beta^T rho`` (4.1) so that the first two conditions hold:

a) stable minimum-phase plant, one open-loop experiment: ``Ms = X``, error (4.2)
   ``eps_s = X r - (1 - X) K y``;
b) unstable minimum-phase plant, one closed-loop experiment with a stabilising ``K0`` (excitation at
   the plant input, T Fig 4.2): ``Ms = 1 - X (1 - M0)``, error (4.3)
   ``eps_s = (1 - X) r - X u1 - X K y``;
c) stable non-minimum-phase plant, two open-loop experiments (``r -> y1``, then ``y1 -> y2``):
   ``Ms = X G``, error (4.4) ``eps_s = X y1 - K y1 + X K y2``.

Lemma 4.2 extends b) to ``n_c`` closed-loop experiments taken with different stabilising controllers
``K_1 .. K_nc`` and the same excitation: ``Ms`` is the mean (4.6) and the error the mean (4.7) of the
errors (4.3), whose estimate of ``Delta`` converges as ``n_c`` grows (Theorem 4.3).

The transfer function from ``r`` to ``eps_s`` is ``Delta(rho)``.  Its estimate is affine in ``rho``:
at the DFT lines from periodic data (T (3.15)), or from windowed spectra of non-periodic data (T (3.7)).
:func:`validate` solves (4.5), ``gamma = min_rho max_k |Delta-hat_k(rho)|`` (one SOCP), and validates
``K`` when ``gamma <= delta_N`` (Proposition 4.1).

Poles of ``K`` at 1 (integrators) must be zeros of ``1 - Ms`` (end of T §4.1), which constrains ``X``
at DC; with ``m`` integrators in ``K``:

* case a): ``1 - X`` has ``m`` zeros at 1 (``X(1) = 1`` for one integrator: T's ``sum(rho) = 1``);
* case b): ``K G (1 - Ms) = X K G (1 - M0)``, and ``G (1 - M0) = G / (1 + K0 G)`` vanishes at DC once per
  integrator of ``K0`` (an integrator of ``G`` does not help: ``G / (1 + K0 G) -> 1 / K0(1)``), so ``X``
  needs ``m - n0`` zeros at 1, ``n0`` the number of integrators of ``K0`` (argument ``K0_integrators``);
* case c): ``X(1) G(1) = 1`` (one integrator; ``G(1)`` estimated from the DC line of the data).
"""

from dataclasses import dataclass, field

import numpy as np

from .data import Experiment
from .exceptions import InputError, InputTypeError
from .signals import windowed_spectrum
from .solve import minmax_bound
from .stability import _lines_from, check_delta_N, default_lines
from .structures import Structure, fir
from .systems import _polyval_q, _trim, as_tf, is_stable, polymul, qcoeffs, remove_unit_roots, unit_root_multiplicity

__all__ = ["validate", "ValidationResult", "dc_rows"]

_CASES = {"stable": "a", "unstable": "b", "nonminimum-phase": "c"}


@dataclass
class ValidationResult:
    """Result of :func:`validate`.

    Attributes
    ----------
    gamma : float
        ``min_rho max_k |Delta-hat(e^{j w_k}, rho)|`` (T (4.5)).
    rho : numpy.ndarray
        Minimiser.
    X : control.TransferFunction
        The filter ``X(rho)`` of Lemma 4.1.
    validated : bool
        ``gamma <= delta_N`` (Proposition 4.1).
    w_peak : float
        Frequency (rad/sample) where ``|Delta-hat|`` is largest at the optimum: where the bound is tight.
    Delta_hat : numpy.ndarray
        ``Delta-hat(e^{j w_k}, rho)`` at the constraint frequencies.
    frequencies : numpy.ndarray
        Constraint frequencies ``w_k`` (rad/sample).
    delta_N : float
        The bound of Proposition 4.1.
    case : str
        ``"a"``, ``"b"`` or ``"c"`` (Lemma 4.1).
    unit_gain : bool
        Whether DC conditions on ``X`` were imposed (see ``info["dc_zeros"]``).
    estimate : str
        ``"periodic (3.15)"`` or ``"windowed (3.7)"``.
    n_experiments : int
        Number of (closed-loop) experiments combined (Lemma 4.2); 1 otherwise.
    info : dict
        Details: ``dc_zeros`` (the number of zeros at 1 imposed on ``X`` or ``1 - X``) and what the
        estimate used (lines and period, or the window ``l2``).

    Notes
    -----
    ``bool(result)`` is ``validated``.  By Theorem 4.2 a validated controller stabilises the plant
    asymptotically (``N, N_p -> infinity``); for finite data the margin ``delta_N - gamma`` must
    cover the estimation error (T §4.3, "Guaranteeing stability for a finite number of data").
    """

    gamma: float
    rho: np.ndarray
    X: object
    validated: bool
    w_peak: float
    Delta_hat: np.ndarray
    frequencies: np.ndarray
    delta_N: float = None
    case: str = "a"
    unit_gain: bool = False
    estimate: str = "periodic (3.15)"
    n_experiments: int = 1
    info: dict = field(default_factory=dict, repr=False)

    def __bool__(self):
        return bool(self.validated)


def dc_rows(X, n):
    """Rows ``T`` with ``(T @ rho)[j]`` the ``j``-th Taylor coefficient of ``X(rho)`` at ``q^-1 = 1``.

    ``X(x, rho) = sum_j (T @ rho)[j] (x - 1)^j`` with ``x = q^-1``, ``j = 0..n-1``: ``X`` (or ``1 - X``)
    has ``n`` zeros at 1 when these coefficients are ``0`` (or ``1, 0, ..., 0``).  Row 0 is
    :meth:`~ddmrc.structures.Structure.unit_static_gain_row`.

    Parameters
    ----------
    X : Structure
        Structure without integrators.
    n : int
        Number of coefficients.

    Returns
    -------
    numpy.ndarray, shape (n, X.n_params)
        The rows, as equality constraints ``T rho = t`` on ``X(rho)``.

    Raises
    ------
    InputError
        If ``X`` has integrators.

    Notes
    -----
    T §4.1: with integrators in ``G`` or ``K``, ``G(1 - Ms)`` and ``K G (1 - Ms)`` are stable only if
    the poles at 1 are zeros of ``1 - Ms``; for one integrator this is a unit static gain of ``X``.
    These rows impose as many zeros at 1 as needed.
    """
    from numpy.polynomial import polynomial as P

    if X.n_int:
        raise InputError("`X` must be a stable filter: use a structure without integrators.")
    shift = np.array([1.0, 1.0])                            # x = 1 + h

    def at_one(p):                                          # coefficients of p(1 + h), ascending in h
        out = np.zeros(1)
        for c in np.asarray(p, float)[::-1]:
            out = P.polyadd(P.polymul(out, shift), [c])
        return np.concatenate([out, np.zeros(max(0, n - out.size))])[:n]

    d = at_one(X.den)
    rows = np.zeros((n, X.n_params))
    for i, num in enumerate(X.nums):
        a = at_one(num)
        q = np.zeros(n)                                     # power series a / d
        for j in range(n):
            q[j] = (a[j] - np.dot(q[:j], d[j:0:-1])) / d[0]
        rows[:, i] = q
    return rows


def _as_list(experiment):
    if isinstance(experiment, Experiment):
        return [experiment]
    if isinstance(experiment, (list, tuple)) and experiment and all(isinstance(e, Experiment) for e in experiment):
        return list(experiment)
    raise InputTypeError("`experiment` must be a ddmrc.Experiment (or, for plant_type='unstable', a list of "
                         f"closed-loop Experiments: Lemma 4.2), got {type(experiment).__name__}.")


def _check_kind(exp, name, closed_loop):
    if exp.closed_loop != closed_loop:
        want = "closed-loop (T Fig 4.2)" if closed_loop else "open-loop (T Fig 4.1)"
        raise InputError(f"`{name}` must be {want} data for this plant_type.")


def _dc_conditions(case, m, X, K0_integrators, unit_gain, n_exp):
    """Number of DC conditions on ``X`` and their right-hand side (in Taylor coefficients)."""
    if case == "b":
        if K0_integrators is None:
            n0 = None
        else:
            n0s = np.atleast_1d(K0_integrators)
            if n0s.size not in (1, n_exp) or np.any(n0s != np.round(n0s)) or np.any(n0s < 0):
                raise InputError(f"`K0_integrators` must be a whole number >= 0 (or one per experiment, {n_exp}), "
                                 f"got {K0_integrators!r}.")
            n0 = int(n0s.min())
        if unit_gain is None:
            if m and n0 is None:
                raise InputError(
                    "the controller integrates, so in case b) X must vanish at DC unless the controller K0 that "
                    "ran the experiment integrates too (Lemma 4.1 b: X K G (1 - M0) must be stable, and "
                    "G (1 - M0) = G/(1 + K0 G) is zero at DC only through integrators of K0). Pass "
                    "`K0_integrators` (the number of integrators of K0; one per experiment when combining), "
                    "or force the condition with unit_gain=True / drop it with unit_gain=False.")
            p = max(0, m - n0) if m else 0
        else:
            p = max(1, m - (n0 or 0)) if unit_gain else 0
        return p, np.zeros(p)
    if case == "c" and m > 1:
        raise InputError("case c) handles controllers with at most one integrator (X(1) G(1) = 1).")
    if unit_gain is None:
        p = m
    else:
        p = max(m, 1) if unit_gain else 0
    b = np.zeros(p)
    if p:
        b[0] = 1.0
    return p, b


def _filter(num, den, x):
    from scipy.signal import lfilter
    return lfilter(_trim(num), _trim(den), x)


def _cancel(num, den, n):
    """``num/den`` with ``n`` common factors ``(1 - q^-1)`` removed (exact roots assumed)."""
    return remove_unit_roots(num, n), remove_unit_roots(den, n)


def validate(controller, experiment, X=None, *, delta_N, plant_type="stable", frequencies=None, unit_gain=None,
             experiment2=None, K0_integrators=None, l2=None, solver=None):
    """Data-driven stability test of a given controller (T Proposition 4.1, (4.5)).

    Parameters
    ----------
    controller : control.TransferFunction
        The controller ``K`` to validate: stable, except for integrators (poles at 1).
    experiment : Experiment or list of Experiment
        Open-loop data for ``plant_type="stable"`` and ``"nonminimum-phase"`` (``r -> y1``); closed-loop
        data with a stabilising ``K0`` for ``"unstable"`` (``r`` added at the plant input, ``u1`` the
        output of ``K0``; T Fig 4.2).  For ``"unstable"`` a list of periodic closed-loop experiments with
        the same period, each taken with a different stabilising controller, is combined as in Lemma 4.2
        ((4.6)-(4.7)): the estimate of ``Delta`` is the mean of the experiments' estimates.  Periodic
        data use the estimate (3.15) at the DFT lines; non-periodic data the windowed estimate (3.7).
    X : Structure, optional
        Parameterisation of the stable filter ``X(rho)`` (4.1), without integrators.  Default:
        ``structures.fir(7)`` (8 parameters).
    delta_N : float
        Bound in (0, 1): ``K`` is validated when ``gamma <= delta_N``.
    plant_type : {"stable", "unstable", "nonminimum-phase"}
        Selects case a), b) or c) of Lemma 4.1 (``"stable"``: stable minimum-phase plant).  A closed-loop
        experiment on a stable minimum-phase plant is handled with ``"unstable"`` (T §4.2).
    frequencies : array_like, optional
        Constraint frequencies (rad/sample).  Periodic data: DFT lines ``2 pi k / Np``, default the
        well-excited lines (:func:`ddmrc.stability.default_lines`), without DC when ``K`` integrates.
        Non-periodic data: default ``2 pi k / (2 l2 + 1)``, ``k = 0..l2``.
    unit_gain : bool, optional
        Override the DC conditions on ``X`` that turn the integrators of ``K`` into zeros of ``1 - Ms``
        (module docstring).  ``None`` (default): imposed as the integrators require; ``True``: at least
        one condition (``X(1) = 1`` in a), ``X(1) = 0`` in b), ``X(1) G(1) = 1`` in c)); ``False``: none
        (with an integrating ``K`` the estimate then stands for an unstable ``Delta``: the test means
        nothing).
    experiment2 : Experiment, optional
        Case c) only: the second open-loop experiment, the plant excited by ``y1`` (a scaling ``s y1`` is
        allowed and removed).
    K0_integrators : int or sequence of int, optional
        Case b) only: the number of integrators of the controller ``K0`` that ran the experiment (one per
        experiment when combining).  Needed when ``K`` integrates and ``unit_gain`` is not given.
    l2 : int, optional
        Half-width of the rectangular lag window of the spectral estimates (3.8): required for
        non-periodic data.
    solver : str, optional
        cvxpy solver (default Clarabel).

    Returns
    -------
    ValidationResult

    Raises
    ------
    InputError, InputTypeError
        On invalid arguments or data that do not fit the case.

    Notes
    -----
    T Theorem 4.1, Lemma 4.1 (errors (4.2)-(4.4)), Proposition 4.1 ((4.5) with (3.7) or (3.15)),
    Lemma 4.2 and Theorem 4.3 ((4.6)-(4.7)).  A validated controller is guaranteed to stabilise only as
    the data grow (Theorem 4.2): ``delta_N < 1`` is the margin for the finite grid and the noise, and
    ``|Delta-hat|`` is biased upwards by noise (Rice distribution, T A.2), so noise makes the test
    conservative for stabilising controllers near the bound.

    For a stable plant, minimum phase or not, and a stable (or integrating) ``K``, case a) is sufficient
    as well: ``1 - Delta = (1 - X)(1 + K G)``, so ``||Delta||_inf < 1`` leaves ``1 + K G`` without unstable
    zeros (our observation, shown in the chapter-4 notebook; T uses case c) to satisfy Condition 1 of
    Theorem 4.1, at the cost of a second experiment and more noise).
    """
    if not isinstance(plant_type, str) or plant_type not in _CASES:
        raise InputError(f"`plant_type` must be one of {sorted(_CASES)}, got {plant_type!r}.")
    case = _CASES[plant_type]
    if delta_N is None:
        raise InputTypeError("`delta_N` must be a number in (0, 1): the bound of Proposition 4.1.")
    delta_N = check_delta_N(delta_N)
    if unit_gain is not None and not isinstance(unit_gain, (bool, np.bool_)):
        raise InputTypeError(f"`unit_gain` must be True, False or None, got {unit_gain!r}.")
    exps = _as_list(experiment)
    if len(exps) > 1 and case != "b":
        raise InputError("a list of experiments is combined only for plant_type='unstable' (Lemma 4.2: "
                         "closed-loop experiments with different controllers).")
    if case != "b" and K0_integrators is not None:
        raise InputError("`K0_integrators` is used only with plant_type='unstable'.")
    for i, e in enumerate(exps):
        _check_kind(e, "experiment" if len(exps) == 1 else f"experiment[{i}]", closed_loop=(case == "b"))
    periodic = exps[0].periodic
    if any(e.periodic != periodic for e in exps):
        raise InputError("the experiments must all be periodic or all non-periodic.")
    if len(exps) > 1:
        if not periodic:
            raise InputError("combining experiments (Lemma 4.2) needs periodic data with the same period "
                             "(Theorem 4.3).")
        if any(e.period != exps[0].period for e in exps):
            raise InputError(f"the experiments must have the same period, got {[e.period for e in exps]}.")
    Ts = exps[0].Ts
    if case == "c":
        if experiment2 is None:
            raise InputError("plant_type='nonminimum-phase' (Lemma 4.1 c) needs `experiment2`: the plant excited "
                             "by the output y1 of the first experiment.")
        if not isinstance(experiment2, Experiment):
            raise InputTypeError(f"`experiment2` must be a ddmrc.Experiment, got {type(experiment2).__name__}.")
        _check_kind(experiment2, "experiment2", closed_loop=False)
        if experiment2.periodic != periodic:
            raise InputError("`experiment2` must be periodic exactly when `experiment` is.")
        if periodic and experiment2.period != exps[0].period:
            raise InputError(f"`experiment2` must have the period of `experiment` ({exps[0].period}), "
                             f"got {experiment2.period}.")
    elif experiment2 is not None:
        raise InputError("`experiment2` is used only with plant_type='nonminimum-phase'.")
    if periodic and l2 is not None:
        raise InputError("`l2` is for non-periodic data; periodic data use the DFT lines (3.15).")
    if X is None:
        X = fir(7, Ts=Ts)
    if not isinstance(X, Structure):
        raise InputTypeError(f"`X` must be a ddmrc.structures.Structure, got {type(X).__name__}.")
    if X.n_int:
        raise InputError("`X` must be a stable filter: use a structure without integrators.")

    K = as_tf(controller, Ts, "controller")
    kn, kd = qcoeffs(K)
    m = unit_root_multiplicity(kd)
    if not is_stable((np.ones(1), remove_unit_roots(kd, m))):
        raise InputError("Lemma 4.1 covers stable controllers (poles at 1 allowed): the controller has poles on "
                         "or outside the unit circle other than integrators.")
    p, b_dc = _dc_conditions(case, m, X, K0_integrators, unit_gain, len(exps))
    A_dc = dc_rows(X, p) if p else None
    if periodic:
        c, D, w, A_eq, b_eq, extra = _periodic(case, exps, experiment2, K, kn, kd, m, X, A_dc, b_dc, frequencies)
    else:
        c, D, w, A_eq, b_eq, extra = _nonperiodic(case, exps[0], experiment2, kn, kd, m, p, X, A_dc, b_dc,
                                                  frequencies, l2)
    t, z = minmax_bound(c, D, A_eq, b_eq, solver=solver)
    Dh = c - D @ z
    rho = extra["rho_p"] + extra["N"] @ z if "N" in extra else z
    ipk = int(np.argmax(np.abs(Dh)))
    gamma = float(np.max(np.abs(Dh)))                      # the value of rho itself, not the solver's t
    info = {"dc_zeros": p, **{k: v for k, v in extra.items() if k not in ("rho_p", "N")}}
    return ValidationResult(gamma=gamma, rho=rho, X=X.controller(rho, Ts=Ts), validated=bool(gamma <= delta_N),
                            w_peak=float(w[ipk]), Delta_hat=Dh, frequencies=w, delta_N=float(delta_N), case=case,
                            unit_gain=p > 0, estimate="periodic (3.15)" if periodic else "windowed (3.7)",
                            n_experiments=len(exps), info=info)


def _periodic(case, exps, experiment2, K, kn, kd, m, X, A_dc, b_dc, frequencies):
    Np = exps[0].period
    Fs = [e.dft for e in exps]
    R = Fs[0]["R"]
    if frequencies is None:
        k = default_lines(R, n_int_excluded=m > 0)
        for F in Fs[1:]:
            k = np.intersect1d(k, default_lines(F["R"], n_int_excluded=m > 0))
    else:
        k = _lines_from(frequencies, Np)
        if m and np.any(k == 0):
            raise InputError("the controller has an integrator: its response is infinite at DC; leave w = 0 out "
                             "of `frequencies`.")
        for F in Fs:
            if np.any(np.abs(F["R"][k]) <= 1e-8 * np.abs(F["R"]).max()):
                raise InputError("some `frequencies` are not excited by the input (its DFT vanishes there). "
                                 "Leave those lines out.")
    if k.size == 0:
        raise InputError("no constraint frequency left: the data excite no usable DFT line.")
    w = 2 * np.pi * k / Np
    Kk = _polyval_q(kn, w) / _polyval_q(kd, w)
    B = X.freqresp(w).T                                    # n_freq x n_params
    A_eq, b_eq = A_dc, b_dc
    if case == "a":
        F = Fs[0]
        Gh = F["Y"][k] / R[k]
        c = -Kk * Gh                                       # Delta = X (1 + K G) - K G
        D = -B * (1 + Kk * Gh)[:, None]
    elif case == "b":
        # (4.3) per experiment: Delta_i = 1 - X (1 - M0_i)(1 + K G); (4.7): their mean
        s = np.mean([1 + (F["U1"][k] + Kk * F["Y"][k]) / F["R"][k] for F in Fs], axis=0)
        c = np.ones(k.size, dtype=complex)
        D = B * s[:, None]
    else:
        F, F2 = Fs[0], experiment2.dft
        G1 = F["Y"][k] / R[k]
        if np.any(np.abs(F2["R"][k]) <= 1e-8 * np.abs(F2["R"]).max()):
            raise InputError("`experiment2` does not excite some constraint lines (its input DFT vanishes there).")
        G2 = F2["Y"][k] / F2["R"][k]
        c = -Kk * G1                                       # Delta = X G - K G (1 - X G)
        D = -B * (G1 * (1 + Kk * G2))[:, None]
        if A_dc is not None:
            if abs(R[0]) <= 1e-8 * np.abs(R).max():
                raise InputError("unit_gain in case c) needs G(1), estimated at DC: the input has no DC content.")
            A_eq = (F["Y"][0] / R[0]).real * A_dc
    return c, D, w, A_eq, b_eq, {"lines": k, "Np": Np}


def _nonperiodic(case, exp, experiment2, kn, kd, m, p, X, A_dc, b_dc, frequencies, l2):
    from scipy.linalg import null_space

    if l2 is None:
        raise InputError("non-periodic data need the spectral window `l2` of the estimate (3.7), e.g. "
                         "l2 = N // 20; or declare `period` for periodic data.")
    if int(l2) != l2 or l2 < 1 or l2 >= exp.N // 2:
        raise InputError(f"`l2` must be an integer in 1..{exp.N // 2 - 1} (the spectral window half-width), "
                         f"got {l2!r}.")
    l2 = int(l2)
    if case == "c" and m:
        raise InputError("case c) with an integrating controller needs periodic data: the error (4.4) contains "
                         "the integrated noise K v1, which the periodic estimate (3.15) avoids by leaving DC out.")
    # X(rho) = X(rho_p) + X(N z): every term below is a stable filter once the zeros at 1 are cancelled
    if A_dc is not None:
        rho_p = np.linalg.lstsq(A_dc, b_dc, rcond=None)[0]
        N = null_space(A_dc)
    else:
        rho_p, N = np.zeros(X.n_params), np.eye(X.n_params)
    den = X.den

    def xnum(v):
        return _trim(np.asarray(v, float) @ X.nums)

    def kx(v, y, n_cancel):                                # K X(v) y with n_cancel integrators cancelled
        num, dd = _cancel(xnum(v), kd, n_cancel)
        return _filter(polymul(kn, num), polymul(dd, den), y)

    r, y = exp.r, exp.y
    if case == "a":
        one_minus = _trim(np.concatenate([den, np.zeros(max(0, X.nums.shape[1] - den.size))])
                          - np.concatenate([xnum(rho_p), np.zeros(max(0, den.size - xnum(rho_p).size))]))
        num, dd = _cancel(one_minus, kd, m)
        s0 = _filter(xnum(rho_p), den, r) - _filter(polymul(kn, num), polymul(dd, den), y)
        cols = [_filter(xnum(v), den, r) + kx(v, y, m) for v in N.T]
    elif case == "b":
        ru = r + exp.u1
        s0 = r - _filter(xnum(rho_p), den, ru) - kx(rho_p, y, min(p, m))
        cols = [-(_filter(xnum(v), den, ru) + kx(v, y, min(p, m))) for v in N.T]
    else:
        y1 = exp.y
        e2 = experiment2
        if e2.N != exp.N:
            raise InputError(f"`experiment2` must have the {exp.N} samples of `experiment`, got {e2.N}.")
        scale = np.dot(e2.r, y1) / np.dot(y1, y1)
        if np.linalg.norm(e2.r - scale * y1) > 1e-6 * np.linalg.norm(e2.r):
            raise InputError("the input of `experiment2` must be the output y1 of `experiment` (possibly scaled), "
                             "Lemma 4.1 c).")
        y2 = e2.y / scale
        s0 = -_filter(kn, kd, y1)
        cols = [_filter(xnum(v), den, y1) + kx(v, y2, 0) for v in N.T]
    w = None if frequencies is None else np.atleast_1d(np.asarray(frequencies, dtype=float))
    w, Pr = windowed_spectrum(r, r, l2, w)
    if np.any(np.abs(Pr) <= 1e-10 * np.abs(Pr).max()):
        raise InputError("the windowed input spectrum vanishes at some constraint frequency; choose other "
                         "`frequencies` or a larger `l2`.")
    _, P0 = windowed_spectrum(r, s0, l2, w)
    Pc = np.array([windowed_spectrum(r, col, l2, w)[1] for col in cols])
    return P0 / Pr, -(Pc / Pr).T, w, None, None, {"l2": l2, "rho_p": rho_p, "N": N}

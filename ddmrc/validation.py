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

The transfer function from ``r`` to ``eps_s`` is ``Delta(rho)``; from periodic data its estimate at
the DFT lines (T (3.15)) is affine in ``rho``.  :func:`validate` solves (4.5),
``gamma = min_rho max_k |Delta-hat_k(rho)|`` (one SOCP), and validates ``K`` when
``gamma <= delta_N`` (Proposition 4.1).

With an integrator in ``K`` (or in ``G``) the pole at 1 must be a zero of ``1 - Ms`` (end of T §4.1):
``X(1) = 1`` in case a), ``X(1) = 0`` in case b) (only when neither ``G`` nor ``K0`` integrates: otherwise
``1 - M0`` vanishes at DC already),
``X(1) G(1) = 1`` in case c) (``G(1)`` estimated from the DC line of the data).
"""

from dataclasses import dataclass, field

import numpy as np

from .data import Experiment
from .exceptions import InputError, InputTypeError, SolverError
from .stability import _lines_from, check_delta_N, default_lines
from .structures import Structure, fir
from .systems import _polyval_q, as_tf, is_stable, qcoeffs, remove_unit_roots, unit_root_multiplicity

__all__ = ["validate", "ValidationResult", "minmax_bound"]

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
        Frequency (rad/sample) where ``|Delta-hat|`` is largest at the optimum.
    Delta_hat : numpy.ndarray
        ``Delta-hat(e^{j w_k}, rho)`` at the constraint frequencies.
    frequencies : numpy.ndarray
        Constraint frequencies ``w_k`` (rad/sample).
    delta_N : float
    case : str
        ``"a"``, ``"b"`` or ``"c"`` (Lemma 4.1).
    unit_gain : bool
        Whether the DC equality on ``X`` was imposed.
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
    info: dict = field(default_factory=dict, repr=False)

    def __bool__(self):
        return bool(self.validated)


def minmax_bound(c, D, A_eq=None, b_eq=None, solver=None):
    """``min_rho max_k |c_k - D_k rho|`` subject to ``A_eq rho = b_eq`` (one SOCP via cvxpy).

    Returns ``(t, rho)``.
    """
    import cvxpy as cp

    c = np.asarray(c, dtype=complex)
    D = np.atleast_2d(np.asarray(D, dtype=complex))
    rho = cp.Variable(D.shape[1])
    t = cp.Variable()
    re = np.real(c) - np.real(D) @ rho
    im = np.imag(c) - np.imag(D) @ rho
    cons = [cp.SOC(cp.hstack([t] * c.size), cp.vstack([re, im]), axis=0)]
    if A_eq is not None:
        cons.append(np.atleast_2d(np.asarray(A_eq, dtype=float)) @ rho == np.atleast_1d(np.asarray(b_eq, float)))
    prob = cp.Problem(cp.Minimize(t), cons)
    try:
        prob.solve(solver=solver or "CLARABEL")
    except cp.error.SolverError as e:
        raise SolverError(f"the conic solver failed on min max |Delta-hat| ({e}).") from e
    if t.value is None or prob.status not in ("optimal", "optimal_inaccurate"):
        raise SolverError(f"the conic solver returned status {prob.status!r} on min max |Delta-hat|.")
    return float(t.value), np.asarray(rho.value, dtype=float)


def _check_periodic(exp, name, closed_loop):
    if not isinstance(exp, Experiment):
        raise InputTypeError(f"`{name}` must be a ddmrc.Experiment, got {type(exp).__name__}.")
    if not exp.periodic:
        raise InputError(f"`{name}` must be periodic (declare `period`): ddmrc.validate uses the periodic "
                         "estimate (3.15) of Delta at the DFT lines.")
    if exp.closed_loop != closed_loop:
        want = "closed-loop (T Fig 4.2)" if closed_loop else "open-loop (T Fig 4.1)"
        raise InputError(f"`{name}` must be {want} data for this plant_type.")


def validate(controller, experiment, X=None, *, delta_N, plant_type="stable", frequencies=None, unit_gain=None,
             experiment2=None, solver=None):
    """Data-driven stability test of a given controller (T Proposition 4.1, (4.5)).

    Parameters
    ----------
    controller : control.TransferFunction
        The controller ``K`` to validate: stable, except for integrators (poles at 1).
    experiment : Experiment
        Periodic data: open loop for ``plant_type="stable"`` and ``"nonminimum-phase"`` (``r -> y1``),
        closed loop with a stabilising ``K0`` for ``"unstable"`` (``r`` added at the plant input,
        ``u1`` the output of ``K0``).
    X : Structure, optional
        Parameterisation of the stable filter ``X(rho)`` (4.1), without integrators.  Default:
        ``structures.fir(7)`` (8 parameters).
    delta_N : float
        Bound in (0, 1): ``K`` is validated when ``gamma <= delta_N``.
    plant_type : {"stable", "unstable", "nonminimum-phase"}
        Selects case a), b) or c) of Lemma 4.1.
    frequencies : array_like, optional
        Constraint frequencies, DFT lines ``2 pi k / Np``.  Default: the well-excited lines
        (:func:`ddmrc.stability.default_lines`), without DC when ``K`` has an integrator.
    unit_gain : bool, optional
        Impose the DC equality on ``X`` that puts a pole at 1 of ``K`` or ``G`` into the zeros of
        ``1 - Ms`` (``X(1) = 1`` in case a), ``X(1) = 0`` in b), ``X(1) G(1) = 1`` in c)).  ``None``:
        when ``K`` has a pole at 1, except in case b), where ``1 - M0`` already vanishes at DC when
        ``K0`` or ``G`` has an integrator; pass ``True`` there when neither has one but ``K`` does.
    experiment2 : Experiment, optional
        Case c) only: the second open-loop experiment, the plant excited by ``y1`` (possibly scaled).
    solver : str, optional
        cvxpy solver (default Clarabel).

    Returns
    -------
    ValidationResult

    Raises
    ------
    InputError, InputTypeError
        On invalid arguments or data that do not fit the case.
    """
    if not isinstance(plant_type, str) or plant_type not in _CASES:
        raise InputError(f"`plant_type` must be one of {sorted(_CASES)}, got {plant_type!r}.")
    case = _CASES[plant_type]
    if delta_N is None:
        raise InputTypeError("`delta_N` must be a number in (0, 1): the bound of Proposition 4.1.")
    delta_N = check_delta_N(delta_N)
    if unit_gain is not None and not isinstance(unit_gain, (bool, np.bool_)):
        raise InputTypeError(f"`unit_gain` must be True, False or None, got {unit_gain!r}.")
    _check_periodic(experiment, "experiment", closed_loop=(case == "b"))
    exp = experiment
    Np, Ts = exp.period, exp.Ts
    if case == "c":
        if experiment2 is None:
            raise InputError("plant_type='nonminimum-phase' (Lemma 4.1 c) needs `experiment2`: the plant excited "
                             "by the output y1 of the first experiment.")
        _check_periodic(experiment2, "experiment2", closed_loop=False)
        if experiment2.period != Np:
            raise InputError(f"`experiment2` must have the period of `experiment` ({Np}), got {experiment2.period}.")
    elif experiment2 is not None:
        raise InputError("`experiment2` is used only with plant_type='nonminimum-phase'.")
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
    if unit_gain is None:       # case b): 1 - M0 has the zero at 1 when K0 or G integrates; X(1) = 0 only on request
        unit_gain = m > 0 and case != "b"
    unit_gain = bool(unit_gain)

    F = exp.dft
    R = F["R"]
    if frequencies is None:
        k = default_lines(R, n_int_excluded=m > 0)
    else:
        k = _lines_from(frequencies, Np)
        if m and np.any(k == 0):
            raise InputError("the controller has an integrator: its response is infinite at DC; leave w = 0 out "
                             "of `frequencies`.")
        if np.any(np.abs(R[k]) <= 1e-8 * np.abs(R).max()):
            raise InputError("some `frequencies` are not excited by the input (its DFT vanishes there). "
                             "Leave those lines out.")
    if k.size == 0:
        raise InputError("no constraint frequency left: the data excite no usable DFT line.")
    w = 2 * np.pi * k / Np
    Kk = _polyval_q(kn, w) / _polyval_q(kd, w)
    B = X.freqresp(w).T                                    # n_freq x n_params
    A_eq = b_eq = None
    if case == "a":
        Gh = F["Y"][k] / R[k]
        c = -Kk * Gh                                       # Delta = X (1 + K G) - K G
        D = -B * (1 + Kk * Gh)[:, None]
        if unit_gain:
            A_eq, b_eq = X.unit_static_gain_row()[None, :], np.ones(1)
    elif case == "b":
        s = 1 + (F["U1"][k] + Kk * F["Y"][k]) / R[k]       # (1 - M0)(1 + K G)
        c = np.ones(k.size, dtype=complex)                 # Delta = 1 - X (1 - M0)(1 + K G)
        D = B * s[:, None]
        if unit_gain:
            A_eq, b_eq = X.unit_static_gain_row()[None, :], np.zeros(1)
    else:
        F2 = experiment2.dft
        G1 = F["Y"][k] / R[k]
        if np.any(np.abs(F2["R"][k]) <= 1e-8 * np.abs(F2["R"]).max()):
            raise InputError("`experiment2` does not excite some constraint lines (its input DFT vanishes there).")
        G2 = F2["Y"][k] / F2["R"][k]
        c = -Kk * G1                                       # Delta = X G - K G (1 - X G)
        D = -B * (G1 * (1 + Kk * G2))[:, None]
        if unit_gain:
            if abs(R[0]) <= 1e-8 * np.abs(R).max():
                raise InputError("unit_gain in case c) needs G(1), estimated at DC: the input has no DC content.")
            g0 = (F["Y"][0] / R[0]).real
            A_eq, b_eq = (g0 * X.unit_static_gain_row())[None, :], np.ones(1)
    gamma, rho = minmax_bound(c, D, A_eq, b_eq, solver=solver)
    Dh = c - D @ rho
    ipk = int(np.argmax(np.abs(Dh)))
    gamma = float(np.max(np.abs(Dh)))                      # the value of rho itself, not the solver's t
    return ValidationResult(gamma=gamma, rho=rho, X=X.controller(rho, Ts=Ts), validated=bool(gamma <= delta_N),
                            w_peak=float(w[ipk]), Delta_hat=Dh, frequencies=w, delta_N=float(delta_N), case=case,
                            unit_gain=unit_gain, info={"lines": k, "Np": Np})

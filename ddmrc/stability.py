"""Data-driven stability constraints (T chapter 3).

Theorem 3.1: ``K(rho)`` stabilises ``G`` if ``Delta(rho) = Ms - K(rho) G (1 - Ms)`` is stable and
``delta(rho) = ||Delta(rho)||_inf <= delta_N < 1``.  ``Delta`` is the transfer function from ``r`` to
an error signal that the data give for every ``rho``:

* open loop, T (3.6): ``eps_s = Ms r - K(rho)(1 - Ms) y`` (Lemma 3.1: ``Ms = M`` for stable
  minimum-phase plants);
* closed loop, T (3.19): ``eps_s = -u1 - K(rho) y`` (``Ms`` is the closed loop seen in the data);
  with closed-loop data and a given ``Ms``: ``eps_s = Ms u2 - K(rho)(1 - Ms) y`` against ``u2``.

Its frequency response is estimated as ``Phi_{r eps_s} / Phi_{r u}``: for periodic data exactly at
the DFT lines (3.13)-(3.16), for non-periodic data with windowed spectra (3.7)-(3.10).  The
estimate is affine in ``rho``, so each frequency gives one second-order cone.
:func:`circulant_lmi` gives the equivalent LMI of Theorem 3.5.
"""

import time

import numpy as np

from .exceptions import InfeasibleError, InputError, InputTypeError, SolverError
from .signals import windowed_spectrum
from .solve import SolveOutcome, StabilityConstraint, circulant_lmi_problem, minmax_bound
from .systems import check_model, check_one_minus, lsim, one_minus, polyval_q, unit_root_multiplicity

__all__ = ["stability_constraint", "periodic_constraint", "nonperiodic_constraint", "circulant_lmi",
           "solve_circulant_lmi", "lmi_memory_bytes", "default_lines", "check_delta_N"]


def check_delta_N(delta_N):
    """Validate the bound of Theorem 3.1: ``None`` (unconstrained) or a number in (0, 1).

    Parameters
    ----------
    delta_N : float or None
        The bound.

    Returns
    -------
    float or None
        ``delta_N`` as a float, or None.

    Raises
    ------
    InputTypeError
        If it is not a number (or None).
    InputError
        If it is outside (0, 1).

    Notes
    -----
    Condition 2 of Theorem 3.1 needs ``delta(rho) <= delta_N`` with ``delta_N`` in ``]0, 1[``.
    """
    if delta_N is None:
        return None
    if isinstance(delta_N, (str, bytes, bool)) or not np.isscalar(delta_N):
        raise InputTypeError(f"`delta_N` must be a number in (0, 1) or None, got {type(delta_N).__name__}.")
    if not (0 < delta_N < 1):
        raise InputError(f"`delta_N` must lie in (0, 1) (Theorem 3.1), got {delta_N!r}.")
    return float(delta_N)


def default_lines(X, n_int_excluded=False, min_excitation=0.1):
    """Default constraint lines: the well-excited lines among ``k = 0..floor((Np-1)/2)``.

    Parameters
    ----------
    X : ndarray of complex
        DFT of one period of the input against which ``Delta`` is estimated (``R`` or ``U2``).
    n_int_excluded : bool, optional
        Always leave out the DC line (the closed-loop error (3.19) has ``K(rho)`` unbounded at DC
        when the structure has an integrator).
    min_excitation : float, optional
        Keep the lines where ``|X_k|^2`` is at least this fraction of its median over the excited
        lines ``k >= 1``.

    Returns
    -------
    ndarray of int
        The line indices ``k``.

    Notes
    -----
    T (3.16) lists every line ``k = 0..floor((Np-1)/2)``.  ddmrc keeps those where the input
    spectrum ``|X_k|^2`` is at least ``min_excitation`` times its median over the excited lines
    ``k >= 1`` (so that a multisine on a few lines keeps only its strong lines).  For a PRBS this drops
    the DC line only: there ``|R_0|^2`` is ``Np + 1`` times smaller than at the other lines, so the
    estimate ``Delta-hat(1) = E_0 / R_0`` is about ``Np`` times noisier and a constraint at DC mostly
    constrains noise.  Pass ``frequencies`` explicitly to include it.  Do so in the closed-loop
    scheme (3.19) on an integrating loop with a controller structure without integrator: there
    ``1 - Ms`` vanishes at DC, so the DC estimate is free of noise, and it carries the binding
    condition ``|1 - K(1)/Ks(1)| <= delta_N`` (notebooks/ch03_closed_loop).
    """
    Np = X.size
    k = np.arange((Np - 1) // 2 + 1)
    p = np.abs(X[k]) ** 2
    excited = p[1:][p[1:] > 1e-16 * p.max()]       # the median over the lines the input excites at all
    ref = np.median(excited) if excited.size else p.max()
    k = k[(p >= min_excitation * ref) & (p > 1e-16 * p.max())]
    if n_int_excluded:
        k = k[k > 0]
    return k


def _dc_fixed(structure, onum):
    """True when ``Delta(1) = Ms(1) = 1`` whatever ``rho``: ``1 - Ms`` has more zeros at 1 than ``K`` has
    integrators, so ``K(rho)(1 - Ms)`` vanishes at DC.  A constraint there can never hold for
    ``delta_N < 1`` (T §3.6.1) and says nothing about ``rho``; the default frequency sets leave it out."""
    return unit_root_multiplicity(onum) > structure.n_int


def _frequencies(frequencies):
    """The user's constraint frequencies as a non-empty 1-D float array (rad/sample)."""
    try:
        w = np.atleast_1d(np.asarray(frequencies, dtype=float))
    except (TypeError, ValueError):
        raise InputTypeError(f"`frequencies` must be a sequence of frequencies in rad/sample, got "
                             f"{type(frequencies).__name__} {frequencies!r}.") from None
    if w.ndim != 1 or w.size == 0:
        raise InputError(f"`frequencies` is empty (shape {np.shape(frequencies)}): the stability constraint needs at "
                         "least one frequency. Give the frequencies in rad/sample (e.g. "
                         "ddmrc.systems.dft_frequencies(Np)[1:] for periodic data), or leave `frequencies` out "
                         "(None) for the default set.")
    if not np.all(np.isfinite(w)):
        raise InputError("`frequencies` contains NaN or inf; give finite frequencies in rad/sample.")
    return w


def lines_from(frequencies, Np):
    w = _frequencies(frequencies)
    kf = w * Np / (2 * np.pi)
    k = np.rint(kf).astype(int)
    if np.any(np.abs(kf - k) > 1e-6) or np.any(k < 0) or np.any(k > (Np - 1) // 2 + (Np % 2 == 0)):
        raise InputError(f"`frequencies` must be DFT lines 2*pi*k/{Np} in [0, pi] (rad/sample) for periodic "
                         "data with this period.")
    return np.unique(k)


def periodic_constraint(experiment, structure, *, delta_N=None, Ms=None, frequencies=None):
    """Stability constraint (3.16) from periodic data (open loop (3.6) or closed loop (3.19)).

    Parameters
    ----------
    experiment : Experiment
        Periodic data.
    structure : Structure
        The controller structure.
    delta_N : float, optional
        Bound; ``None`` builds the estimate only (bound 1).
    Ms : control.TransferFunction, optional
        For open-loop data the model of Lemma 3.1 (default: required, pass ``M``).  For closed-loop
        data, ``None`` uses (3.19); a given ``Ms`` uses ``Ms u2 - K(1 - Ms) y`` against ``u2``.
    frequencies : array_like, optional
        Constraint frequencies in rad/sample, on the DFT grid ``2 pi k / Np``.  Default: the
        well-excited lines among ``k = 0..floor((Np-1)/2)`` (see :func:`default_lines`; for a PRBS
        every line but DC).  DC is also left out when ``Ms(1) = 1`` and the structure has no
        integrator: there ``Delta(1) = 1`` for every ``rho`` (T §3.6.1).

    Returns
    -------
    StabilityConstraint
        ``Delta-hat(e^{j w_k}, rho) = c_k - D_k rho`` at the lines.

    Raises
    ------
    InputError
        If open-loop data come without ``Ms``, or a requested line is not excited or is DC for the
        closed-loop error with an integral structure.

    Notes
    -----
    ``Delta-hat(e^{j w_k}, rho) = Phi-hat_{r eps_s}(w_k, rho) / Phi_r(w_k)``, (3.13)-(3.15), computed as
    the ratio of DFTs of the averaged period, exact in periodic steady state.  Open loop (§3.2):
    ``eps_s = Ms r - K(rho)(1 - Ms) y`` (3.6), with ``Ms = M`` for a stable minimum-phase plant
    (Lemma 3.1).  Closed loop (§3.3): ``eps_s = -u1 - K(rho) y`` (3.19).
    """
    exp = experiment
    Np = exp.period
    F = exp.dft
    R, Y = F["R"], F["Y"]
    use_ms = (not exp.closed_loop) or Ms is not None
    if not exp.closed_loop and Ms is None:
        raise InputError("open-loop data need `Ms` (Lemma 3.1 uses Ms = M).")
    X = F["U2"] if (exp.closed_loop and use_ms) else R
    if use_ms:
        msn, msd = check_model(Ms, exp.Ts, "Ms")
        check_one_minus(msn, msd, "Ms")
        onum, oden = one_minus(msn, msd)
    if frequencies is None:
        k = default_lines(X, n_int_excluded=(not use_ms and structure.n_int > 0))
        if use_ms and _dc_fixed(structure, onum):
            k = k[k > 0]
    else:
        k = lines_from(frequencies, Np)
        if not use_ms and structure.n_int and np.any(k == 0):
            raise InputError("the DC line cannot be used in the closed-loop constraint (3.19) with an integral "
                             "controller structure (K(rho) is infinite at DC); leave w = 0 out of `frequencies`.")
        if np.any(np.abs(X[k]) <= 1e-8 * np.abs(X).max()):
            raise InputError("some `frequencies` are not excited by the input (its DFT vanishes there); the "
                             "estimate Phi_r eps / Phi_r divides by zero. Leave those lines out.")
    w = 2 * np.pi * k / Np
    ratio = Y[k] / X[k]
    if use_ms:
        c = polyval_q(msn, w) / polyval_q(msd, w)
        D = structure.freqresp_times(w, onum, oden, name="1 - Ms") * ratio
        desc = "(3.16) with eps_s = Ms u - K(rho)(1 - Ms) y"
    else:
        c = -F["U1"][k] / R[k]
        D = structure.freqresp(w) * ratio
        desc = "(3.16) with the closed-loop error (3.19) eps_s = -u1 - K(rho) y"
    bound = np.full(k.size, 1.0 if delta_N is None else float(delta_N))
    return StabilityConstraint(c, D.T, bound, w, desc, {"lines": k, "Np": Np})


def nonperiodic_constraint(experiment, structure, *, delta_N=None, Ms=None, l2, frequencies=None):
    """Stability constraint (3.10) from non-periodic data with windowed spectral estimates.

    Parameters
    ----------
    experiment : Experiment
        The data.
    structure : Structure
        The controller structure.
    delta_N : float, optional
        Bound; ``None`` builds the estimate only (bound 1).
    Ms : control.TransferFunction, optional
        As in :func:`periodic_constraint`.
    l2 : int
        Half-width of the rectangular lag window, ``1..N/2 - 1``.
    frequencies : array_like, optional
        Constraint frequencies in rad/sample; default ``w_k = 2 pi k / (2 l2 + 1)``, ``k = 0..l2``
        (``k = 1..l2`` for the closed-loop error (3.19) with an integral structure, where ``K(rho)``
        is infinite at DC, and when ``Ms(1) = 1`` and the structure has no integrator, where
        ``Delta(1) = 1`` for every ``rho``).

    Returns
    -------
    StabilityConstraint
        ``Delta-hat(e^{j w_k}, rho) = c_k - D_k rho`` at the frequencies.

    Raises
    ------
    InputError
        If ``l2`` is out of range, open-loop data come without ``Ms``, the input spectrum vanishes at a
        constraint frequency, or DC is requested for (3.19) with an integral structure.

    Notes
    -----
    ``Delta-hat(w_k) = Phi-hat_{r eps_s}(w_k) / Phi-hat_{r u}(w_k)``, both windowed estimates (3.8)-(3.9)
    with the rectangular window ``|tau| <= l2``; (3.10) divides the two sides of the constraint by the
    estimated input spectrum in the same way.  Theorem 3.2 gives consistency for
    ``N, l1, l2 -> infinity`` (3.12).
    """
    exp = experiment
    if int(l2) != l2 or l2 < 1 or l2 >= exp.N // 2:
        raise InputError(f"`l2` must be an integer in 1..{exp.N // 2 - 1} (the spectral window half-width), "
                         f"got {l2!r}.")
    l2 = int(l2)
    use_ms = (not exp.closed_loop) or Ms is not None
    if not exp.closed_loop and Ms is None:
        raise InputError("open-loop data need `Ms` (Lemma 3.1 uses Ms = M).")
    x = exp.u2 if (exp.closed_loop and use_ms) else exp.r
    w = None if frequencies is None else _frequencies(frequencies)
    if use_ms:
        msn, msd = check_model(Ms, exp.Ts, "Ms")
        check_one_minus(msn, msd, "Ms")
        onum, oden = one_minus(msn, msd)
        if w is None and _dc_fixed(structure, onum):
            w = 2 * np.pi * np.arange(1, l2 + 1) / (2 * l2 + 1)
    if not use_ms and structure.n_int:
        # (3.19) with an integral structure: K(rho) is infinite at DC, as in periodic_constraint
        if w is None:
            w = 2 * np.pi * np.arange(1, l2 + 1) / (2 * l2 + 1)
        elif np.any(w == 0):
            raise InputError("the DC line cannot be used in the closed-loop constraint (3.19) with an "
                             "integral controller structure (K(rho) is infinite at DC); leave w = 0 out of "
                             "`frequencies`.")
    if use_ms:
        s0 = lsim((msn, msd), x)
        cols = structure.filter(exp.y, onum, oden, name="1 - Ms")
        desc = "(3.10) with eps_s = Ms u - K(rho)(1 - Ms) y"
    else:
        s0 = -exp.u1
        cols = structure.filter(exp.y)
        desc = "(3.10) with the closed-loop error (3.19) eps_s = -u1 - K(rho) y"
    w, Px = windowed_spectrum(exp.r, x, l2, w)
    if np.any(np.abs(Px) <= 1e-10 * np.abs(Px).max()):
        raise InputError("the windowed input spectrum vanishes at some constraint frequency; choose other "
                         "`frequencies` or a larger `l2`.")
    _, P0 = windowed_spectrum(exp.r, s0, l2, w)
    _, Pc = windowed_spectrum(exp.r, cols, l2, w)
    c = P0 / Px
    D = (Pc / Px).T
    bound = np.full(w.size, 1.0 if delta_N is None else float(delta_N))
    return StabilityConstraint(c, D, bound, w, desc, {"l2": l2})


def stability_constraint(experiment, structure, *, delta_N=None, Ms=None, frequencies=None, l2=None):
    """Stability constraint from any experiment: (3.16) for periodic data, (3.10) otherwise.

    Parameters
    ----------
    experiment : Experiment
        The data.
    structure : Structure
        The controller structure.
    delta_N : float, optional
        Bound; ``None`` builds the estimate only (bound 1).
    Ms : control.TransferFunction, optional
        As in :func:`periodic_constraint`.
    frequencies : array_like, optional
        Constraint frequencies in rad/sample.
    l2 : int, optional
        Spectral window half-width, required for non-periodic data.

    Returns
    -------
    StabilityConstraint
        From :func:`periodic_constraint` or :func:`nonperiodic_constraint`.

    Raises
    ------
    InputError
        If non-periodic data come without ``l2``.

    Notes
    -----
    T §3.2 gives both implementations, with spectral estimates (3.10) and for periodic data (3.16).
    """
    if experiment.periodic:
        return periodic_constraint(experiment, structure, delta_N=delta_N, Ms=Ms, frequencies=frequencies)
    if l2 is None:
        raise InputError("non-periodic data need the spectral window `l2` for the stability constraint (3.10).")
    return nonperiodic_constraint(experiment, structure, delta_N=delta_N, Ms=Ms, l2=l2, frequencies=frequencies)


def _circulant(x):
    """C[i, j] = x[(j - i) mod N] (T §3.4: each row a cyclic shift of the one above)."""
    N = x.size
    idx = (np.arange(N)[None, :] - np.arange(N)[:, None]) % N
    return x[idx]


def circulant_lmi(experiment, structure, *, Ms):
    """Data of the circulant-matrix LMI (3.26) of Theorem 3.5 for open-loop periodic data.

    All matrices are ``Np x Np`` circulant matrices of the periodic correlations (normalised by
    ``1/N``, which leaves the LMI unchanged).  The LMI

        [[delta_N^2 C_rr C_rr, C_{r eps}(rho)], [C_{r eps}(rho)^T, I]] >= 0

    is equivalent to ``|Phi_{r eps_s}(w_k, rho)| <= delta_N Phi_r(w_k)`` at all ``Np`` lines.

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data.
    structure : Structure
        The controller structure.
    Ms : control.TransferFunction
        The model of Lemma 3.1 (``M`` for a stable minimum-phase plant).

    Returns
    -------
    C_rr : ndarray, shape (Np, Np)
        ``C(R_r)``.
    C0 : ndarray, shape (Np, Np)
        Constant part of ``C_{r eps_s}(rho) = C0 - sum_i rho_i Ccols[i]``.
    Ccols : ndarray, shape (n_params, Np, Np)
        Its linear part.

    Raises
    ------
    InputError
        If the data are not open-loop periodic data.

    Notes
    -----
    T §3.4: (3.26) written with ``C_t^T(eps_s) C_t(r) = C(N R-hat_{r eps_s})`` (3.27), sign-flipped to a
    positive semi-definite form.  By Lemma 3.2 and (3.28)-(3.30) it is the DFT constraint (3.16)
    at every line ``k = 0..Np-1``, DC included.
    """
    exp = experiment
    if not exp.periodic or exp.closed_loop:
        raise InputError("the circulant LMI (3.26) is implemented for open-loop periodic data.")
    Np = exp.period
    F = exp.dft
    R, Y = F["R"], F["Y"]
    w = 2 * np.pi * np.arange(Np) / Np
    msn, msd = check_model(Ms, exp.Ts, "Ms")
    onum, oden = one_minus(msn, msd)
    E0 = polyval_q(msn, w) / polyval_q(msd, w) * R
    Ec = structure.freqresp_times(w, onum, oden, name="1 - Ms") * Y
    cR = np.conj(R)
    r_rr = np.real(np.fft.ifft(cR * R)) / Np
    r0 = np.real(np.fft.ifft(cR * E0)) / Np
    rc = np.real(np.fft.ifft(cR * Ec, axis=1)) / Np
    return _circulant(r_rr), _circulant(r0), np.array([_circulant(v) for v in rc])


def lmi_memory_bytes(Np):
    """Memory of the dense KKT block that an interior-point solver (Clarabel) forms for (3.26).

    Parameters
    ----------
    Np : int
        Period length.

    Returns
    -------
    float
        ``8 d^2`` bytes, with ``d = Np (2 Np + 1)``.

    Notes
    -----
    The LMI of Theorem 3.5 is ``2 Np x 2 Np``; its cone has ``d = Np (2 Np + 1)`` free entries and the
    scaling block of the KKT system is a dense ``d x d`` matrix.  The remark after Theorem 3.5 notes
    that the DFT form has a much smaller computational load; this number shows how much.
    """
    d = Np * (2 * Np + 1)
    return 8.0 * d * d


def solve_circulant_lmi(problem, experiment, structure, *, Ms, delta_N, solver=None, solver_options=None,
                        max_memory=6e9):
    """Minimise ``||A rho - b||^2`` subject to the circulant LMI (3.26) (Theorem 3.5).

    Parameters
    ----------
    problem : LinearProblem
        The criterion (e.g. from :func:`ddmrc.correlation.correlation_problem`).
    experiment : Experiment
        Open-loop periodic data.
    structure : Structure
        The controller structure.
    Ms : control.TransferFunction
        As in :func:`circulant_lmi`.
    delta_N : float
        The bound.
    solver : str, optional
        cvxpy SDP solver: ``"CLARABEL"`` (interior point, default) or ``"SCS"`` (first order, far
        less memory, lower accuracy unless ``eps_abs``/``eps_rel`` are tightened).
    solver_options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    max_memory : float
        Refuse (with :class:`~ddmrc.SolverError`) when Clarabel would need more bytes than this
        for its dense KKT block (see :func:`lmi_memory_bytes`).

    Returns
    -------
    SolveOutcome
        The optimum (``active`` is not reported).

    Raises
    ------
    InputError
        If the data are not open-loop periodic data.
    SolverError
        If the LMI would need more than ``max_memory``, the solver fails, or it reports
        ``"infeasible_inaccurate"`` while the DFT form at every line (equivalent by Theorem 3.5) is
        not clearly infeasible (the message names the status and what to try).
    InfeasibleError
        If no controller satisfies the LMI (certified by the solver, or by the DFT form).

    Notes
    -----
    T §3.4 shows that this SDP has the solution of the SOCP (3.16) when the latter uses every line.
    It constrains DC as well, where ``Delta(1) = Ms(1)`` for a structure without integrator, so with
    ``Ms(1) = 1`` and such a structure it is infeasible: compare with the DFT form on the same lines.
    """
    t0 = time.perf_counter()
    solver = solver or "CLARABEL"
    if not experiment.periodic or experiment.closed_loop:
        raise InputError("the circulant LMI (3.26) of Theorem 3.5 needs open-loop periodic data; these are "
                         f"{'closed-loop' if experiment.closed_loop else 'non-periodic'}. Use the DFT form "
                         "(ddmrc.cbt(..., form='dft')) instead.")
    Np = experiment.period
    if solver == "CLARABEL" and lmi_memory_bytes(Np) > max_memory:
        raise SolverError(f"the circulant LMI (3.26) for Np = {Np} is a {2 * Np}x{2 * Np} matrix inequality; an "
                          f"interior-point solver needs about {lmi_memory_bytes(Np) / 1e9:.0f} GB for it "
                          f"(limit {max_memory / 1e9:.0f} GB). Use the DFT form (form='dft'), which is equivalent "
                          "(Theorem 3.5), or solver='SCS'.")
    Crr, C0, Cc = circulant_lmi(experiment, structure, Ms=Ms)
    infeasible = ("no controller satisfies the circulant LMI (3.26), which constrains every DFT line including DC "
                  "(where Delta(1) = Ms(1) for a structure without integrator): reconsider the reference model, or "
                  "use the DFT form (form='dft') with the lines you trust.")
    try:
        r, status = circulant_lmi_problem(problem.A, problem.b, Crr, C0, Cc, delta_N, solver=solver,
                                          solver_options=solver_options)
    except InfeasibleError:
        raise InfeasibleError(infeasible) from None
    except SolverError as e:
        if getattr(e, "status", None) != "infeasible_inaccurate":
            raise
        # no certificate: by Theorem 3.5 the LMI is the DFT constraint (3.16) at every line, so its smallest
        # feasible bound decides
        t = _lmi_bound(experiment, structure, Ms, solver)
        if t is not None and t > delta_N * (1 + 1e-4):
            raise InfeasibleError(infeasible + f" (The smallest max_k |Delta-hat(w_k)| over all lines is {t:.4g}.)")
        seen = "" if t is None else f" The smallest max_k |Delta-hat(w_k)| over all DFT lines is {t:.4g}."
        raise SolverError(f"the SDP solver {solver} returned status 'infeasible_inaccurate' on the circulant LMI "
                          "(3.26): it found the LMI infeasible only to reduced accuracy, which is no certificate, and "
                          f"the problem is at best barely feasible.{seen} Try another solver "
                          f"(solver={'SCS' if solver == 'CLARABEL' else 'CLARABEL'!r}), tighter tolerances "
                          "(solver_options, e.g. {'eps_abs': 1e-9, 'eps_rel': 1e-9, 'max_iters': 1_000_000} for "
                          "SCS), or the DFT form (form='dft').") from None
    if status != "optimal":
        status = "optimal, solver accuracy reduced (cvxpy status 'optimal_inaccurate')"
    return SolveOutcome(r, status, problem.criterion(r), None, 1, None, time.perf_counter() - t0)


def _lmi_bound(experiment, structure, Ms, solver):
    """Smallest max_k |Delta-hat(w_k)| over every DFT line (what the LMI (3.26) bounds), or None on failure."""
    try:
        Np = experiment.period
        lines = 2 * np.pi * np.arange(Np // 2 + 1) / Np
        con = periodic_constraint(experiment, structure, Ms=Ms, frequencies=lines)
        t, _ = minmax_bound(con.c, con.D, solver=solver)
    except Exception:  # noqa: BLE001 - a failed diagnosis leaves the question open, reported as such
        return None
    return t

"""Virtual Reference Feedback Tuning (VRFT), T §3.6.2 and §5.1.2, with the stability constraints.

Campi, Lecchini and Savaresi's VRFT fits ``K(rho)`` to the virtual error ``e = (M^-1 - 1) y`` and the
input ``u``: minimise ``sum_t (L_v [u(t) - K(rho) e(t)])^2``.  With ``L_v = M (1 - M)`` this is

    sum_t ( (1 - M) [M u(t) - K(rho)(1 - M) y(t)] )^2 = sum_t (s(t) - phi(t)^T rho)^2,

``s = (1 - M) M u`` and ``phi = beta (1 - M)^2 y`` (T (2.19)-(2.20), Fig 2.4): the error of the tuning
scheme of T Fig 2.1 filtered by ``L = 1 - M``, with no inverse of ``M``.  ddmrc writes VRFT in this
form, with ``L`` selectable (default ``1 - M``).  The criterion is linear in ``rho``:

* least squares (2.23) (biased by the noise on ``y``);
* instrumental variables (5.4), (5.7): ``zeta = beta (1 - M)^2 y2`` from a repeated experiment with the
  same input (consistent), or from the simulated output of a plant model, ``y2 = G_hat u``.  The IV
  equations ``(1/N) Z^T (s - Phi rho) = 0`` are solved as the square least-squares problem
  ``||Z^T Phi rho - Z^T s||^2``, whose minimiser is the IV estimate; under stability constraints the
  same criterion is minimised subject to them.

The stability constraints (3.16)/(3.10) are added exactly as for CbT (T §3.6.2: "these constraints
can be added to any data-driven controller tuning scheme"), estimated from all available data.
"""

import time

import numpy as np
from scipy.signal import lfilter

from .data import Experiment
from .exceptions import InputError, InputTypeError
from .results import tuning_result
from .solve import LinearProblem, solve_problem
from .stability import check_delta_N, stability_constraint
from .structures import Structure
from .systems import _polyval_q, as_tf, check_model, one_minus, qcoeffs

__all__ = ["vrft", "vrft_problem"]


def _filter_signals(x, y, structure, mn, md, lnum, lden, cyclic):
    """s = L M x and phi_i = L beta_i (1 - M) y, cyclically (periodic steady state) or from rest."""
    onum, oden = one_minus(mn, md)
    if cyclic:
        N = x.size
        w = 2 * np.pi * np.arange(N) / N
        Lw = _polyval_q(lnum, w) / _polyval_q(lden, w)
        Mw = _polyval_q(mn, w) / _polyval_q(md, w)
        s = np.real(np.fft.ifft(Lw * Mw * np.fft.fft(x)))
        P = structure.freqresp_times(w, onum, oden, name="1 - M")
        phi = np.real(np.fft.ifft(P * (Lw * np.fft.fft(y)), axis=1))
        return s, phi
    s = lfilter(np.convolve(lnum, mn), np.convolve(lden, md), x)
    phi = structure.filter(y, np.convolve(lnum, onum), np.convolve(lden, oden), name="1 - M")
    return s, phi


def vrft_problem(experiment, M, structure, *, L=None, instrument_experiment=None, model=None, cyclic=None):
    """The VRFT criterion as a :class:`~ddmrc.solve.LinearProblem`.

    Parameters
    ----------
    experiment : Experiment
        The data (``u`` is the plant input: ``r`` in open loop, ``u2`` in closed loop).
    M : control.TransferFunction
        Reference model.
    structure : Structure
        Controller parameterisation.
    L : control.TransferFunction, optional
        Filter of the error; default ``1 - M``.
    instrument_experiment : Experiment, optional
        A repeated experiment with the same input, for instruments.
    model : control.TransferFunction, optional
        A plant model, for instruments from its simulated output.
    cyclic : bool, optional
        Filter cyclically (periodic steady state); default: whether the data are periodic.

    Returns
    -------
    problem : LinearProblem
        ``||Phi^T rho - s||^2`` (least squares) or ``||(1/N) Z Phi^T rho - (1/N) Z s||^2`` (IV).
    kind : str
        ``"least squares"``, ``"IV (repeated experiment)"`` or ``"IV (model)"``.

    Raises
    ------
    InputError
        If both instrument sources are given, the repeated experiment has another input or length,
        or ``cyclic=True`` is asked for non-periodic data.
    InputTypeError
        If ``experiment``, ``structure`` or ``instrument_experiment`` has the wrong type.

    Notes
    -----
    ``s = L M u`` and ``phi = L beta (1 - M) y``: with ``L = 1 - M`` the regression (2.19)-(2.20),
    solved by least squares (2.23) or with the instruments of T §5.1.2, (5.4) with a second
    experiment (5.7) or with ``zeta = beta (1 - M)^2 G-hat r`` ("identification of the plant").
    """
    exp = experiment
    if not isinstance(exp, Experiment):
        raise InputTypeError(f"`experiment` must be a ddmrc.Experiment, got {type(exp).__name__}.")
    if not isinstance(structure, Structure):
        raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
    mn, md = check_model(M, exp.Ts, "M")
    if L is None:
        lnum, lden = one_minus(mn, md)
    else:
        lnum, lden = qcoeffs(as_tf(L, exp.Ts, "L"))
    cyc = exp.periodic if cyclic is None else bool(cyclic)
    if cyc and not exp.periodic:
        raise InputError("`cyclic=True` needs periodic data (declare `period` in the Experiment).")
    x = exp.u
    s, phi = _filter_signals(x, exp.y, structure, mn, md, lnum, lden, cyc)
    N = x.size
    if instrument_experiment is not None and model is not None:
        raise InputError("give either `instrument_experiment` or `model` for the instruments, not both.")
    if instrument_experiment is not None:
        e2 = instrument_experiment
        if not isinstance(e2, Experiment):
            raise InputTypeError("`instrument_experiment` must be a ddmrc.Experiment.")
        if e2.N != N or not np.allclose(e2.u, x, atol=1e-9 * max(1.0, np.abs(x).max())):
            raise InputError("`instrument_experiment` must repeat the experiment with the same input (same u, same "
                             "length), so that only the noise differs (T §5.1.2).")
        _, z = _filter_signals(x, e2.y, structure, mn, md, lnum, lden, cyc)
        kind = "IV (repeated experiment)"
    elif model is not None:
        yhat = _simulate(as_tf(model, exp.Ts, "model"), x, exp.period if cyc else None)
        _, z = _filter_signals(x, yhat, structure, mn, md, lnum, lden, cyc)
        kind = "IV (model)"
    else:
        return LinearProblem(phi.T, s), "least squares"
    return LinearProblem(z @ phi.T / N, z @ s / N), kind


def _simulate(G, x, period):
    from .systems import lsim, lsim_periodic
    if period is not None:
        return np.tile(lsim_periodic(G, x[:period]), x.size // period)
    return lsim(G, x)


def _combined(exp, e2):
    """Both experiments as one record (for the stability constraint, T §3.6.2).

    The two records are joined end to end: for periodic data (same period) the result is periodic
    with the periods of both, so the constraint (3.16) uses the average over all of them.
    """
    if e2 is None:
        return exp
    if exp.period != e2.period:
        raise InputError(f"`instrument_experiment` declares period={e2.period} but `experiment` has "
                         f"period={exp.period}; a repeated experiment must declare the same period (its data "
                         "also enter the stability constraint).")
    if exp.closed_loop != e2.closed_loop:
        raise InputError("`instrument_experiment` must come from the same scheme as `experiment` (both open "
                         "loop or both closed loop, T Fig 2.1/2.2).")
    kw = {}
    if exp.closed_loop:
        kw = {"u1": np.concatenate([exp.u1, e2.u1])}
    return Experiment(np.concatenate([exp.r, e2.r]), np.concatenate([exp.y, e2.y]), Ts=exp.Ts, period=exp.period,
                      **kw)


def vrft(experiment, M, structure, *, L=None, instrument_experiment=None, model=None, delta_N=None, Ms=None,
         frequencies=None, l2=None, solver=None, cyclic=None, method="active-set"):
    """VRFT controller, optionally with instruments and with stability constraints.

    Parameters
    ----------
    experiment : Experiment
        Open-loop data (or closed-loop data, then ``u2`` is the input).
    M : control.TransferFunction
        Reference model.
    structure : Structure
        Controller parameterisation.
    L : control.TransferFunction, optional
        Filter of the error ``L [M u - K(rho)(1 - M) y]``; default ``1 - M`` (T's VRFT, Campi's
        ``L_v = M(1 - M)`` on the virtual error).
    instrument_experiment : Experiment, optional
        A repeated experiment with the same input: instruments ``beta (1 - M) L y2`` (T §5.1.2).
    model : control.TransferFunction, optional
        A plant model: instruments from its simulated output (T §5.1.2, "identification of the plant").
    delta_N : float, optional
        Stability constraint bound (3.16)/(3.10), estimated from all data (both experiments).
    Ms : control.TransferFunction, optional
        Model of the stability condition (default ``M`` for open-loop data).
    frequencies, solver, method
        As in :func:`ddmrc.cbt`.
    l2 : int, optional
        Spectral window half-width of the stability constraint for non-periodic data; default
        ``max(n_params, min(N // 10, 100))`` (not ``l1`` as in :func:`ddmrc.cbt`: VRFT has no ``l1``).
    cyclic : bool, optional
        Filter periodic data cyclically, i.e. in periodic steady state (default for periodic data);
        ``False`` filters from rest with ``scipy.signal.lfilter`` as the original VRFT.

    Returns
    -------
    TuningResult
        The controller, the criterion value and the stability estimate ``delta-hat``.

    Raises
    ------
    InputError
        Bad arguments: an instrument experiment with another input, length, period or scheme than
        ``experiment``, both ``instrument_experiment`` and ``model``, ``cyclic=True`` on non-periodic
        data, ``delta_N`` outside (0, 1), or a reference model that is unstable or lacks the zeros of
        ``1 - M`` at 1 that the structure's integrators need.
    InputTypeError
        Arguments of the wrong type.
    InfeasibleError
        When no controller in the structure satisfies the stability constraints.

    Notes
    -----
    T §3.6.2 ("Guaranteeing stability for VRFT", Fig. 3.3) adds the stability constraints to VRFT
    with instruments; T §5.1.2 gives the IV estimate (5.4) and, for a repeated experiment, (5.7),
    with asymptotic covariance (5.5).  With instruments and ``delta_N``, the constrained problem
    minimises the squared IV residual ``||(1/N) Z^T (s - Phi rho)||^2``, whose unconstrained
    minimiser is the IV estimate (5.7).
    """
    t0 = time.perf_counter()
    delta_N = check_delta_N(delta_N)
    prob, kind = vrft_problem(experiment, M, structure, L=L, instrument_experiment=instrument_experiment,
                              model=model, cyclic=cyclic)
    both = _combined(experiment, instrument_experiment)
    ms = Ms if Ms is not None else (None if experiment.closed_loop else M)
    if not both.periodic and l2 is None:
        l2 = max(structure.n_params, min(both.N // 10, 100))
    con = stability_constraint(both, structure, delta_N=delta_N, Ms=ms, frequencies=frequencies, l2=l2)
    t1 = time.perf_counter()
    out = solve_problem(prob, con if delta_N is not None else None, solver=solver, method=method)
    t2 = time.perf_counter()
    return tuning_result(out, con, structure, experiment.Ts, delta_N=delta_N, method="VRFT " + kind,
                         timings={"reduce": t1 - t0, "solve": t2 - t1, "total": t2 - t0}, info={"problem": prob})

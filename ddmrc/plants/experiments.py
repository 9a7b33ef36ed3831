"""Run the tuning experiments of T Fig 2.1 (open loop) and Fig 2.2 / 2.8 (closed loop) on a plant.

Any plant that follows the plant protocol (``Ts``, ``reset(seed) -> y0``, ``step(u) -> y``) can be
used; linear plants (:class:`~ddmrc.plants.LinearPlant`) are simulated in one shot, exactly in
periodic steady state for periodic excitation (T assumption A5: no transients).

Noise: a seed and either ``noise_std`` (standard deviation of the white noise ``e`` driving the
noise model ``H``, at the plant output) or ``snr``, the variance ratio ``var(y0)/var(v)`` of the
noise-free output ``y0`` to the output noise ``v`` (as T specifies its examples).  ``seed`` may be
an int, a :class:`numpy.random.SeedSequence` or a :class:`numpy.random.Generator`.
"""

import numpy as np

from .. import montecarlo
from ..data import Experiment
from ..exceptions import InputError
from ..signals import snr_noise_std
from ..systems import as_tf, lsim, lsim_periodic, polyadd, polymul, qcoeffs, qtf, roots_q
from .linear import LinearPlant, LTIFilter
from .simulate import closed_loop, open_loop

__all__ = ["open_loop_experiment", "closed_loop_experiment"]


def _check_periodic(r, period, name="r"):
    r = np.asarray(r, dtype=float)
    if r.ndim != 1 or r.size < 2:
        raise InputError(f"`{name}` must be a 1-D signal.")
    if not np.all(np.isfinite(r)):
        raise InputError(f"`{name}` contains NaN or inf.")
    if period is None:
        return r
    if int(period) != period or period < 3:
        raise InputError(f"`period` must be an integer >= 3, got {period!r}.")
    P = int(period)
    if r.size % P:
        raise InputError(f"`{name}` has {r.size} samples, not a whole number of periods of {P}.")
    one = r[:P]
    if not np.allclose(r.reshape(-1, P), one[None, :], rtol=0, atol=1e-12 * max(1.0, np.abs(r).max())):
        raise InputError(f"`{name}` is not periodic with period {P}.")
    return r


def _noise_std(plant, y0, noise_std, snr):
    if snr is not None and noise_std is not None:
        raise InputError("give either `noise_std` or `snr`, not both.")
    H = getattr(plant, "H", None)
    if snr is not None:
        return snr_noise_std(y0, snr, H)
    if noise_std is not None:
        if not np.isfinite(noise_std) or noise_std < 0:
            raise InputError(f"`noise_std` must be a non-negative number, got {noise_std!r}.")
        return float(noise_std)
    return float(getattr(plant, "noise_std", 0.0))


def _warmup(den, tol=1e-13, cap=200_000):
    r = roots_q(den)
    rmax = float(np.max(np.abs(r))) if r.size else 0.0
    if rmax >= 1:
        return cap
    if rmax == 0:
        return 8
    return int(min(cap, np.ceil(np.log(tol) / np.log(rmax)) + 8))


def open_loop_experiment(plant, r, *, period=None, noise_std=None, snr=None, seed=None, warmup_periods=2):
    """Open-loop experiment of T Fig 2.1: ``u = r``, ``y = G r + v``.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant (stable, for an open-loop experiment).
    r : array_like
        Excitation (a whole number of periods if ``period`` is given).
    period : int, optional
        Declares periodic data; the output is in periodic steady state.
    noise_std, snr : float, optional
        Output noise by standard deviation or by SNR (variance ratio); default: the plant's own.
    seed : int, SeedSequence or Generator, optional
        Seed of the noise.
    warmup_periods : int
        For plants without a transfer function: periods run before recording.

    Returns
    -------
    Experiment
        With ``info`` holding ``y0`` (noise-free output), ``v`` (noise), ``noise_std`` and ``snr``.

    Raises
    ------
    InputError
        On bad signals, or a linear plant with poles outside the unit circle (use the closed-loop
        scheme).  Poles on the unit circle (an integrator) are accepted; a periodic steady state
        then needs an input without energy at those frequencies (zero mean for an integrator).

    Notes
    -----
    The scheme of T §2.2.1 for stable plants; the data of the error (2.10) and of the stability
    constraint (3.6).  With ``period`` the data satisfy A5 exactly (no transient).
    """
    r = _check_periodic(r, period)
    rng = montecarlo.rng(seed)
    if isinstance(plant, LinearPlant):
        poles = roots_q(qcoeffs(plant.G)[1])
        if poles.size and np.any(np.abs(poles) > 1 + 1e-9):
            bad = np.round(poles[np.abs(poles) > 1], 4).tolist()
            raise InputError(f"`plant` is unstable (poles {bad}): its "
                             "open-loop output grows without bound and has no periodic steady state. Run "
                             "closed_loop_experiment with a stabilising controller (T Fig 2.2) instead.")
        if period is not None:
            y0 = np.tile(lsim_periodic(plant.G, r[:period]), r.size // period)
        else:
            y0 = lsim(plant.G, r)
        s = _noise_std(plant, y0, noise_std, snr)
        v = plant.noise(r.size, rng, s)
        y = y0 + v
    else:
        nw = (warmup_periods * period) if period is not None else 0
        rr = np.concatenate([np.tile(r[:period], warmup_periods), r]) if nw else r
        y_all = open_loop(plant, rr, seed=rng)
        y0 = y_all[nw:]
        s = _noise_std(plant, y0, noise_std, snr)
        v = s * rng.standard_normal(r.size) if s else np.zeros(r.size)
        y = y0 + v
    info = {"y0": y0, "v": v, "noise_std": s, "snr": (np.var(y0) / np.var(v)) if np.var(v) > 0 else np.inf}
    return Experiment(r, y, Ts=plant.Ts, period=period, info=info)


def closed_loop_experiment(plant, controller, r, reference=None, *, period=None, noise_std=None, snr=None,
                           seed=None, warmup_periods=2):
    """Closed-loop experiment of T Fig 2.2 (and Fig 2.8 with a ``reference``).

    The controller acts on the tracking error, ``u1 = K (reference - y)``; the excitation is added at
    the plant input, ``u2 = u1 + r``; ``y = G u2 + v``.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant (may be unstable).
    controller : control.TransferFunction
        The stabilising controller ``K_s`` (the tuning methods do not need it; it only runs the
        experiment).
    r : array_like
        Excitation added at the plant input.
    reference : array_like, optional
        Reference of the loop (``alpha_d`` of T Fig 2.8), default 0.
    period, noise_std, snr, seed, warmup_periods
        As in :func:`open_loop_experiment`; ``snr`` is ``var(y0)/var(v)`` with ``y0`` the noise-free
        closed-loop output and ``v`` the noise added at the plant output.

    Returns
    -------
    Experiment
        Closed-loop data (``u1``, ``u2``), ``info`` with ``y0``, ``v``, ``noise_std``, ``snr``.

    Raises
    ------
    InputError
        If the controller does not stabilise a linear plant, or on bad signals.

    Notes
    -----
    The scheme of T §2.2.2 for unstable plants (T Fig. 2.2): the data of the error (2.11) and of the
    closed-loop stability constraint (3.19).  T §2.5 adds a reference ``alpha_d`` (Fig. 2.8).
    """
    r = _check_periodic(r, period)
    ref = np.zeros(r.size) if reference is None else np.asarray(reference, dtype=float)
    if ref.shape != r.shape:
        raise InputError(f"`reference` must have the {r.size} samples of `r`, got {ref.size}.")
    if not np.all(np.isfinite(ref)):
        raise InputError("`reference` contains NaN or inf.")
    rng = montecarlo.rng(seed)
    Ts = plant.Ts
    K = as_tf(controller, Ts, "controller")
    if isinstance(plant, LinearPlant):
        bg, ag = qcoeffs(plant.G)
        bk, ak = qcoeffs(K)
        if bg[0] != 0 and bk[0] != 0:
            raise InputError("the loop has an algebraic loop: plant and controller both have a direct feedthrough; "
                             "one of them must be strictly proper.")
        c = polyadd(polymul(ag, ak), polymul(bg, bk))
        rr = roots_q(c)
        if rr.size and np.any(np.abs(rr) >= 1):
            raise InputError("`controller` does not stabilise the plant (closed-loop poles on or outside the unit "
                             "circle): a closed-loop experiment needs a stabilising controller.")
        tf = lambda n: qtf(n, c, Ts)  # noqa: E731
        y_r, u1_r = tf(polymul(bg, ak)), tf(-polymul(bg, bk))       # r -> y = G S, r -> u1 = -T
        y_d, u1_d = tf(polymul(bg, bk)), tf(polymul(ag, bk))        # ref -> y = T, ref -> u1 = K S
        y_v, u1_v = tf(polymul(ag, ak)), tf(-polymul(ag, bk))       # v -> y = S, v -> u1 = -K S
        nw = _warmup(c)

        def sim(sys, x, periodic):
            if periodic:
                return np.tile(lsim_periodic(sys, x[:period]), x.size // period)
            xx = np.concatenate([np.zeros(nw), x])
            return lsim(sys, xx)[nw:]

        per = period is not None
        y0 = sim(y_r, r, per)
        u10 = sim(u1_r, r, per)
        if reference is not None:
            ref_per = per and np.allclose(ref.reshape(-1, period), ref[:period][None, :])
            y0 = y0 + sim(y_d, ref, ref_per)
            u10 = u10 + sim(u1_d, ref, ref_per)
        s = _noise_std(plant, y0, noise_std, snr)
        v = plant.noise(r.size + nw, rng, s)
        y = y0 + lsim(y_v, v)[nw:]
        u1 = u10 + lsim(u1_v, v)[nw:]
        v = v[nw:]
    else:
        nw = warmup_periods * period if period is not None else 0
        rr = np.concatenate([np.tile(r[:period], warmup_periods) if nw else r[:0], r])
        dd = np.concatenate([np.tile(ref[:period], warmup_periods) if nw else ref[:0], ref])
        y0a, u10a = _run_closed(plant, K, rr, dd, np.zeros(rr.size), rng)
        y0 = y0a[nw:]
        s = _noise_std(plant, y0, noise_std, snr)
        va = s * rng.standard_normal(rr.size) if s else np.zeros(rr.size)
        ya, u1a = _run_closed(plant, K, rr, dd, va, rng) if s else (y0a, u10a)
        y, u1, v = ya[nw:], u1a[nw:], va[nw:]
    info = {"y0": y0, "v": v, "noise_std": s, "snr": (np.var(y0) / np.var(v)) if np.var(v) > 0 else np.inf,
            "controller": K}
    return Experiment(r, y, u1=u1, Ts=Ts, period=period, info=info)


def _run_closed(plant, K, r, ref, v, rng):
    run = closed_loop(plant, LTIFilter.from_tf(K), r, ref, noise=v, seed=rng)
    return run.y, run.u

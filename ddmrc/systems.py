"""Thin helpers over python-control for discrete-time SISO systems written in powers of q^-1.

The thesis writes every operator as a ratio of polynomials in the backward shift ``q^-1``
(``G(q^-1) = 0.7893 q^-3 / (1 - 1.418 q^-1 + ...)``).  :func:`qtf` builds a
:class:`control.TransferFunction` from such coefficients and :func:`qcoeffs` gives them back;
internally ddmrc works with the q^-1 coefficient arrays because filtering
(:func:`scipy.signal.lfilter`) and frequency evaluation use them directly.

Frequency responses are evaluated as ``H(e^{jw}) = B(e^{-jw}) / A(e^{-jw})`` with ``w`` in
rad/sample; multiply by ``1/Ts`` to get rad/s.
"""

import numbers

import control
import numpy as np
from scipy import signal
from scipy.optimize import minimize_scalar

from .exceptions import InputError, InputTypeError

# The q^-1 polynomial helpers live in ddmrc.polynomials; re-exported so that existing imports keep working.
from .polynomials import (  # noqa: F401
    polyadd,
    polymul,
    polyval_q,
    remove_unit_roots,
    roots_q,
    trim_q,
    unit_root_multiplicity,
)

__all__ = [
    "qtf", "qcoeffs", "as_tf", "freqresp", "is_stable", "is_proper", "is_strictly_proper", "closed_loop",
    "characteristic_polynomial", "is_stabilizing", "check_one_minus", "lsim", "lsim_periodic", "freq_grid",
    "dft_frequencies", "h2norm2", "hinfnorm", "check_model", "one_minus", "check_noise_model",
]


def _coeffs(x, name):
    if isinstance(x, (str, bytes)):
        raise InputTypeError(f"`{name}` is a {type(x).__name__} ({x[:40]!r}); give the coefficients in powers of q^-1 "
                             "as a sequence of numbers, e.g. [0, 0.5].")
    try:
        a = np.atleast_1d(np.array(x))
    except (TypeError, ValueError) as err:
        raise InputTypeError(f"`{name}` must be a sequence of numbers (coefficients in powers of q^-1); numpy "
                             f"cannot make an array of the {type(x).__name__} given ({err}).") from None
    if a.dtype.kind == "c":
        imag = np.abs(a.imag)
        if imag.max() > 100 * np.finfo(float).eps * max(float(np.abs(a).max()), 1e-300):
            raise InputError(f"`{name}` has complex coefficients (imaginary parts up to {imag.max():.3g}): a "
                             "transfer function of real signals has real coefficients. If they come from roots, "
                             "give every complex root with its conjugate (np.poly then returns real coefficients), or "
                             "pass np.real(...) if the imaginary parts are rounding.")
        a = a.real
    try:
        a = a.astype(float)
    except (TypeError, ValueError):
        raise InputTypeError(f"`{name}` must be a sequence of numbers (coefficients in powers of q^-1), got "
                             f"{a.dtype.name} values such as {a.ravel()[:1].tolist()}.") from None
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"`{name}` must be a non-empty 1-D sequence of coefficients in powers of q^-1.")
    bad = ~np.isfinite(a)
    if bad.any():
        where = ", ".join(f"q^-{i}" for i in np.flatnonzero(bad)[:5])
        raise InputError(f"`{name}` contains NaN or inf (the coefficients of {where}); give finite coefficients.")
    return a


def _check_Ts(Ts, name="Ts"):
    """A positive, finite sampling time as a float."""
    if isinstance(Ts, np.ndarray) and Ts.ndim == 0:
        Ts = Ts[()]
    if isinstance(Ts, (bool, np.bool_)) or not isinstance(Ts, (numbers.Real, np.floating, np.integer)):
        raise InputTypeError(f"`{name}` must be a positive sampling time in seconds (a float), got "
                             f"{type(Ts).__name__} {Ts!r}.")
    if not np.isfinite(Ts) or Ts <= 0:
        raise InputError(f"`{name}` must be a positive sampling time, got {Ts!r}.")
    return float(Ts)


def qtf(num, den, Ts):
    """Transfer function from coefficients in powers of ``q^-1``.

    Parameters
    ----------
    num, den : array_like
        Coefficients ``[b0, b1, ...]`` and ``[a0, a1, ...]`` of
        ``B(q^-1) = b0 + b1 q^-1 + ...`` and ``A(q^-1) = a0 + a1 q^-1 + ...``.
    Ts : float
        Sampling time (``dt`` of the returned system), positive.

    Returns
    -------
    control.TransferFunction
        ``B(q^-1)/A(q^-1)`` with ``dt=Ts``.

    Raises
    ------
    InputError
        If a coefficient array is empty, not finite or complex, ``a0 = 0`` or ``Ts`` is not positive.
    InputTypeError
        If the coefficients are not numbers or ``Ts`` is not a number.

    Notes
    -----
    T writes every operator in the backward shift ``q^-1``, e.g. the controller
    ``K(q^-1, rho) = beta^T(q^-1) rho`` of (2.7) and the plants of §3.6; ``qtf`` takes those
    coefficients as printed.  The arrays are zero-padded to equal length so that python-control,
    which works in powers of ``z``, sees the same system.

    Examples
    --------
    >>> G = qtf([0, 1], [1], 1)   # one-sample delay q^-1 = 1/z
    >>> qcoeffs(G)
    (array([0., 1.]), array([1.]))
    """
    b = _coeffs(num, "num")
    a = _coeffs(den, "den")
    if a[0] == 0:
        raise InputError("`den` must have a nonzero leading coefficient a0 (the q^0 term); "
                         "a system with a0 = 0 is not causal in q^-1 form.")
    if Ts is None:
        raise InputError("`Ts` must be a positive sampling time, got None.")
    Ts = _check_Ts(Ts)
    n = max(b.size, a.size)
    bz = np.concatenate([b, np.zeros(n - b.size)])
    az = np.concatenate([a, np.zeros(n - a.size)])
    return control.tf(bz, az, float(Ts))


def qcoeffs(sys):
    """Coefficients ``(num, den)`` in powers of q^-1 of a discrete SISO transfer function.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        A discrete-time SISO system (anything :func:`as_tf` accepts without a sampling time).

    Returns
    -------
    num, den : ndarray
        ``B(q^-1)`` and ``A(q^-1)`` in ascending powers of ``q^-1``, trailing zeros removed and
        ``den[0] = 1``.

    Raises
    ------
    InputError
        If the system is continuous-time, not SISO or not proper (not causal).

    Notes
    -----
    The inverse of :func:`qtf`: the q^-1 form in which T writes systems (e.g. (2.7)), and in which
    :func:`scipy.signal.lfilter` filters.

    Examples
    --------
    >>> qcoeffs(qtf([0, 0.5], [1, -0.5], 1))
    (array([0. , 0.5]), array([ 1. , -0.5]))
    """
    sys = as_tf(sys)
    bz = np.atleast_1d(np.asarray(sys.num[0][0], dtype=float))
    az = np.atleast_1d(np.asarray(sys.den[0][0], dtype=float))
    bz = np.trim_zeros(bz, "f") if np.any(bz) else np.zeros(1)
    az = np.trim_zeros(az, "f")
    nb, na = bz.size - 1, az.size - 1
    if nb > na:
        raise InputError("the transfer function is not proper (more zeros than poles): it is not causal "
                         "and cannot be written in powers of q^-1; add delays or poles.")
    b = np.concatenate([np.zeros(na - nb), bz]) / az[0]
    a = az / az[0]
    return trim_q(b), trim_q(a)


def as_tf(sys, Ts=None, name="system", check_dt=True):
    """Return ``sys`` as a discrete SISO :class:`control.TransferFunction`.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace, scipy.signal.dlti, float or tuple
        A system (python-control, or a discrete scipy.signal ``TransferFunction``, ``ZerosPolesGain``
        or ``StateSpace``, i.e. a ``dlti``), a scalar static gain (needs ``Ts``) or a ``(num, den)``
        pair of q^-1 coefficients (needs ``Ts``).
    Ts : float, optional
        Sampling time expected by the caller (of the data or the plant).
    name : str, optional
        Name of the argument, used in error messages.
    check_dt : bool, optional
        With ``Ts`` given, reject a system sampled with another ``dt`` (``dt=True``, "some discrete
        time", is accepted).

    Returns
    -------
    control.TransferFunction
        The system, discrete-time and SISO.

    Raises
    ------
    InputError
        If ``sys`` is not SISO, continuous-time, sampled with another ``dt`` or not finite.
    InputTypeError
        If ``sys`` is none of the accepted types.

    Notes
    -----
    Not in T: the input check behind every function that takes a system.  A scipy ``dlti`` is
    converted with its ``dt`` (``dt=True``, scipy's default, means "some discrete time" as in
    python-control); its ``num`` and ``den`` are in powers of ``z``, as python-control's are.
    """
    if isinstance(sys, signal.lti):
        raise InputError(f"`{name}` is a continuous-time scipy.signal system; discretise it first "
                         f"(e.g. {type(sys).__name__.replace('Continuous', '')}.to_discrete(Ts)) or build it with "
                         "dt=Ts.")
    if isinstance(sys, signal.dlti):
        sys = _from_scipy(sys, name)
    if isinstance(sys, control.StateSpace):
        sys = control.ss2tf(sys)
    if isinstance(sys, control.TransferFunction):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InputError(f"`{name}` must be SISO, got {sys.noutputs}x{sys.ninputs}.")
        if sys.dt is None or sys.dt is False or sys.dt == 0:
            raise InputError(f"`{name}` is continuous-time; discretise it first "
                             "(e.g. control.sample_system(sys, Ts, 'zoh')).")
        if (check_dt and Ts is not None and sys.dt is not True
                and abs(float(sys.dt) - float(Ts)) > 1e-9 * float(Ts)):
            raise InputError(f"`{name}` has dt={sys.dt} but Ts={Ts} is needed here (the sampling time of the "
                             "data or plant); build it with that sampling time "
                             f"(e.g. ddmrc.qtf(num, den, {Ts})).")
        return sys
    if isinstance(sys, (numbers.Real, np.number)) and not isinstance(sys, (bool, np.bool_)):
        if not np.isfinite(sys):
            raise InputError(f"`{name}` is the scalar {sys!r}; a static gain must be finite.")
        if Ts is None:
            raise InputError(f"`{name}` is a scalar; a sampling time is needed to make it a system.")
        return qtf([float(sys)], [1.0], Ts)
    if isinstance(sys, (tuple, list)) and len(sys) == 2:
        if Ts is None:
            raise InputError(f"`{name}` given as (num, den) needs a sampling time.")
        return qtf(sys[0], sys[1], Ts)
    raise InputTypeError(f"`{name}` must be a discrete control.TransferFunction (see ddmrc.qtf), control.StateSpace "
                         f"or scipy.signal.dlti, got {type(sys).__name__}.")


def _from_scipy(sys, name):
    """A discrete scipy.signal system as a control.TransferFunction (same dt, SISO only)."""
    if isinstance(sys, signal.StateSpace):
        n_out, n_in = sys.C.shape[0], sys.B.shape[1]
    elif isinstance(sys, signal.TransferFunction):
        n_out, n_in = np.atleast_2d(sys.num).shape[0], 1
    else:                                   # ZerosPolesGain: SISO in scipy
        n_out, n_in = 1, 1
    if n_out != 1 or n_in != 1:
        raise InputError(f"`{name}` must be SISO, got a scipy.signal system with {n_out} output(s) and "
                         f"{n_in} input(s).")
    dt = sys.dt
    if dt is not True and (isinstance(dt, bool) or not np.isfinite(dt) or dt <= 0):
        raise InputError(f"`{name}` has dt={dt!r}; a discrete system needs a positive sampling time (or dt=True).")
    if isinstance(sys, signal.StateSpace):
        mats = [np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D)]
        if not all(np.all(np.isfinite(m)) for m in mats):
            raise InputError(f"`{name}` has NaN or inf in its state-space matrices.")
        return control.ss2tf(control.ss(*mats, True if dt is True else float(dt)))
    tf = sys if isinstance(sys, signal.TransferFunction) else sys.to_tf()
    num = np.atleast_2d(np.asarray(tf.num, dtype=float))
    den = np.atleast_1d(np.asarray(tf.den, dtype=float))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise InputError(f"`{name}` has NaN or inf coefficients.")
    return control.tf(num[0], den, True if dt is True else float(dt))


def freqresp(sys, w):
    """Frequency response ``H(e^{jw})`` of a discrete system at ``w`` (rad/sample).

    Parameters
    ----------
    sys : control.TransferFunction or tuple
        A transfer function or a ``(num, den)`` pair of q^-1 coefficients.
    w : array_like
        Frequencies in rad/sample (multiply rad/s by ``Ts``).

    Returns
    -------
    ndarray of complex
        ``B(e^{-jw}) / A(e^{-jw})`` at each ``w``.

    Notes
    -----
    T writes frequency responses as ``G(e^{-j omega})`` (e.g. the filter (2.33)): the q^-1
    polynomials evaluated at ``q^-1 = e^{-j omega}``, which is what this computes.
    """
    if isinstance(sys, (tuple, list)):
        b, a = sys
    else:
        b, a = qcoeffs(sys)
    return polyval_q(b, w) / polyval_q(a, w)


def is_proper(sys):
    """True if the system is causal (proper).

    Parameters
    ----------
    sys : control.TransferFunction
        A discrete SISO system.

    Returns
    -------
    bool
        Whether it can be written in powers of q^-1 (no more zeros than poles).

    Notes
    -----
    Not in T as a test.  Only proper systems have a q^-1 form; T §2.1 asks more of the reference
    model, which must be strictly proper (:func:`is_strictly_proper`).
    """
    try:
        qcoeffs(sys)
        return True
    except InputError:
        return False


def is_strictly_proper(sys):
    """True if the system has at least one sample of delay (``b0 = 0``).

    Parameters
    ----------
    sys : control.TransferFunction
        A discrete SISO system.

    Returns
    -------
    bool
        Whether the q^-1 numerator starts with 0.

    Notes
    -----
    T §2.1 requires a strictly proper reference model ``M``: then ``M != 1`` and the ideal
    controller (2.3) exists, and ``K* G = M (1 - M)^-1`` is causal.
    """
    b, _ = qcoeffs(sys)
    return b[0] == 0


def is_stable(sys, margin=0.0):
    """True if all poles are strictly inside the circle of radius ``1 - margin``.

    Parameters
    ----------
    sys : control.TransferFunction or tuple
        A transfer function or a ``(num, den)`` pair of q^-1 coefficients.
    margin : float, optional
        Stability margin: poles must satisfy ``|p| < 1 - margin``.

    Returns
    -------
    bool
        Whether the system is stable (a system without poles is).

    Notes
    -----
    Not in T as a function: stability of ``M`` (T §2.1) and of ``Delta(rho)`` (condition 1 of
    Theorem 3.1) are checked with it.
    """
    _, a = qcoeffs(sys) if not isinstance(sys, (tuple, list)) else sys
    r = roots_q(a)
    return bool(np.all(np.abs(r) < 1.0 - margin)) if r.size else True


def characteristic_polynomial(G, K):
    """Closed-loop characteristic polynomial ``A_G A_K + B_G B_K`` (q^-1 coefficients).

    Parameters
    ----------
    G, K : control.TransferFunction
        Plant and controller.

    Returns
    -------
    ndarray
        Coefficients in ascending powers of q^-1.

    Notes
    -----
    No cancellation is made, so hidden unstable modes (unstable pole-zero cancellations between
    plant and controller) show up: its roots decide internal stability, the property that
    Theorem 3.1 guarantees and that the stability test of chapter 4 checks from data.
    """
    bg, ag = qcoeffs(G)
    bk, ak = qcoeffs(K)
    return polyadd(polymul(ag, ak), polymul(bg, bk))


def is_stabilizing(G, K):
    """True if ``K`` internally stabilises ``G`` in negative feedback.

    Parameters
    ----------
    G, K : control.TransferFunction
        Plant and controller.

    Returns
    -------
    bool
        Whether every root of :func:`characteristic_polynomial` lies inside the unit circle.

    Notes
    -----
    The loop of T Fig. 2.2 (``u = K (r - y)``).  This is the model-based truth against which the
    data-driven guarantee of Theorem 3.1 and the test of chapter 4 are judged.
    """
    r = roots_q(characteristic_polynomial(G, K))
    return bool(np.all(np.abs(r) < 1.0)) if r.size else True


def closed_loop(G, K):
    """Complementary sensitivity ``T = KG/(1+KG)`` and sensitivity ``S = 1/(1+KG)``.

    Parameters
    ----------
    G, K : control.TransferFunction
        Plant and controller, with the sampling time of ``G``.

    Returns
    -------
    T, S : control.TransferFunction
        Built from the uncancelled polynomials ``T = B_G B_K / (A_G A_K + B_G B_K)`` and
        ``S = A_G A_K / (A_G A_K + B_G B_K)``.

    Notes
    -----
    ``T`` is the achieved closed loop ``K(rho) G / (1 + K(rho) G)`` that the model reference
    criterion (2.1) compares with ``M``; for ``K = K*``, ``T = M`` (2.2) and ``S = 1 - M`` (2.4).
    """
    bg, ag = qcoeffs(G)
    bk, ak = qcoeffs(K)
    c = polyadd(polymul(ag, ak), polymul(bg, bk))
    return qtf(polymul(bg, bk), c, G.dt), qtf(polymul(ag, ak), c, G.dt)


def lsim(sys, u, zi=None):
    """Response of a discrete system to ``u`` from zero initial state (``scipy.signal.lfilter``).

    Parameters
    ----------
    sys : control.TransferFunction or tuple
        A transfer function or a ``(num, den)`` pair of q^-1 coefficients.
    u : array_like
        Input samples.
    zi : None
        Not used: the initial state is always zero (the argument is accepted and ignored).

    Returns
    -------
    ndarray
        Output samples, as many as ``u``.

    Notes
    -----
    Not in T: the time-domain filtering behind T's signals, e.g. ``eps_c = L [M r - K(rho)(1 - M) y]``
    of (2.10).
    """
    b, a = qcoeffs(sys) if not isinstance(sys, (tuple, list)) else sys
    return signal.lfilter(b, a, np.asarray(u, dtype=float))


def lsim_periodic(sys, u_period):
    """Periodic steady-state response to the periodic input whose one period is ``u_period``.

    Parameters
    ----------
    sys : control.TransferFunction or tuple
        A transfer function or a ``(num, den)`` pair of q^-1 coefficients.
    u_period : array_like
        One period (``Np`` samples) of the input.

    Returns
    -------
    ndarray
        One period of the output in periodic steady state.

    Raises
    ------
    InputError
        If the system has a pole on the unit circle at an excited line, or poles outside it.

    Notes
    -----
    Computed exactly in the frequency domain, ``Y_k = H(e^{j w_k}) U_k`` with ``w_k = 2 pi k / Np``
    (no transient): the steady state that T §2.4.4 assumes for periodic data, where the
    correlations and spectra are those of one period ((2.15), (2.16)).  The system may have poles on
    the unit circle only at lines where the input has no energy (e.g. an integrator with a
    zero-mean input; its DC output level is then set to zero).
    """
    b, a = qcoeffs(sys) if not isinstance(sys, (tuple, list)) else sys
    u = np.asarray(u_period, dtype=float)
    Np = u.size
    U = np.fft.fft(u)
    w = 2 * np.pi * np.arange(Np) / Np
    A = polyval_q(a, w)
    B = polyval_q(b, w)
    r = roots_q(a)
    if r.size and np.any(np.abs(r) > 1 + 1e-9):
        raise InputError("the system is unstable: a periodic steady state does not exist.")
    scale = np.abs(U).max() if np.any(U) else 1.0
    # lines that coincide with a pole on the unit circle (from the roots, not from |A| alone: a stable
    # but slow system, e.g. poles at 0.997, has a tiny |A(1)| and still a periodic steady state)
    small = np.zeros(Np, dtype=bool)
    for p in r[np.abs(np.abs(r) - 1) < 1e-7]:
        k = int(np.round(np.angle(p) * Np / (2 * np.pi))) % Np
        if abs((np.angle(p) - 2 * np.pi * k / Np + np.pi) % (2 * np.pi) - np.pi) < 1e-6:
            small[k] = True
    if np.any(small & (np.abs(U) > 1e-9 * scale * Np)):
        raise InputError("the system has a pole on the unit circle at a frequency the input excites "
                         "(e.g. an integrator and a nonzero-mean input): no periodic steady state exists; "
                         "remove the mean of the input or simulate in the time domain.")
    H = np.where(small, 0.0, B / np.where(small, 1.0, A))
    return np.real(np.fft.ifft(H * U))


def freq_grid(Ts=1.0, n=2000, wmin=None, wmax=None):
    """Logarithmic frequency grid in rad/s up to the Nyquist frequency ``pi/Ts``.

    Parameters
    ----------
    Ts : float, optional
        Sampling time.
    n : int, optional
        Number of frequencies.
    wmin, wmax : float, optional
        Grid limits in rad/s; by default ``wmax = pi/Ts`` and ``wmin = wmax / 1000``.

    Returns
    -------
    ndarray
        ``n`` frequencies in rad/s, log-spaced.

    Notes
    -----
    Not in T: the axis of the magnitude plots, such as T Fig. 3.2.
    """
    wmax = np.pi / Ts if wmax is None else wmax
    wmin = wmax * 1e-3 if wmin is None else wmin
    return np.logspace(np.log10(wmin), np.log10(wmax), n)


def dft_frequencies(Np, half=True):
    """DFT frequencies ``w_k = 2 pi k / Np`` (rad/sample).

    Parameters
    ----------
    Np : int
        Period length.
    half : bool, optional
        If True, only ``k = 0..floor((Np-1)/2)``; otherwise ``k = 0..Np-1``.

    Returns
    -------
    ndarray
        The frequencies in rad/sample.

    Notes
    -----
    The lines of the periodic spectrum (2.16); ``half=True`` gives the lines at which (3.16)
    places its stability constraints.
    """
    k = np.arange((Np - 1) // 2 + 1 if half else Np)
    return 2 * np.pi * k / Np


def h2norm2(num, den, n=1 << 16):
    """Squared H2 norm ``(1/2pi) int |H(e^{jw})|^2 dw`` of a stable discrete system.

    Parameters
    ----------
    num, den : array_like
        q^-1 coefficients of a stable system.
    n : int, optional
        Number of equally spaced frequencies on ``[0, 2 pi)``.

    Returns
    -------
    float
        The squared norm.

    Notes
    -----
    The norm of the criteria (2.1) and (2.6).  The rectangle rule on ``n`` equally spaced
    frequencies is exact for a stable rational function up to the aliasing of its impulse response
    (error of order ``|pole|^n``).
    """
    w = 2 * np.pi * np.arange(n) / n
    h = polyval_q(num, w) / polyval_q(den, w)
    return float(np.mean(np.abs(h) ** 2))


def hinfnorm(sys, n=1 << 14):
    """H-infinity norm on a dense uniform grid, refined around the peak.

    Parameters
    ----------
    sys : control.TransferFunction or tuple
        A transfer function or a ``(num, den)`` pair of q^-1 coefficients.
    n : int, optional
        Number of grid frequencies in ``[0, pi]``.

    Returns
    -------
    norm : float
        ``max_w |H(e^{jw})|``.
    w_peak : float
        Where the maximum is, in rad/sample.

    Notes
    -----
    The norm of the stability condition ``delta(rho) = ||Delta(rho)||_inf`` of (3.4).  A bounded
    golden-section search between the neighbours of the largest grid value refines the peak; the
    result is a lower bound that can miss a peak narrower than the grid.
    """
    b, a = qcoeffs(sys) if not isinstance(sys, (tuple, list)) else sys
    w = np.linspace(0, np.pi, n)
    mag = np.abs(polyval_q(b, w) / polyval_q(a, w))
    i = int(np.argmax(mag))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, n - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: -abs(polyval_q(b, x) / polyval_q(a, x)), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-12})
        if -res.fun > mag[i]:
            return float(-res.fun), float(res.x)
    return float(mag[i]), float(w[i])


def check_model(M, Ts, name="M"):
    """Validate a reference model and return its q^-1 coefficients ``(num, den)``.

    Parameters
    ----------
    M : control.TransferFunction or tuple
        The reference model (or ``Ms``), or a ``(num, den)`` pair.
    Ts : float or None
        Sampling time of the data; ``M`` must have this ``dt`` (or ``dt=True``).
    name : str, optional
        Name of the argument, used in error messages.

    Returns
    -------
    num, den : ndarray
        The q^-1 coefficients of ``M``.

    Raises
    ------
    InputError
        If ``M`` is not proper, not stable, or sampled with another ``Ts`` than the data.

    Notes
    -----
    T §2.1 asks for a stable, strictly proper ``M``.  This check enforces stability and
    properness only: strict properness is not checked here.
    """
    M = as_tf(M, Ts, name, check_dt=False)          # dt is checked below, after properness and stability
    if not is_proper(M):
        raise InputError(f"`{name}` is not proper (not causal): give a reference model with at least as many "
                         "poles as zeros.")
    b, a = qcoeffs(M)
    if not is_stable((b, a)):
        raise InputError(f"`{name}` is not stable (poles {np.round(roots_q(a), 4).tolist()}): a reference model "
                         "must be stable; move its poles inside the unit circle.")
    dt = M.dt
    if Ts is not None and dt is not True and abs(float(dt) - float(Ts)) > 1e-9 * float(Ts):
        raise InputError(f"`{name}` has dt={dt} but the data have Ts={Ts}; build it with the data's "
                         "sampling time (e.g. ddmrc.qtf(num, den, Ts)).")
    return b, a


def check_one_minus(num, den, name="M"):
    """Refuse a reference model with ``1 - M`` identically zero (``M = 1``).

    Parameters
    ----------
    num, den : array_like
        q^-1 coefficients of the model (e.g. from :func:`check_model`).
    name : str
        Its argument name (``"M"`` or ``"Ms"``), for the message.

    Raises
    ------
    InputError
        If ``1 - M`` vanishes identically: every error signal of T then vanishes.

    Notes
    -----
    T §2.1: the reference model is strictly proper (at least one sample of delay), so ``1 - M`` is not
    zero; with ``M = 1`` the criterion (2.1) and the regressors ``K(rho)(1 - M) y`` vanish, and for ``Ms``
    the stability error ``Delta = Ms - K(1 - Ms)G`` of (3.2) is 1 for every controller.
    """
    onum, _ = one_minus(num, den)
    if not np.any(onum):
        what = ("the stability error Delta(rho) = Ms - K(rho)(1 - Ms)G is then 1 for every controller, so no "
                "delta_N < 1 can be met" if name == "Ms" else
                "the criterion (2.1) and every regressor K(rho)(1 - M) y then vanish, so the data cannot determine "
                "the controller (the ideal controller (2.3) does not exist)")
        raise InputError(f"`{name}` = 1: 1 - {name} is identically zero, and {what}. A reference model must be "
                         f"strictly proper (T §2.1: at least one sample of delay), e.g. "
                         f"ddmrc.qtf([0, 0.4], [1, -0.6], Ts).")


def one_minus(num, den):
    """Coefficients of ``1 - num/den`` as ``(den - num, den)``.

    Parameters
    ----------
    num, den : array_like
        q^-1 coefficients of ``M``.

    Returns
    -------
    num, den : ndarray
        q^-1 coefficients of ``1 - M``.

    Notes
    -----
    ``1 - M`` is the ideal sensitivity (2.4); it filters ``y`` in every error signal of T, e.g.
    (2.10), (3.6).
    """
    return trim_q(polyadd(den, -np.asarray(num, dtype=float))), np.asarray(den, dtype=float)


def check_noise_model(H, Ts=None, name="H"):
    """Validate a noise model ``H_v``: discrete, proper, monic, stable, with a stable inverse.

    Parameters
    ----------
    H : control.TransferFunction, scipy.signal.dlti or tuple
        The noise model (anything :func:`as_tf` accepts).
    Ts : float, optional
        Sampling time of the plant; ``H`` must have this ``dt`` (or ``dt=True``).
    name : str, optional
        Name of the argument, used in error messages.

    Returns
    -------
    control.TransferFunction
        ``H`` as a discrete SISO transfer function.

    Raises
    ------
    InputError
        If ``H`` is not proper, not monic (``h(0) = b0/a0 != 1``), not stable, or has zeros on or
        outside the unit circle, or is sampled with another ``dt``.
    InputTypeError
        If ``H`` is none of the accepted types.

    Notes
    -----
    Assumption A2 of T §2.2.3: ``v(t) = H_v(q^-1) e(t)`` with ``e`` white of variance ``sigma^2`` and
    ``H_v``, ``H_v^-1`` stable.  Monic (``H_v = 1 + h_1 q^-1 + ...``) is the usual normalisation that makes
    ``sigma`` the noise level: any other ``h(0)`` scales ``sigma`` instead.

    Examples
    --------
    >>> H = check_noise_model(qtf([1, 0.5], [1, -0.7], 1))
    >>> check_noise_model(qtf([2, 1], [1, -0.7], 1))
    Traceback (most recent call last):
    ...
    ddmrc.exceptions.InputError: `H` is not monic: h(0) = b0/a0 = 2, ...
    """
    H = as_tf(H, Ts, name)
    if not is_proper(H):
        raise InputError(f"`{name}` is not proper (not causal): a noise model needs at least as many poles as zeros.")
    b, a = qcoeffs(H)
    h0 = b[0] / a[0]
    if abs(h0 - 1) > 1e-12:
        fix = (f"divide `{name}` by {h0:.6g} and multiply the noise level (e.g. noise_std) by {abs(h0):.6g}: "
               "v = H e is then unchanged") if h0 != 0 else (
               "remove its leading delay (b0 = 0), which does not change the spectrum of v")
        raise InputError(f"`{name}` is not monic: h(0) = b0/a0 = {h0:.6g}, where a noise model H_v = 1 + h_1 q^-1 + "
                         f"... has h(0) = 1 (T assumption A2; the white noise e carries the level). To fix it, {fix}.")
    if not is_stable((b, a)):
        raise InputError(f"`{name}` is not stable (poles {np.round(roots_q(a), 4).tolist()}): T assumption A2 needs "
                         "a stable noise model; move its poles inside the unit circle.")
    z = roots_q(b)
    if z.size and np.any(np.abs(z) >= 1.0):
        raise InputError(f"`{name}` has zeros on or outside the unit circle ({np.round(z, 4).tolist()}): T assumption "
                         "A2 needs a stable inverse H_v^-1. Replace each zero z outside by 1/conj(z) (the same "
                         "noise spectrum up to a gain).")
    return H

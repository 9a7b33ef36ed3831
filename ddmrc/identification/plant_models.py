"""Box-Jenkins and output-error models of a plant (T §2.3.2, §5.2.2).

:func:`box_jenkins` fits ``y = B/F q^-nk u + C/D e``, :func:`oe` the same without a noise model; both
start from ARX least squares and two instrumental-variable passes and finish with the engine of
:mod:`ddmrc.identification.engine`.  The comparison with sippy-unipi is in the package docstring.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from ..exceptions import InputError, InputTypeError
from ..plotting import mag_db, new_axes, thesis_context
from ..systems import polyval_q, qtf
from .engine import (
    check_length,
    check_order,
    check_signal,
    hannan_rissanen,
    is_stable_q,
    one_blas_thread,
    pem_fit,
    reflect_inside,
    shifts,
)

__all__ = ["BJResult", "box_jenkins", "oe"]




class _BJPart:
    """``w = B/F q^-nk u``: parameters ``[b_0 .. b_{nb-1}, f_1 .. f_nf]``."""

    def __init__(self, u, nb, nf, nk):
        self.u, self.nb, self.nf, self.nk = u, nb, nf, nk
        self.n = nb + nf

    def polys(self, th):
        b = np.concatenate([np.zeros(self.nk), th[: self.nb]])
        f = np.concatenate([[1.0], th[self.nb:]])
        return b, f

    def w(self, th):
        b, f = self.polys(th)
        if self.nf and not is_stable_q(f):
            return None
        return lfilter(b, f, self.u)

    def dfilt(self, th, w, C, D):
        """``(D/C) dw/dtheta``, rows per parameter."""
        _, f = self.polys(th)
        den = np.convolve(C, f)
        ub = lfilter(D, den, self.u)
        rows = [shifts(ub, range(self.nk, self.nk + self.nb))]
        if self.nf:
            wb = lfilter(D, den, w)
            rows.append(-shifts(wb, range(1, self.nf + 1)))
        return np.vstack(rows)



# ----------------------------------------------------------------------------------------------------------------
# Box-Jenkins


@dataclass
class BJResult:
    """A fitted Box-Jenkins model ``y = B/F u + C/D e`` (:func:`box_jenkins`).

    Attributes
    ----------
    b : ndarray
        Numerator of ``G`` in powers of q^-1, the ``nk`` leading zeros included
        (``qtf(b, f, Ts)`` is ``G``).
    f, c, d : ndarray
        Monic ``F``, ``C``, ``D`` (q^-1 coefficients, leading 1).
    nk : int
        Input delay.
    loss : float
        ``V_N = (1/N) sum eps(t)^2``, the mean squared prediction error (an estimate of ``var(e)``).
    converged : bool
        The solver stopped on a tolerance (not on ``max_nfev``) at a finite loss.
    nfev, njev : int
        Residual and Jacobian evaluations.
    message : str
        The solver's stopping message.
    cov : ndarray or None
        Asymptotic covariance of the free parameters ``[b, f_1.., c_1.., d_1..]``,
        ``sigma^2 (J^T J)^-1`` (Ljung (9.18)).
    free : ndarray of bool
        Which entries of ``[b, f_1.., c_1.., d_1..]`` were estimated (False: fixed).
    init : dict
        The initial polynomials (``b`` without the delay zeros, ``f``, ``c``, ``d``).
    time : float
        Seconds in the nonlinear least squares (initialisation excluded).

    Notes
    -----
    Not in T as a class: a Box-Jenkins fit (Ljung §7.4).  T §5.2.2 uses the Box-Jenkins structure
    for PEM (instead of the tailor-made noise model ``K(rho) H`` of (2.22)) and for the inverse of the
    controller ("Inv"); :func:`pem` and :func:`inverse_controller` share the engine behind this fit.
    """

    b: np.ndarray
    f: np.ndarray
    c: np.ndarray
    d: np.ndarray
    nk: int
    loss: float
    converged: bool
    nfev: int
    njev: int
    message: str
    cov: np.ndarray = None
    free: np.ndarray = None
    init: dict = field(default_factory=dict, repr=False)
    time: float = 0.0

    @property
    def params(self):
        """All parameters ``[b (nb values), f_1.., c_1.., d_1..]``."""
        return np.concatenate([self.b[self.nk:], self.f[1:], self.c[1:], self.d[1:]])

    def G(self, Ts=1.0):
        """The plant model ``B/F`` as a :class:`control.TransferFunction`.

        Parameters
        ----------
        Ts : float, optional
            Sampling time.

        Returns
        -------
        control.TransferFunction
            ``B(q^-1) / F(q^-1)``, the input delay included.
        """
        return qtf(self.b, self.f, Ts)

    def H(self, Ts=1.0):
        """The noise model ``C/D`` as a :class:`control.TransferFunction`.

        Parameters
        ----------
        Ts : float, optional
            Sampling time.

        Returns
        -------
        control.TransferFunction
            ``C(q^-1) / D(q^-1)``.
        """
        return qtf(self.c, self.d, Ts)

    def __repr__(self):
        def fmt(p):
            return np.array2string(np.asarray(p), precision=4, threshold=8)
        return (f"BJResult(b={fmt(self.b)}, f={fmt(self.f)}, c={fmt(self.c)}, d={fmt(self.d)}, "
                f"loss={self.loss:.4g}, converged={self.converged}, nfev={self.nfev})")

    def plot(self, ax=None, Ts=1.0, w=None):
        """Magnitude of the plant model ``B/F`` and of the noise model ``C/D``.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.
        Ts : float, optional
            Sampling time: the frequency axis is in rad/s (rad/sample for ``Ts = 1``).
        w : array_like, optional
            Frequencies in rad/sample; default 400 log-spaced points up to pi.

        Returns
        -------
        matplotlib.axes.Axes
            The axes.

        Notes
        -----
        Not in T as a figure: the Box-Jenkins fit of Ljung §7.4 that T §5.2.2 compares with.
        """
        w = np.logspace(-3, np.log10(np.pi), 400) if w is None else np.asarray(w, dtype=float)
        with thesis_context():
            ax = new_axes(ax)
            ax.semilogx(w / Ts, mag_db(polyval_q(self.b, w) / polyval_q(self.f, w)), color="k",
                        label=r"$\hat G = B/F$")
            ax.semilogx(w / Ts, mag_db(polyval_q(self.c, w) / polyval_q(self.d, w)), color="0.45",
                        label=r"$\hat H = C/D$")
            ax.set_xlabel("frequency [rad/s]" if Ts != 1.0 else "frequency [rad/sample]")
            ax.set_ylabel("magnitude [dB]")
            ax.legend()
        return ax


def _bj_init_plant(u, y, nb, nf, nk):
    """``B``, ``F`` from ARX least squares and two IV passes (instruments: simulated noise-free output)."""
    t0 = nk + nb + nf
    U = shifts(u, range(nk, nk + nb))
    if nf == 0:
        return np.linalg.lstsq(U[:, t0:].T, y[t0:], rcond=None)[0], np.ones(1)
    Phi = np.vstack([-shifts(y, range(1, nf + 1)), U])
    th = np.linalg.lstsq(Phi[:, t0:].T, y[t0:], rcond=None)[0]
    for _ in range(2):
        f = reflect_inside(np.concatenate([[1.0], th[:nf]]))
        x = lfilter(np.concatenate([np.zeros(nk), th[nf:]]), f, u)
        Z = np.vstack([-shifts(x, range(1, nf + 1)), U])[:, t0:]
        A = Z @ Phi[:, t0:].T
        if np.linalg.cond(A) > 1e12:
            break
        th = np.linalg.solve(A, Z @ y[t0:])
    f = reflect_inside(np.concatenate([[1.0], th[:nf]]))
    return th[nf:], f


def _poly_arg(x, n, name, monic):
    """Coefficients of a user-given polynomial for ``init``/``fixed`` (``monic``: leading 1 optional)."""
    a = np.atleast_1d(np.asarray(x, dtype=float)).ravel()
    if monic:
        if a.size == n + 1:
            if a[0] != 1:
                raise InputError(f"`{name}` must be monic (leading coefficient 1), got {a[0]!r}.")
            a = a[1:]
    if a.size != n:
        extra = f" (or {n + 1} with the leading 1)" if monic else ""
        raise InputError(f"`{name}` has {a.size} coefficients; {n}{extra} are needed.")
    return a


@one_blas_thread
def box_jenkins(u, y, nb, nf, nc, nd, nk=0, *, fixed=None, init=None, max_nfev=200, tol=1e-10):
    """Box-Jenkins prediction-error fit ``y = B/F q^-nk u + C/D e``.

    ``B = b_0 + b_1 q^-1 + ... + b_{nb-1} q^-(nb-1)`` (delayed by ``q^-nk``), ``F = 1 + f_1 q^-1 + ... +
    f_nf q^-nf``, ``C`` and ``D`` monic of orders ``nc`` and ``nd`` (MATLAB's ``bj`` orders).  The
    prediction error ``eps = (D/C)(y - B/F q^-nk u)`` from zero initial conditions is minimised in the
    least-squares sense with :func:`scipy.optimize.least_squares` (trust-region reflective, analytic
    Jacobian by filtering), keeping ``F``, ``C`` and ``D`` stable.

    Parameters
    ----------
    u, y : array_like
        Input and output, same length.
    nb : int
        Number of ``B`` coefficients (>= 1).
    nf, nc, nd : int
        Orders of ``F``, ``C``, ``D`` (>= 0).
    nk : int
        Input delay in samples (>= 0).
    fixed : dict, optional
        Coefficients held at given values: keys among ``"b"``, ``"f"``, ``"c"``, ``"d"``, each an
        array of the polynomial's free coefficients (``nb`` for ``b``; ``nf``, ``nc``, ``nd`` for the
        monic ones, the leading 1 optional) with ``nan`` where the coefficient is estimated.
    init : dict or BJResult, optional
        Initial polynomials (keys as for ``fixed``, missing ones initialised as by default).  Default:
        ``B``, ``F`` from an ARX fit refined by two instrumental-variable passes (instruments from the
        simulated noise-free output), ``C``, ``D`` by Hannan-Rissanen on the residual ``y - B/F u``.
    max_nfev : int
        Largest number of residual evaluations.
    tol : float
        ``ftol = xtol = gtol`` of the solver.

    Returns
    -------
    BJResult

    Raises
    ------
    InputError
        Signals of different lengths, non-finite or too short for the number of parameters; orders
        that are not non-negative integers (``nb >= 1``); ``fixed``/``init`` of the wrong size, or an
        unstable initial ``F``, ``C`` or ``D``.
    InputTypeError
        ``fixed`` or ``init`` not a dict.

    Notes
    -----
    Gradients (Ljung §10.2): ``d eps/d b_i = -D/(CF) u(t-nk-i)``, ``d eps/d f_i = D/(CF) w(t-i)``
    with ``w = B/F q^-nk u``, ``d eps/d c_i = -(1/C) eps(t-i)``, ``d eps/d d_i = (1/C)(y - w)(t-i)``.
    The controller estimators of T (2.22) and (5.10) are special cases (see :func:`pem`,
    :func:`inverse_controller`).

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u, e = rng.standard_normal(2000), 0.2 * rng.standard_normal(2000)
    >>> y = lfilter([0, 0.6, 0.3], [1, -1.3, 0.6], u) + lfilter([1, 0.5], [1, -0.85], e)
    >>> fit = box_jenkins(u, y, nb=2, nf=2, nc=1, nd=1, nk=1)
    >>> np.round(fit.f, 1), fit.converged
    (array([ 1. , -1.3,  0.6]), True)
    """
    u = check_signal(u, "u")
    y = check_signal(y, "y")
    if u.size != y.size:
        raise InputError(f"`u` has {u.size} samples and `y` {y.size}; give signals of the same length.")
    nb = check_order(nb, "nb", 1)
    nf, nc, nd, nk = (check_order(v, n) for v, n in ((nf, "nf"), (nc, "nc"), (nd, "nd"), (nk, "nk")))
    ntot = nb + nf + nc + nd
    check_length(u.size, ntot, "`u` and `y`")
    sizes = {"b": (nb, False), "f": (nf, True), "c": (nc, True), "d": (nd, True)}
    if isinstance(init, BJResult):
        init = {"b": init.b[init.nk:], "f": init.f, "c": init.c, "d": init.d}
    for arg, name in ((fixed, "fixed"), (init, "init")):
        if arg is not None and not isinstance(arg, dict):
            raise InputTypeError(f"`{name}` must be a dict with keys among 'b', 'f', 'c', 'd', got "
                                 f"{type(arg).__name__}.")
        if arg:
            bad = set(arg) - set(sizes)
            if bad:
                raise InputError(f"`{name}` has unknown keys {sorted(bad)}; use 'b', 'f', 'c', 'd'.")
    init = dict(init or {})
    fixed = dict(fixed or {})
    given = {k: _poly_arg(v, sizes[k][0], f"init['{k}']", sizes[k][1]) for k, v in init.items()}
    fix = {k: _poly_arg(v, sizes[k][0], f"fixed['{k}']", sizes[k][1]) for k, v in fixed.items()}
    # plant part
    if "b" in given and "f" in given:
        b0, f0 = given["b"], np.concatenate([[1.0], given["f"]])
    else:
        b0, f0 = _bj_init_plant(u, y, nb, nf, nk)
        b0 = given.get("b", b0)
        f0 = np.concatenate([[1.0], given["f"]]) if "f" in given else f0
    if "b" in fix:
        b0 = np.where(np.isnan(fix["b"]), b0, fix["b"])
    if "f" in fix:
        f0 = np.concatenate([[1.0], np.where(np.isnan(fix["f"]), f0[1:], fix["f"])])
    part = _BJPart(u, nb, nf, nk)
    w0 = part.w(np.concatenate([b0, f0[1:]]))
    if w0 is None:
        raise InputError(f"the initial F = {np.round(f0, 4).tolist()} is unstable; give a stable init['f'].")
    if "c" in given and "d" in given:
        C0, D0 = np.concatenate([[1.0], given["c"]]), np.concatenate([[1.0], given["d"]])
    else:
        C0, D0 = hannan_rissanen(y - w0, nc, nd)
        if "c" in given:
            C0 = np.concatenate([[1.0], given["c"]])
        if "d" in given:
            D0 = np.concatenate([[1.0], given["d"]])
    free = np.ones(ntot, bool)
    offs = {"b": 0, "f": nb, "c": nb + nf, "d": nb + nf + nc}
    if "c" in fix:
        C0 = np.concatenate([[1.0], np.where(np.isnan(fix["c"]), C0[1:], fix["c"])])
    if "d" in fix:
        D0 = np.concatenate([[1.0], np.where(np.isnan(fix["d"]), D0[1:], fix["d"])])
    for k, v in fix.items():
        free[offs[k]:offs[k] + sizes[k][0]] &= np.isnan(v)
    for p, name in ((f0, "F"), (C0, "C"), (D0, "D")):
        if not is_stable_q(p):
            raise InputError(f"the initial {name} = {np.round(p, 4).tolist()} is not stable; give a stable "
                             f"init['{name.lower()}'] (roots inside the unit circle).")
    if not free.any():
        raise InputError("`fixed` fixes every coefficient: nothing is left to estimate.")
    init_used = {"b": b0.copy(), "f": f0.copy(), "c": C0.copy(), "d": D0.copy()}
    fit = pem_fit(part, y, nc, nd, np.concatenate([b0, f0[1:]]), C0, D0, free=free, max_nfev=max_nfev, tol=tol)
    b, f = part.polys(fit.theta)
    return BJResult(b=b, f=f, c=fit.C, d=fit.D, nk=nk, loss=fit.loss, converged=fit.converged, nfev=fit.nfev,
                    njev=fit.njev, message=fit.message, cov=fit.cov, free=free, init=init_used, time=fit.time)


def oe(u, y, nb, nf, nk=0, *, fixed=None, init=None, max_nfev=200, tol=1e-10):
    """Output-error prediction-error fit ``y = B/F q^-nk u + e``: :func:`box_jenkins` with ``nc = nd = 0``.

    MATLAB's ``oe(data, [nb nf nk])``: the Box-Jenkins fit without a noise model (``C = D = 1``), so the
    prediction error is the simulation error ``y - B/F q^-nk u``.

    Parameters
    ----------
    u, y : array_like
        Input and output, same length.
    nb : int
        Number of ``B`` coefficients (>= 1).
    nf : int
        Order of ``F`` (>= 0).
    nk : int
        Input delay in samples (>= 0).
    fixed, init : dict or BJResult, optional
        As in :func:`box_jenkins`, with the keys ``"b"`` and ``"f"`` only.
    max_nfev : int
        Largest number of residual evaluations.
    tol : float
        ``ftol = xtol = gtol`` of the solver.

    Returns
    -------
    BJResult
        With ``c = d = [1]``.

    Raises
    ------
    InputError
        As :func:`box_jenkins`; also for ``"c"`` or ``"d"`` in ``fixed`` or ``init``.
    InputTypeError
        ``fixed`` or ``init`` not a dict.

    Notes
    -----
    The output-error structure of T §2.3.2 ("the PEM estimate with a fixed noise model, i.e. the output
    error structure with H = 1"), here for a plant model; T (2.23) is its controller counterpart.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(2000)
    >>> y = lfilter([0, 0.6, 0.3], [1, -1.3, 0.6], u) + 0.2 * rng.standard_normal(2000)
    >>> fit = oe(u, y, nb=2, nf=2, nk=1)
    >>> np.round(fit.f, 1), fit.c, fit.d
    (array([ 1. , -1.3,  0.6]), array([1.]), array([1.]))
    """
    if isinstance(init, BJResult):
        init = {"b": init.b[init.nk:], "f": init.f}
    for arg, name in ((fixed, "fixed"), (init, "init")):
        if isinstance(arg, dict) and set(arg) & {"c", "d"}:
            raise InputError(f"`{name}` has the keys {sorted(set(arg) & {'c', 'd'})}: an output-error model has no "
                             "noise model (C = D = 1); give 'b' and 'f' only, or use box_jenkins.")
    return box_jenkins(u, y, nb, nf, 0, 0, nk, fixed=fixed, init=init, max_nfev=max_nfev, tol=tol)


"""Iterative Feedback Tuning (IFT): the iterative peer of T's one-shot methods.

T (K. van Heusden, EPFL 2010) computes a controller from **one** experiment.  IFT (Hjalmarsson,
Gunnarsson and Gevers 1994), as presented in the IFT thesis "B" (A. Bindi, *Iterative Feedback
Tuning with Application to Robotics*, Lund 2003), instead minimises a time-domain criterion by a
gradient method whose gradient is estimated from closed-loop experiments on the plant, with no
model, at every iteration.  This module runs IFT on any plant of the ddmrc plant protocol
(``Ts``, ``reset(seed)``, ``step(u)``): linear plants (:class:`~ddmrc.plants.LinearPlant`) are
simulated a whole signal at a time, every other plant (nonlinear, PyBullet) one sample at a time.

The criterion (B (4), with the time weights of B §4.1) is

    J(rho) = s * sum_t [ w_y(t) (L_y ytilde_t)^2 + lam * w_u(t) (L_u u_t)^2 ],   ytilde = y - y^d,

with ``s = 1/N`` (``scale="mean"``, the default of ddmrc), ``1/(2N)`` (``"half-mean"``, B (4)),
``1`` (``"sum"``, B §2.1.1 and §3) or any positive number.  Each iteration (B (7))

    rho_{i+1} = rho_i - gamma_i R_i^{-1} est[dJ/drho(rho_i)]

uses

* the **normal experiment** with the reference ``r`` (gives ``ytilde`` and ``u``),
* the **gradient experiment** with the reference ``r - y^1`` (1-DOF, B §2.1; the signals are filtered
  by ``(1/C) dC/drho`` to give the estimates of ``dy/drho`` and ``du/drho``),
* for 2-DOF controllers ``u = C_r r - C_y y`` a third, normal experiment (B §2.1, ``y^3``),

and ``R_i`` is the identity (gradient), the Gauss-Newton approximation (8) built from the same
signals, or a BFGS estimate (B §4.2).  With ``hessian="unbiased"`` the gradient experiments are
repeated with an independent noise realisation and ``R_i`` is the symmetrised cross product of the
two estimates, which removes the noise bias of (8).

Controllers are linear in their parameters (a :class:`~ddmrc.structures.Structure`) or, more
generally, ratios of polynomials affine in ``rho`` (:class:`Rational`), which covers B's
parameterisations with free denominators (B §2.1.2) and continuous-time parameterisations mapped to
discrete time by the Tustin transform (:meth:`Rational.tustin`, affine in the coefficients).

Entry points: :func:`ift` (1-DOF), :func:`ift2` (2-DOF), :func:`hfs` (the Hamamoto-Fukuda-Sugie
feedback/feedforward scheme, B §4.3), the weights :func:`mask` and :func:`decreasing_mask`
(B §4.1), :func:`gradient_estimate` (one IFT gradient), :func:`criterion` and :func:`response`
(noise-free evaluation on a linear plant), and the known-plant optima :func:`known_plant_optimum`
(the same finite-horizon criterion) and :func:`model_reference_optimum` (T's ``J_mr`` (2.1)).

The number of plant experiments is what IFT costs, and every result reports it.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter

from .exceptions import InputError, InputTypeError
from .plants.linear import LinearPlant, LTIFilter
from .structures import Structure
from .systems import polyval_q, roots_q, as_tf, check_model, is_stabilizing, polyadd, polymul, qcoeffs, qtf

__all__ = ["ift", "ift2", "hfs", "IFTResult", "IFTIteration", "HFSResult", "Rational", "RationalMap", "mask",
           "decreasing_mask", "gradient_estimate", "criterion", "response", "known_plant_optimum",
           "model_reference_optimum"]

_DIRECTIONS = ("gauss-newton", "gradient", "bfgs")
# closed-loop poles and zeros of C within this distance of the unit circle count as on it: such a pole is
# marginal in practice, and root finders on differently formed polynomials disagree about its side at the 1e-9 level
_MARGIN = 1e-8


# ------------------------------------------------------------------------------------------------
# controller parameterisations
# ------------------------------------------------------------------------------------------------
def _trim_back(p):
    p = np.asarray(p, dtype=float)
    nz = np.flatnonzero(p)
    return p[: nz[-1] + 1].copy() if nz.size else np.zeros(1)


def _pad_rows(rows, L):
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    if rows.shape[1] < L:
        rows = np.pad(rows, ((0, 0), (0, L - rows.shape[1])))
    return rows


class _Param:
    """Common methods of the controller parameterisations."""

    num_delay = 0

    def controller(self, rho, Ts=None):
        """``C(rho)`` as a :class:`control.TransferFunction`."""
        b, a = self.coeffs(rho)
        return qtf(_trim_back(b), _trim_back(a), self.Ts if Ts is None else Ts)

    def freqresp(self, rho, w):
        """``C(e^{jw}, rho)`` at ``w`` (rad/sample)."""
        b, a = self.coeffs(rho)
        return polyval_q(b, w) / polyval_q(a, w)

    def _check_rho(self, rho):
        rho = np.asarray(rho, dtype=float).ravel()
        if rho.size != self.n_params:
            raise InputError(f"`rho` has {rho.size} entries; the controller has {self.n_params} parameters.")
        return rho


class Rational(_Param):
    """Controller ``C(q^-1, rho) = (n_0 + sum_j rho_j n_j) / (d_0 + sum_j rho_j d_j)``.

    Numerator and denominator are affine in ``rho`` (coefficients in powers of q^-1).  A
    :class:`~ddmrc.structures.Structure` (``C = beta^T rho``) is the special case of a fixed
    denominator; :meth:`from_structure` converts one and can place its parameters inside a longer
    vector, so that the two controllers of a 2-DOF loop share one ``rho``.

    Parameters
    ----------
    num : array_like, shape (n_params, Ln)
        Numerator rows ``n_j``.
    den : array_like, shape (n_params, Ld), optional
        Denominator rows ``d_j`` (default: the denominator does not depend on ``rho``).
    num0 : array_like, optional
        Fixed part of the numerator (default 0).
    den0 : array_like, optional
        Fixed part of the denominator (default 1).
    Ts : float
        Sampling time of the controllers returned by :meth:`controller`.
    name : str
        Short description.

    Notes
    -----
    Not in T, whose controllers are linear in ``rho`` (2.7); B §2.1.2 tunes free denominators, which
    IFT handles through ``dC/drho`` (B (6)).

    Examples
    --------
    B §2.1.1: ``C_r = rho_1 / (q + 0.8469)`` over ``rho = (rho_1, rho_2, rho_3)``:

    >>> Cr = Rational([[0, 1], [0, 0], [0, 0]], den0=[1, 0.8469], Ts=0.1)
    >>> Cr.coeffs([1.6535, 2.6854, -1.0319])
    (array([0.    , 1.6535]), array([1.    , 0.8469]))
    """

    def __init__(self, num, den=None, num0=None, den0=None, Ts=1.0, name="rational"):
        num = np.atleast_2d(np.asarray(num, dtype=float))
        if num.ndim != 2 or num.shape[0] == 0 or not np.all(np.isfinite(num)):
            raise InputError("`num` must be a finite 2-D array with one numerator row per parameter.")
        n = num.shape[0]
        num0 = np.zeros(1) if num0 is None else np.atleast_1d(np.asarray(num0, dtype=float))
        den0 = np.ones(1) if den0 is None else np.atleast_1d(np.asarray(den0, dtype=float))
        den = np.zeros((n, 1)) if den is None else np.atleast_2d(np.asarray(den, dtype=float))
        if den.shape[0] != n:
            raise InputError(f"`den` has {den.shape[0]} rows but `num` has {n}: give one row per parameter.")
        for a, nm in ((num0, "num0"), (den0, "den0"), (den, "den")):
            if not np.all(np.isfinite(a)):
                raise InputError(f"`{nm}` contains NaN or inf.")
        Ln = max(num.shape[1], num0.size)
        Ld = max(den.shape[1], den0.size)
        self.num = _pad_rows(num, Ln)
        self.num0 = np.pad(num0, (0, Ln - num0.size))
        self.den = _pad_rows(den, Ld)
        self.den0 = np.pad(den0, (0, Ld - den0.size))
        self.Ts = float(Ts)
        self.name = name
        # structural delay of the numerator: leading coefficients that are zero for every rho
        allnum = np.vstack([self.num0, self.num])
        nzc = np.flatnonzero(np.any(allnum != 0, axis=0))
        self.num_delay = int(nzc[0]) if nzc.size else 0
        alld = np.vstack([self.den0, self.den])
        if not np.any(alld[:, 0] != 0):
            raise InputError("the denominator has a zero leading coefficient for every rho: the controller "
                             "is not causal; give a denominator with a nonzero q^0 term.")

    @property
    def n_params(self):
        """Number of parameters."""
        return self.num.shape[0]

    def __repr__(self):
        return f"<Rational {self.name}: {self.n_params} parameters>"

    @classmethod
    def from_structure(cls, structure, indices=None, n_params=None):
        """A :class:`~ddmrc.structures.Structure` as a :class:`Rational`.

        Parameters
        ----------
        structure : Structure
            A linearly parameterised structure.
        indices : sequence of int, optional
            Positions of the structure's parameters in the full vector (default ``0..n-1``).
        n_params : int, optional
            Length of the full vector (default ``max(indices) + 1``); the other rows are zero.

        Returns
        -------
        Rational
            The same controller, with the structure's integrators in the fixed denominator.
        """
        if not isinstance(structure, Structure):
            raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
        nums = structure.nums
        den = structure.full_den()
        idx = np.arange(structure.n_params) if indices is None else np.asarray(indices, dtype=int)
        if idx.size != structure.n_params:
            raise InputError(f"`indices` has {idx.size} entries; the structure has {structure.n_params} parameters.")
        n = int(idx.max()) + 1 if n_params is None else int(n_params)
        if n <= idx.max():
            raise InputError(f"`n_params` = {n} is too small for the indices {idx.tolist()}.")
        full = np.zeros((n, nums.shape[1]))
        full[idx] = nums
        return cls(full, None, None, den, structure.Ts, name=structure.name)

    @classmethod
    def tustin(cls, num, den=None, num0=None, den0=None, Ts=1.0, name="Tustin"):
        """Continuous-time affine parameterisation mapped to discrete time by the Tustin transform.

        The coefficients are given in **descending powers of s** (as ``control.tf``):
        ``C(s, rho) = (n_0(s) + sum_j rho_j n_j(s)) / (d_0(s) + sum_j rho_j d_j(s))``.  With
        ``s = (2/Ts)(1 - q^-1)/(1 + q^-1)`` and both polynomials multiplied by ``(1 + q^-1)^n``
        (``n`` the largest degree), the q^-1 coefficients are a linear map of the s coefficients,
        so the discrete controller is again affine in the *same* parameters: a Gauss-Newton
        iteration on it takes the steps it would take on the continuous parameters (GN directions are
        invariant under linear reparameterisation), up to the discretisation error.

        Parameters
        ----------
        num : array_like, shape (n_params, Ln)
            Numerator rows ``n_j(s)``, descending powers of ``s``.
        den : array_like, shape (n_params, Ld), optional
            Denominator rows ``d_j(s)`` (default: no dependence on ``rho``).
        num0, den0 : array_like, optional
            Fixed parts (default 0 and 1).
        Ts : float
            Sampling time.
        name : str
            Short description.

        Returns
        -------
        Rational
            The discrete-time parameterisation.

        Examples
        --------
        The PID of B §4.1.1 and B §5.5, ``(rho_1 s^2 + rho_2 s + rho_3) / (tau s^2 + s)``:

        >>> C = Rational.tustin(np.eye(3), den0=[0.01, 1, 0], Ts=0.01)
        >>> np.round(C.coeffs([1.0, 0.0, 0.0])[0], 3)
        array([ 40000., -80000.,  40000.])
        """
        num = np.atleast_2d(np.asarray(num, dtype=float))
        n_p = num.shape[0]
        den = np.zeros((n_p, 1)) if den is None else np.atleast_2d(np.asarray(den, dtype=float))
        num0 = np.zeros(1) if num0 is None else np.atleast_1d(np.asarray(num0, dtype=float))
        den0 = np.ones(1) if den0 is None else np.atleast_1d(np.asarray(den0, dtype=float))
        deg = max(num.shape[1], den.shape[1], num0.size, den0.size) - 1
        if not np.isfinite(Ts) or Ts <= 0:
            raise InputError(f"`Ts` must be a positive sampling time, got {Ts!r}.")
        c = 2.0 / Ts
        # column k (power s^k) -> q^-1 coefficients of c^k (1 - q^-1)^k (1 + q^-1)^(deg - k)
        T = np.zeros((deg + 1, deg + 1))
        for k in range(deg + 1):
            T[:, k] = c ** k * polymul(*([[1.0, -1.0]] * k), *([[1.0, 1.0]] * (deg - k)))

        def conv(rows):
            rows = np.atleast_2d(rows)
            asc = np.pad(rows, ((0, 0), (deg + 1 - rows.shape[1], 0)))[:, ::-1]   # ascending powers of s
            return asc @ T.T
        return cls(conv(num), conv(den), conv(num0)[0], conv(den0)[0], Ts, name=name)

    def coeffs(self, rho):
        """``(num, den)`` q^-1 coefficients at ``rho``.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        num, den : ndarray
            The coefficients.
        """
        rho = self._check_rho(rho)
        return self.num0 + rho @ self.num, self.den0 + rho @ self.den

    def dnum(self, rho):
        """``d num / d rho_j`` (rows; constant for an affine parameterisation).

        Parameters
        ----------
        rho : array_like
            Parameters (not used: the derivative is constant).

        Returns
        -------
        ndarray, shape (n_params, Ln)
            The rows ``n_j``.
        """
        return self.num

    def dden(self, rho):
        """``d den / d rho_j`` (rows).

        Parameters
        ----------
        rho : array_like
            Parameters (not used: the derivative is constant).

        Returns
        -------
        ndarray, shape (n_params, Ld)
            The rows ``d_j``.
        """
        return self.den


class RationalMap(_Param):
    """Controller ``C(q^-1, rho) = num(rho) / den(rho)`` with any smooth ``num`` and ``den``.

    For parameterisations that are not affine, such as B's PD ``k_p (1 + T_d s)/(1 + T_d s / N)`` in
    ``rho = (k_p, T_d)`` (B §2.3).  The derivatives come from ``jac`` or, by default, central
    differences.

    Parameters
    ----------
    fun : callable
        ``fun(rho) -> (num, den)``, q^-1 coefficients (fixed lengths).
    n_params : int
        Number of parameters.
    jac : callable, optional
        ``jac(rho) -> (dnum, dden)``, arrays of shape (n_params, len(num)) and (n_params, len(den)).
    Ts : float
        Sampling time.
    num_delay : int
        Leading coefficients of ``num`` that are zero for every ``rho`` (a delay of ``C``).
    name : str
        Short description.
    h : float
        Step of the central differences (used without ``jac``).

    Notes
    -----
    Not in T (see :class:`Rational`): B §2.3.

    Examples
    --------
    >>> C = RationalMap(lambda p: ([p[0], p[0] * p[1]], [1.0]), 2)
    >>> C.dnum([2.0, 3.0]).round(6)
    array([[1., 3.],
           [0., 2.]])
    """

    def __init__(self, fun, n_params, jac=None, Ts=1.0, num_delay=0, name="rational map", h=1e-6):
        if not callable(fun):
            raise InputTypeError("`fun` must be a callable rho -> (num, den).")
        if int(n_params) != n_params or n_params < 1:
            raise InputError(f"`n_params` must be a positive integer, got {n_params!r}.")
        self.fun, self.jac = fun, jac
        self._n = int(n_params)
        self.Ts = float(Ts)
        self.num_delay = int(num_delay)
        self.name = name
        self.h = float(h)

    @property
    def n_params(self):
        """Number of parameters."""
        return self._n

    def __repr__(self):
        return f"<RationalMap {self.name}: {self.n_params} parameters>"

    def coeffs(self, rho):
        """``(num, den)`` q^-1 coefficients at ``rho``.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        num, den : ndarray
            ``fun(rho)``.
        """
        b, a = self.fun(self._check_rho(rho))
        return np.atleast_1d(np.asarray(b, dtype=float)), np.atleast_1d(np.asarray(a, dtype=float))

    def _jac(self, rho):
        rho = self._check_rho(rho)
        if self.jac is not None:
            dn, dd = self.jac(rho)
            return np.atleast_2d(np.asarray(dn, dtype=float)), np.atleast_2d(np.asarray(dd, dtype=float))
        b, a = self.coeffs(rho)
        dn, dd = np.zeros((self._n, b.size)), np.zeros((self._n, a.size))
        for j in range(self._n):
            hj = self.h * max(1.0, abs(rho[j]))
            e = np.zeros(self._n)
            e[j] = hj
            bp, ap = self.coeffs(rho + e)
            bm, am = self.coeffs(rho - e)
            dn[j], dd[j] = (bp - bm) / (2 * hj), (ap - am) / (2 * hj)
        return dn, dd

    def dnum(self, rho):
        """``d num / d rho_j`` (rows).

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray, shape (n_params, len(num))
            From ``jac`` or central differences.
        """
        return self._jac(rho)[0]

    def dden(self, rho):
        """``d den / d rho_j`` (rows).

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray, shape (n_params, len(den))
            From ``jac`` or central differences.
        """
        return self._jac(rho)[1]


def _as_rational(C, name):
    if isinstance(C, _Param):
        return C
    if isinstance(C, Structure):
        return Rational.from_structure(C)
    raise InputTypeError(f"`{name}` must be a ddmrc.structures.Structure (e.g. structures.pid(Ts)) or a "
                         f"ddmrc.iterative.Rational / RationalMap, got {type(C).__name__}.")


# ------------------------------------------------------------------------------------------------
# filtering with exact handling of delays (1/C of a strictly proper C is an advance)
# ------------------------------------------------------------------------------------------------
def _lead_zeros(p):
    nz = np.flatnonzero(np.asarray(p) != 0)
    return int(nz[0]) if nz.size else len(p)


def _filt(b, dens, x):
    """``b / prod(dens)`` applied to ``x`` from rest; a net advance shifts the result left (zeros at the end)."""
    b = _trim_back(b)
    db = _lead_zeros(b)
    if db >= b.size:
        return np.zeros_like(x)
    y = lfilter(b[db:], [1.0], x)
    shift = db
    for a in dens:
        a = _trim_back(a)
        da = _lead_zeros(a)
        y = lfilter([1.0], a[da:], y)
        shift -= da
    if shift > 0:
        y = np.concatenate([np.zeros(shift), y[:-shift]])
    elif shift < 0:
        y = np.concatenate([y[-shift:], np.zeros(-shift)])
    return y


def _deriv(C, rho, x):
    """``dC/drho_j x`` for every j, shape (n, len(x))."""
    b, a = C.coeffs(rho)
    dn, dd = C.dnum(rho), C.dden(rho)
    out = np.zeros((C.n_params, x.size))
    for j in range(C.n_params):
        if np.any(dn[j]):
            out[j] += _filt(dn[j], [a], x)
        if np.any(dd[j]):
            out[j] -= _filt(polymul(b, dd[j]), [a, a], x)
    return out


def _rel_deriv(C, rho, x):
    """``(1/C) dC/drho_j x = (n_j/N - d_j/D) x`` for every j (B §2.1, 1-DOF)."""
    b, a = C.coeffs(rho)
    dn, dd = C.dnum(rho), C.dden(rho)
    out = np.zeros((C.n_params, x.size))
    for j in range(C.n_params):
        if np.any(dn[j]):
            out[j] += _filt(dn[j], [b], x)
        if np.any(dd[j]):
            out[j] -= _filt(dd[j], [a], x)
    return out


def _same_den(Cr, Cy):
    if Cr is Cy:
        return True
    return (isinstance(Cr, Rational) and isinstance(Cy, Rational) and np.array_equal(Cr.den0, Cy.den0)
            and np.array_equal(Cr.den, Cy.den))


def _cross_deriv(Cr, Cy, rho, x):
    """``(1/C_r) dC_y/drho_j x`` for every j (B §2.1, 2-DOF)."""
    br, ar = Cr.coeffs(rho)
    by, ay = Cy.coeffs(rho)
    dn, dd = Cy.dnum(rho), Cy.dden(rho)
    out = np.zeros((Cr.n_params, x.size))
    if _same_den(Cr, Cy):              # (1/C_r) dC_y = n_yj/N_r - N_y d_j/(N_r D)
        for j in range(Cr.n_params):
            if np.any(dn[j]):
                out[j] += _filt(dn[j], [br], x)
            if np.any(dd[j]):
                out[j] -= _filt(polymul(by, dd[j]), [br, ay], x)
        return out
    z = _filt(ar, [br], x)             # (D_r/N_r) x, then dC_y = (n_yj D_y - N_y d_yj)/D_y^2
    for j in range(Cr.n_params):
        if np.any(dn[j]):
            out[j] += _filt(dn[j], [ay], z)
        if np.any(dd[j]):
            out[j] -= _filt(polymul(by, dd[j]), [ay, ay], z)
    return out


def _max_root(p):
    p = _trim_back(p)
    p = p[_lead_zeros(p):]
    r = roots_q(p) if p.size > 1 else np.zeros(0)
    return float(np.max(np.abs(r))) if r.size else 0.0


def _admissible(C_inv, Cs, rho):
    """None if the gradient filters at ``rho`` are stable, else the reason (B §2.2, C2).

    ``C_inv`` is the controller inverted by the gradient filters (``C`` for 1-DOF, ``C_r`` for
    2-DOF): its numerator must be minimum phase, with its zeros at least ``_MARGIN`` inside the unit
    circle.  Every denominator must have its roots inside the
    unit circle or at 1 (integrators).
    """
    if C_inv is not None:
        b, _ = C_inv.coeffs(rho)
        lead = b[C_inv.num_delay] if b.size > C_inv.num_delay else 0.0
        if lead == 0 or _max_root(b) >= 1 - _MARGIN:
            return ("the controller has zeros on or outside the unit circle, so the gradient filter 1/C is "
                    "unstable (B §2.2, condition C2)")
    for C in Cs:
        _, a = C.coeffs(rho)
        if a[0] == 0:
            return "the controller denominator has a zero q^0 coefficient (not causal)"
        r = roots_q(_trim_back(a))
        if r.size and np.any((np.abs(r) > 1 + 1e-9) | ((np.abs(r) > 1 - 1e-9) & (np.abs(r - 1) > 1e-6))):
            return "the controller has poles outside the unit circle (B §2.2, condition C2)"
    return None


# ------------------------------------------------------------------------------------------------
# experiments on a plant: u = w - C_y (y + d) ... measured y includes the output disturbance d
# ------------------------------------------------------------------------------------------------
def _check_plant(plant):
    if isinstance(plant, LinearPlant):
        return
    for attr in ("Ts", "reset", "step"):
        if not hasattr(plant, attr):
            raise InputTypeError(f"`plant` must follow the plant protocol (attributes Ts, reset(seed), step(u)); "
                                 f"{type(plant).__name__} has no `{attr}`.")


def _seedseq(seed):
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, np.random.Generator):
        return np.random.SeedSequence(int(seed.integers(2 ** 63)))
    return np.random.SeedSequence(seed)


class _Runner:
    """Runs closed-loop experiments ``u = w - C_y y_m``, ``y_m = plant(u) + d`` and counts them."""

    def __init__(self, plant, seed, y_limit):
        _check_plant(plant)
        self.plant = plant
        self.linear = isinstance(plant, LinearPlant)
        self.g = qcoeffs(plant.G) if self.linear else None
        self.ss = _seedseq(seed)
        self.count = 0
        self.y_limit = y_limit

    def run(self, w, cy, d=None, nominal=False):
        """Output and input, or None if the loop is unstable (linear plant) or diverged."""
        if not nominal:
            self.count += 1
            child = self.ss.spawn(1)[0]
        n = w.size
        by, ay = cy
        if self.linear:
            bg, ag = self.g
            c = polyadd(polymul(ag, ay), polymul(bg, by))
            c = _trim_back(c)
            if c[0] == 0:
                raise InputError("the loop is not well posed (1 + C_y G has a zero q^0 coefficient).")
            r = roots_q(c)
            if r.size and np.max(np.abs(r)) >= 1 - _MARGIN:
                return None
            quiet = nominal or self.plant.noise_std == 0
            e = np.zeros(n) if quiet else self.plant.noise(n, np.random.default_rng(child))
            if d is not None:
                e = e + d
            S_num = polymul(ag, ay)
            y = lfilter(polymul(bg, ay), c, w) + lfilter(S_num, c, e)
            u = lfilter(S_num, c, w) - lfilter(polymul(ag, by), c, e)
            return y, u
        if nominal:
            raise InputError("a noise-free evaluation needs a linear plant (ddmrc.plants.LinearPlant).")
        f = LTIFilter(by, ay)
        y = np.empty(n)
        u = np.empty(n)
        dd = np.zeros(n) if d is None else d
        lim = self.y_limit
        try:
            with np.errstate(all="raise"):
                ym = float(self.plant.reset(child))
                for t in range(n):
                    y[t] = ym + dd[t]
                    if not np.isfinite(y[t]) or abs(y[t]) > lim:
                        return None
                    u[t] = w[t] - f.step(y[t])
                    if t + 1 < n:
                        ym = float(self.plant.step(u[t]))
        except (OverflowError, FloatingPointError, ValueError):
            return None
        return y, u


# ------------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------------
@dataclass
class IFTIteration:
    """One iterate of an IFT run.

    Attributes
    ----------
    iteration : int
        ``i`` (0: the initial controller).
    rho : ndarray
        ``rho_i``.
    J : float
        The criterion measured in the normal experiment of ``rho_i`` (noise included; with the
        weights of iteration ``i``).
    J_nominal : float
        The same criterion without noise (linear plants; NaN otherwise).
    grad_norm : float
        Norm of the gradient estimate at ``rho_i`` (NaN for the last iterate, whose gradient is not
        estimated).
    experiments : int
        Plant experiments spent to obtain ``rho_i`` (0 for ``rho_0``; the normal experiment of
        ``rho_i`` itself, which measures ``J``, is counted with the next iteration).
    step : float
        Step ``gamma`` that produced ``rho_i`` (after halvings; NaN for ``rho_0``).
    halvings : int
        Step halvings needed to reach an admissible, stabilising ``rho_i``.
    aborted : int
        Of those, the candidates whose normal experiment was run and found unstable or diverging (they
        are counted in ``experiments``); the others had unstable gradient filters and were rejected
        before any experiment.

    Notes
    -----
    Not in T: B (7) is the update from ``rho_i`` to ``rho_{i+1}``.
    """

    iteration: int
    rho: np.ndarray
    J: float
    J_nominal: float
    grad_norm: float
    experiments: int
    step: float
    halvings: int
    aborted: int = 0


@dataclass
class IFTResult:
    """Result of an IFT run (:func:`ift`, :func:`ift2`, the phases of :func:`hfs`).

    Attributes
    ----------
    rho : ndarray
        Final parameters.
    controller : control.TransferFunction or tuple
        ``C(rho)`` (1-DOF) or ``(C_r(rho), C_y(rho))`` (2-DOF).
    history : list of IFTIteration
        One entry per iterate, ``rho_0`` first.
    experiments : int
        Plant experiments run in all (including aborted ones and the normal experiment of the last
        iterate).
    status : str
        ``"completed"``, ``"converged (tol)"`` or ``"stalled: ..."`` (no admissible step).
    method : str
        Which scheme produced the result.
    settings : dict
        The arguments of the run.

    Notes
    -----
    Not in T.  ``experiments`` is the cost to compare with T's methods, which use one experiment.
    """

    rho: np.ndarray
    controller: object
    history: list
    experiments: int
    status: str
    method: str = "IFT"
    settings: dict = field(default_factory=dict, repr=False)

    @property
    def J(self):
        """Measured criterion per iterate."""
        return np.array([h.J for h in self.history])

    @property
    def J_nominal(self):
        """Noise-free criterion per iterate (NaN where unknown)."""
        return np.array([h.J_nominal for h in self.history])

    @property
    def rhos(self):
        """Parameters per iterate, shape (iterations + 1, n_params)."""
        return np.array([h.rho for h in self.history])

    @property
    def experiments_per_iterate(self):
        """Experiments spent to obtain each iterate."""
        return np.array([h.experiments for h in self.history])

    @property
    def halvings(self):
        """Total number of step halvings."""
        return int(sum(h.halvings for h in self.history))

    @property
    def aborted(self):
        """Experiments run with a rejected (unstable or diverging) candidate."""
        return int(sum(h.aborted for h in self.history))

    def __repr__(self):
        rho = np.array2string(np.asarray(self.rho), precision=4, threshold=8)
        return (f"IFTResult({self.method}: {len(self.history) - 1} iterations, {self.experiments} experiments, "
                f"J {self.history[0].J:.4g} -> {self.history[-1].J:.4g}, rho={rho}, status={self.status!r})")

    def plot(self, ax=None, x="iteration", nominal=True, label=None, **kw):
        """Plot ``J`` against the iteration (``x="iteration"``) or the experiments (``x="experiments"``).

        The measured ``J`` is drawn; with ``nominal`` and a linear plant, the noise-free ``J`` too (dashed).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.
        x : {"iteration", "experiments"}
            The horizontal axis.
        nominal : bool
            Also draw the noise-free ``J`` when it is known and differs.
        label : str, optional
            Legend label of the measured ``J``.
        **kw
            Passed to :meth:`matplotlib.axes.Axes.semilogy`.

        Returns
        -------
        matplotlib.axes.Axes
            The axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.2))
        if x not in ("iteration", "experiments"):
            raise InputError(f"`x` must be 'iteration' or 'experiments', got {x!r}.")
        xs = (np.arange(len(self.history)) if x == "iteration" else self.experiments_per_iterate)
        style = "o-" if len(xs) <= 60 else "-"
        line, = ax.semilogy(xs, self.J, style, ms=2.5, label=label or "measured $J$", **kw)
        Jn = self.J_nominal
        if nominal and np.all(np.isfinite(Jn)) and not np.allclose(Jn, self.J):
            ax.semilogy(xs, Jn, "--", color=line.get_color(), lw=1, label="noise-free $J$")
        ax.set_xlabel("IFT iteration" if x == "iteration" else "plant experiments")
        ax.set_ylabel("$J$")
        ax.legend(frameon=False)
        return ax

    def plot_parameters(self, ax=None, names=None):
        """Plot each parameter against the iteration (B Fig. 2.18-2.24, 5.20).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.
        names : sequence of str, optional
            Legend labels of the parameters (default ``rho_1, rho_2, ...``).

        Returns
        -------
        matplotlib.axes.Axes
            The axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.2))
        R = self.rhos
        for j in range(R.shape[1]):
            ax.plot(R[:, j], label=(names[j] if names else rf"$\rho_{{{j + 1}}}$"))
        ax.set_xlabel("IFT iteration")
        ax.set_ylabel("parameter")
        ax.legend(frameon=False, ncol=min(4, R.shape[1]), fontsize=8)
        return ax


@dataclass
class HFSResult:
    """Result of :func:`hfs`: the feedback phase, then the feedforward phase (B §4.3).

    Attributes
    ----------
    feedback : IFTResult
        Tuning of ``K`` on ``J_fb`` (Experiments A and B).
    feedforward : IFTResult
        Tuning of ``F`` on ``J_ff`` with ``K`` fixed (Experiments C and D).
    K, F : control.TransferFunction
        Final controllers.
    experiments : int
        Plant experiments run in both phases.

    Notes
    -----
    Not in T: B §4.3.
    """

    feedback: IFTResult
    feedforward: IFTResult
    K: object
    F: object
    experiments: int

    def plot(self, axes=None):
        """``J_fb`` and ``J_ff`` against the iteration (B Fig. 4.20, 4.23).

        Parameters
        ----------
        axes : sequence of two matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.

        Returns
        -------
        sequence of matplotlib.axes.Axes
            The two axes.
        """
        import matplotlib.pyplot as plt

        if axes is None:
            _, axes = plt.subplots(1, 2, figsize=(7, 2.8))
        self.feedback.plot(axes[0], label="$J_{fb}$")
        self.feedforward.plot(axes[1], label="$J_{ff}$")
        axes[0].set_ylabel("$J_{fb}$")
        axes[1].set_ylabel("$J_{ff}$")
        return axes


# ------------------------------------------------------------------------------------------------
# input checks
# ------------------------------------------------------------------------------------------------
def _signal(x, name, n=None):
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise InputError(f"`{name}` must be a 1-D signal with at least 2 samples.")
    if not np.all(np.isfinite(x)):
        raise InputError(f"`{name}` contains NaN or inf.")
    if n is not None and x.size != n:
        raise InputError(f"`{name}` has {x.size} samples but `r` has {n}: give one value per sample of `r`.")
    return x


def _desired(r, M, yd, Ts):
    if (M is None) == (yd is None):
        raise InputError("give the desired output either as a reference model `M` (y^d = M r, B (3)) or as a "
                         "signal `yd`, not both and not neither.")
    if yd is not None:
        return _signal(yd, "yd", r.size)
    b, a = check_model(M, Ts, "M")
    return lfilter(b, a, r)


def _scale(scale, N):
    if isinstance(scale, str):
        table = {"mean": 1.0 / N, "half-mean": 0.5 / N, "sum": 1.0}
        if scale not in table:
            raise InputError(f"`scale` must be 'mean' (1/N), 'half-mean' (1/(2N), B (4)), 'sum' or a positive number, "
                             f"got {scale!r}.")
        return table[scale]
    if isinstance(scale, bool) or not np.isfinite(scale) or scale <= 0:
        raise InputError(f"`scale` must be 'mean', 'half-mean', 'sum' or a positive number, got {scale!r}.")
    return float(scale)


def _weights(weights, N, name):
    if weights is None:
        return lambda i: None
    if callable(weights):
        def get(i):
            return _weight_array(weights(i), N, name)
        return get
    w = _weight_array(weights, N, name)
    return lambda i: w


def _weight_array(w, N, name):
    if w is None:
        return None
    w = np.asarray(w, dtype=float)
    if w.shape != (N,):
        raise InputError(f"`{name}` must have one weight per sample ({N}), got shape {w.shape}.")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InputError(f"`{name}` must be finite and non-negative (B §4.1).")
    return w


def _steps(step, iterations):
    if callable(step):
        return step
    if np.ndim(step) == 0:
        if isinstance(step, bool) or not np.isfinite(step) or step <= 0:
            raise InputError(f"`step` must be a positive number, a sequence or a callable i -> gamma_i, got {step!r}.")
        return lambda i: float(step)
    s = np.asarray(step, dtype=float).ravel()
    if s.size < iterations or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise InputError(f"`step` as a sequence needs {iterations} positive values (one per iteration), got {s.size}.")
    return lambda i: float(s[i])


def _filter_tf(L, Ts, name):
    if L is None:
        return None
    return qcoeffs(as_tf(L, Ts, name))


def _common_checks(iterations, direction, lam, hessian, max_halvings):
    if isinstance(iterations, bool) or int(iterations) != iterations or iterations < 0:
        raise InputError(f"`iterations` must be a non-negative integer, got {iterations!r}.")
    if direction not in _DIRECTIONS:
        raise InputError(f"`direction` must be one of {_DIRECTIONS}, got {direction!r}.")
    if not np.isfinite(lam) or lam < 0:
        raise InputError(f"`lam` must be a non-negative weight of the control effort, got {lam!r}.")
    if hessian not in ("biased", "unbiased"):
        raise InputError(f"`hessian` must be 'biased' (B (8), one gradient experiment) or 'unbiased' (two "
                         f"independent gradient experiments), got {hessian!r}.")
    if int(max_halvings) != max_halvings or max_halvings < 0:
        raise InputError(f"`max_halvings` must be a non-negative integer, got {max_halvings!r}.")


def _rho(rho0, n, name="rho0"):
    rho = np.asarray(rho0, dtype=float).ravel()
    if rho.size != n:
        raise InputError(f"`{name}` has {rho.size} entries; the controller has {n} parameters.")
    if not np.all(np.isfinite(rho)):
        raise InputError(f"`{name}` contains NaN or inf.")
    return rho


# ------------------------------------------------------------------------------------------------
# the descent loop shared by every scheme
# ------------------------------------------------------------------------------------------------
class _Problem:
    """Plugs a scheme (1-DOF, 2-DOF, HFS phases) into :func:`_descent`.

    ``normal(rho, i)`` runs the normal experiment(s) and returns a state dict with ``e`` (the error
    entering J, ``ytilde`` or ``y``) and ``u`` on the horizon, or None if the loop is unstable;
    ``gradient(rho, state)`` runs the gradient experiment(s) and returns ``(psi, phi)`` (estimates
    of ``de/drho`` and ``du/drho``, shape (n, N)); ``nominal(rho)`` the noise-free ``(e, u)``;
    ``admissible(rho)`` None or a reason.
    """


def _crit(e, u, psi, phi, s, lam, wy, wu, Ly, Lu):
    """J, gradient and the Gauss-Newton matrix (B (4), (6), (8), §4.1) from the signals."""
    if Ly is not None:
        e = lfilter(*Ly, e)
        psi = None if psi is None else lfilter(*Ly, psi, axis=-1)
    if lam and Lu is not None:
        u = lfilter(*Lu, u)
        phi = None if phi is None else lfilter(*Lu, phi, axis=-1)
    we = e if wy is None else wy * e
    J = s * float(e @ we)
    if lam:
        wuu = u if wu is None else wu * u
        J += s * lam * float(u @ wuu)
    if psi is None:
        return J, None, None
    g = 2 * s * (psi @ we)
    if lam:
        g = g + 2 * s * lam * (phi @ wuu)
    return J, g, (psi, phi, we)


def _gn(s, lam, wy, wu, a, b, Ly, Lu):
    """Gauss-Newton matrix ``2 s sum (w psi_a psi_b^T + lam w_u phi_a phi_b^T)``, symmetrised."""
    psa, pha = a
    psb, phb = b
    if Ly is not None:
        psa, psb = lfilter(*Ly, psa, axis=-1), lfilter(*Ly, psb, axis=-1)
    if lam and Lu is not None:
        pha, phb = lfilter(*Lu, pha, axis=-1), lfilter(*Lu, phb, axis=-1)
    wpb = psb if wy is None else psb * wy
    R = psa @ wpb.T
    if lam:
        wphb = phb if wu is None else phb * wu
        R = R + lam * (pha @ wphb.T)
    R = s * (R + R.T)
    return R


def _solve(R, g):
    try:
        d = np.linalg.solve(R, g)
        if np.all(np.isfinite(d)):
            return d
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(R, g, rcond=1e-12)[0]


def _descent(prob, rho0, *, iterations, step, direction, lam, wy_of, wu_of, Ly, Lu, s, hessian, max_halvings,
             tol, nominal, progress, bfgs_init, method, make_controller, settings, runner, desc):
    steps = _steps(step, iterations)
    reason = prob.admissible(rho0)
    if reason:
        raise InputError(f"`rho0` is not admissible: {reason}. Start from a controller with stable, minimum-phase "
                         "gradient filters.")
    state = prob.normal(rho0, 0)
    if state is None:
        raise InputError("`rho0` does not stabilise the plant (the normal experiment "
                         + ("is unstable" if runner.linear else "diverged") + "): IFT needs a stabilising initial "
                         "controller (B §2.2: the signals must remain bounded).")

    def measured(st, i):
        return _crit(st["e"], st["u"], None, None, s, lam, wy_of(i), wu_of(i), Ly, Lu)[0]

    def nominal_J(rho, i):
        if not (nominal and runner.linear):
            return np.nan
        e, u = prob.nominal(rho)
        return _crit(e, u, None, None, s, lam, wy_of(i), wu_of(i), Ly, Lu)[0]

    rho = rho0.copy()
    hist = [IFTIteration(0, rho.copy(), measured(state, 0), nominal_J(rho, 0), np.nan, 0, np.nan, 0, 0)]
    B = None
    prev = None                                            # (rho, grad) of the previous iterate, for BFGS
    status = "completed"
    it = range(iterations)
    if progress:
        from tqdm import tqdm
        it = tqdm(it, desc=desc, leave=True, mininterval=2.0)
    for i in it:
        wy, wu = wy_of(i), wu_of(i)
        ga = prob.gradient(rho, state)
        J, g, (psi, phi, _) = _crit(state["e"], state["u"], ga[0], ga[1], s, lam, wy, wu, Ly, Lu)
        if hessian == "unbiased":
            gb = prob.gradient(rho, state)
            _, g2, _ = _crit(state["e"], state["u"], gb[0], gb[1], s, lam, wy, wu, Ly, Lu)
            g = 0.5 * (g + g2)
        hist[-1].grad_norm = float(np.linalg.norm(g))
        hist[-1].J = J
        if direction == "gradient":
            d = g
        else:
            if hessian == "unbiased":
                R = _gn(s, lam, wy, wu, ga, gb, Ly, Lu)
                ev, V = np.linalg.eigh(R)
                floor = 1e-6 * max(ev.max(), 1e-300)
                R = (V * np.maximum(ev, floor)) @ V.T       # the cross product need not be positive definite
            else:
                R = _gn(s, lam, wy, wu, ga, ga, Ly, Lu)
            if direction == "gauss-newton":
                d = _solve(R, g)
            else:
                if B is None:
                    B = R.copy() if bfgs_init == "gauss-newton" else np.eye(rho.size)
                elif prev is not None:                      # B §4.2 update with s = rho_k+1 - rho_k, z = J'_k+1 - J'_k
                    sk, zk = rho - prev[0], g - prev[1]
                    zs = float(zk @ sk)
                    if zs > 0:
                        Bs = B @ sk
                        B = B + np.outer(zk, zk) / zs - np.outer(Bs, Bs) / float(sk @ Bs)
                d = _solve(B, g)
        prev = (rho.copy(), g.copy())
        gamma = steps(i)
        halv = aborted = 0
        new_state = None
        while True:
            cand = rho - gamma * d
            reason = prob.admissible(cand)
            if reason is None:
                new_state = prob.normal(cand, i + 1)
                if new_state is not None:
                    break
                aborted += 1
                reason = "the closed loop is unstable" if runner.linear else "the normal experiment diverged"
            if halv >= max_halvings:
                status = f"stalled: no admissible step after {halv} halvings at iteration {i} ({reason})"
                break
            halv += 1
            gamma /= 2
        if new_state is None:
            break
        J_prev = hist[-1].J
        rho, state = cand, new_state
        hist.append(IFTIteration(i + 1, rho.copy(), measured(state, i + 1), nominal_J(rho, i + 1), np.nan,
                                 runner.count - 1, gamma, halv, aborted))
        if tol is not None and abs(J_prev - hist[-1].J) < tol:
            status = "converged (tol)"
            break
    return IFTResult(rho=rho, controller=make_controller(rho), history=hist, experiments=runner.count,
                     status=status, method=method, settings=settings)


# ------------------------------------------------------------------------------------------------
# 1-DOF and 2-DOF IFT
# ------------------------------------------------------------------------------------------------
class _TwoDOF(_Problem):
    def __init__(self, runner, Cr, Cy, one_dof, r, yd, lead, reuse_normal):
        self.runner, self.Cr, self.Cy, self.one = runner, Cr, Cy, one_dof
        self.N = r.size
        self.r_ext = np.concatenate([r, np.full(lead, r[-1])]) if lead else r
        self.yd = yd
        self.reuse = reuse_normal

    def _run(self, rho, ref, nominal=False):
        br, ar = self.Cr.coeffs(rho)
        cy = self.Cy.coeffs(rho)
        return self.runner.run(lfilter(_trim_back(br), _trim_back(ar), ref), cy, nominal=nominal)

    def admissible(self, rho):
        return _admissible(self.Cr, [self.Cr, self.Cy], rho)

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
            psi = _rel_deriv(self.Cr, rho, y2)
            phi = _rel_deriv(self.Cr, rho, u2)
        else:
            if self.reuse:
                y3, u3 = st["y"], st["u_full"]
            else:
                out3 = self._run(rho, self.r_ext)
                if out3 is None:
                    raise InputError("the third experiment diverged; reduce the step size.")
                y3, u3 = out3
            psi = _rel_deriv(self.Cr, rho, y3) + _cross_deriv(self.Cr, self.Cy, rho, y2 - y3)
            phi = _rel_deriv(self.Cr, rho, u3) + _cross_deriv(self.Cr, self.Cy, rho, u2 - u3)
        return psi[:, :N], phi[:, :N]


def _setup(plant, r, M, yd, weights, weights_u, Ly, Lu, scale, y_limit):
    _check_plant(plant)
    Ts = float(plant.Ts)
    r = _signal(r, "r")
    ydes = _desired(r, M, yd, Ts)
    N = r.size
    lim = y_limit
    if lim is None:
        lim = 1e3 * max(np.abs(r).max(), np.abs(ydes).max(), 1e-12)
    return (Ts, r, ydes, N, _scale(scale, N), _weights(weights, N, "weights"), _weights(weights_u, N, "weights_u"),
            _filter_tf(Ly, Ts, "Ly"), _filter_tf(Lu, Ts, "Lu"), lim)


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
    _common_checks(iterations, direction, lam, hessian, max_halvings)
    C = _as_rational(structure, "structure")
    rho0 = _rho(rho0, C.n_params)
    Ts, r, ydes, N, s, wy_of, wu_of, Lyc, Luc, lim = _setup(plant, r, M, yd, weights, weights_u, Ly, Lu, scale,
                                                            y_limit)
    runner = _Runner(plant, seed, lim)
    prob = _TwoDOF(runner, C, C, True, r, ydes, C.num_delay, False)
    prob.admissible = lambda rho: _admissible(C, [C], rho)
    settings = dict(direction=direction, hessian=hessian, lam=lam, scale=scale, N=N, experiment_length=N + C.num_delay,
                    experiments_per_iteration=2 if hessian == "biased" else 3)
    return _descent(prob, rho0, iterations=int(iterations), step=step, direction=direction, lam=lam, wy_of=wy_of,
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
    _common_checks(iterations, direction, lam, hessian, max_halvings)
    Crr, Cyr = _as_rational(Cr, "Cr"), _as_rational(Cy, "Cy")
    if Crr.n_params != Cyr.n_params:
        raise InputError(f"`Cr` has {Crr.n_params} parameters and `Cy` {Cyr.n_params}: both must be written over the "
                         "same parameter vector (see Rational.from_structure(..., indices, n_params)).")
    rho0 = _rho(rho0, Crr.n_params)
    Ts, r, ydes, N, s, wy_of, wu_of, Lyc, Luc, lim = _setup(plant, r, M, yd, weights, weights_u, Ly, Lu, scale,
                                                            y_limit)
    runner = _Runner(plant, seed, lim)
    prob = _TwoDOF(runner, Crr, Cyr, False, r, ydes, Crr.num_delay, reuse_normal)
    per = (2 if reuse_normal else 3) if hessian == "biased" else (3 if reuse_normal else 5)
    settings = dict(direction=direction, hessian=hessian, lam=lam, scale=scale, N=N,
                    experiment_length=N + Crr.num_delay, experiments_per_iteration=per, reuse_normal=reuse_normal)
    return _descent(prob, rho0, iterations=int(iterations), step=step, direction=direction, lam=lam, wy_of=wy_of,
                    wu_of=wu_of, Ly=Lyc, Lu=Luc, s=s, hessian=hessian, max_halvings=int(max_halvings), tol=tol,
                    nominal=nominal, progress=progress, bfgs_init=bfgs_init, method="IFT 2-DOF",
                    make_controller=lambda rho: (Crr.controller(rho, Ts), Cyr.controller(rho, Ts)),
                    settings=settings, runner=runner, desc="IFT 2-DOF")


# ------------------------------------------------------------------------------------------------
# the Hamamoto-Fukuda-Sugie scheme (B §4.3)
# ------------------------------------------------------------------------------------------------
class _HFSFeedback(_Problem):
    """Experiments A (test signal d at the output) and B (y_A injected at the plant input)."""

    def __init__(self, runner, K, d):
        self.runner, self.K, self.d = runner, K, d
        self.zero = np.zeros(d.size)

    def admissible(self, rho):
        return _admissible(None, [self.K], rho)

    def normal(self, rho, i):
        out = self.runner.run(self.zero, self.K.coeffs(rho), d=self.d)
        if out is None:
            return None
        return {"e": out[0], "u": out[1]}

    def nominal(self, rho):
        out = self.runner.run(self.zero, self.K.coeffs(rho), d=self.d, nominal=True)
        return (np.full(self.d.size, np.inf),) * 2 if out is None else out

    def gradient(self, rho, st):
        out = self.runner.run(st["e"], self.K.coeffs(rho))          # Experiment B: u_f = y(rho_a)
        if out is None:
            raise InputError("Experiment B diverged; reduce the step size.")
        fy, fu = out
        return -_deriv(self.K, rho, fy), -_deriv(self.K, rho, fu)


class _HFSFeedforward(_Problem):
    """Experiment C (the 2-DOF loop with F(rho_b) and fixed K) and D (r injected at the plant input)."""

    def __init__(self, runner, K_coeffs, F, r, yd, repeat_D):
        self.runner, self.kc, self.F, self.r, self.yd = runner, K_coeffs, F, r, yd
        self.kyd = lfilter(*K_coeffs, yd)
        self.repeat = repeat_D
        self.D = None

    def admissible(self, rho):
        return _admissible(None, [self.F], rho)

    def _w(self, rho):
        b, a = self.F.coeffs(rho)
        return lfilter(_trim_back(b), _trim_back(a), self.r) + self.kyd

    def normal(self, rho, i):
        out = self.runner.run(self._w(rho), self.kc)
        if out is None:
            return None
        return {"e": out[0] - self.yd, "u": out[1]}

    def nominal(self, rho):
        out = self.runner.run(self._w(rho), self.kc, nominal=True)
        return (np.full(self.r.size, np.inf),) * 2 if out is None else (out[0] - self.yd, out[1])

    def gradient(self, rho, st):
        if self.D is None or self.repeat:
            out = self.runner.run(self.r, self.kc)                     # Experiment D: u_f = r
            if out is None:
                raise InputError("Experiment D diverged.")
            self.D = out
        ry, ru = self.D
        return _deriv(self.F, rho, ry), _deriv(self.F, rho, ru)


def hfs(plant, K, F, rho_K, rho_F, *, r, d, M=None, yd=None, iterations=(13, 10), step=0.2,
        direction="gauss-newton", lam=(0.0, 0.0), scale="mean", seed=None, tol=None, repeat_D=False,
        bfgs_init="identity", max_halvings=10, y_limit=None, nominal=True, progress=False):
    """The Hamamoto-Fukuda-Sugie IFT scheme: feedback, then feedforward tuning (B §4.3, B Fig. 4.13).

    The loop is ``u = F(rho_b) r + K(rho_a)(y^d - y)``, ``y^d = T_d r``: with ``F = T_d/P`` the
    tracking does not depend on ``K`` (conditional feedback), so ``K`` is tuned for low sensitivity
    and ``F`` for tracking, separately.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
    K, F : Structure or Rational
        Feedback and feedforward parameterisations.
    rho_K, rho_F : array_like
        Initial parameters (``K(rho_K)`` must stabilise the plant).
    r : array_like
        Reference of the feedforward experiments (C, D).
    d : array_like
        Test signal added at the plant output in Experiment A (``d = W n``, ``n`` white), any length.
    M : control.TransferFunction, optional
        ``T_d``, the desired closed loop (``y^d = T_d r``).
    yd : array_like, optional
        ``y^d`` given directly instead of ``M``.
    iterations : (int, int)
        Iterations of the feedback and of the feedforward phase.
    step : float, sequence or callable, or a tuple of two of them
        Step sizes (one for both phases, or a tuple ``(feedback, feedforward)``).
    direction : str or (str, str)
        As in :func:`ift`.
    lam : (float, float)
        ``lambda_a`` and ``lambda_b``.
    scale : str or float
        ``s`` of both criteria; ``||x||^2 = int_0^tf x^2`` is ``scale=Ts`` with the rectangle rule.
    seed : int, SeedSequence or Generator, optional
    tol : float, optional
        Stopping rule of B §4.3: stop a phase when ``J_k - J_{k+1} < tol``.
    repeat_D : bool
        Rerun Experiment D every iteration.  ``r_u = S r`` and ``r_y = P S r`` do not depend on
        ``rho_b`` (``K`` is fixed), so by default it runs once.
    bfgs_init, max_halvings, y_limit, nominal, progress
        As in :func:`ift`.

    Returns
    -------
    HFSResult

    Notes
    -----
    Not in T: B §4.3.  Feedback phase, ``J_fb(rho_a) = s (sum y^2 + lambda_a sum u^2)``.  Experiment A: ``u_f = 0``,
    ``y^d = 0``, the test signal ``d`` at the output, so ``y = S d``, ``u = -K y``.  Experiment B:
    ``d = 0``, ``u_f = y(rho_a)`` injected at the plant input gives ``f_y = P S y`` and ``f_u = S y``,
    and ``dy/drho_j = -K'_j f_y``, ``du/drho_j = -K'_j f_u`` (B uses ``u = K y``; the signs follow the
    negative feedback of B Fig. 4.13).  Feedforward phase with ``K`` fixed,
    ``J_ff(rho_b) = s (sum (y - y^d)^2 + lambda_b sum u^2)``: Experiment C runs the loop with
    ``F(rho_b)``, Experiment D injects ``u_f = r`` with ``d = y^d = 0`` and gives ``r_y = P S r``,
    ``r_u = S r``, so ``dy/drho_j = F'_j r_y``, ``du/drho_j = F'_j r_u``.  No ``1/K`` or ``1/F`` is
    needed, so neither must be minimum phase.  The plant's own noise acts in every experiment.
    """
    _check_plant(plant)
    Ts = float(plant.Ts)
    Kr, Fr = _as_rational(K, "K"), _as_rational(F, "F")
    rho_K = _rho(rho_K, Kr.n_params, "rho_K")
    rho_F = _rho(rho_F, Fr.n_params, "rho_F")
    r = _signal(r, "r")
    d = _signal(d, "d")
    ydes = _desired(r, M, yd, Ts)
    def pair(x):
        return tuple(x) if isinstance(x, (tuple, list)) and len(x) == 2 else (x, x)
    its, dirs, lams = pair(iterations), pair(direction), pair(lam)
    steps = pair(step) if isinstance(step, tuple) else (step, step)   # a tuple: one step per phase
    for k in range(2):
        _common_checks(its[k], dirs[k], lams[k], "biased", max_halvings)
    ss = _seedseq(seed)
    s_fb, s_ff = ss.spawn(2)
    lim_fb = y_limit if y_limit is not None else 1e3 * max(np.abs(d).max(), 1e-12)
    runner = _Runner(plant, s_fb, lim_fb)
    none = _weights(None, d.size, "weights")
    fb = _descent(_HFSFeedback(runner, Kr, d), rho_K, iterations=int(its[0]), step=steps[0], direction=dirs[0],
                  lam=lams[0], wy_of=none, wu_of=none, Ly=None, Lu=None, s=_scale(scale, d.size), hessian="biased",
                  max_halvings=int(max_halvings), tol=tol, nominal=nominal, progress=progress, bfgs_init=bfgs_init,
                  method="HFS feedback (J_fb)", make_controller=lambda rho: Kr.controller(rho, Ts),
                  settings=dict(phase="feedback"), runner=runner, desc="HFS feedback")
    lim_ff = y_limit if y_limit is not None else 1e3 * max(np.abs(r).max(), np.abs(ydes).max(), 1e-12)
    runner2 = _Runner(plant, s_ff, lim_ff)
    kc = Kr.coeffs(fb.rho)
    kc = (_trim_back(kc[0]), _trim_back(kc[1]))
    none2 = _weights(None, r.size, "weights")
    ff = _descent(_HFSFeedforward(runner2, kc, Fr, r, ydes, repeat_D), rho_F, iterations=int(its[1]), step=steps[1],
                  direction=dirs[1], lam=lams[1], wy_of=none2, wu_of=none2, Ly=None, Lu=None, s=_scale(scale, r.size),
                  hessian="biased", max_halvings=int(max_halvings), tol=tol, nominal=nominal, progress=progress,
                  bfgs_init=bfgs_init, method="HFS feedforward (J_ff)",
                  make_controller=lambda rho: Fr.controller(rho, Ts), settings=dict(phase="feedforward"),
                  runner=runner2, desc="HFS feedforward")
    return HFSResult(feedback=fb, feedforward=ff, K=fb.controller, F=ff.controller,
                     experiments=fb.experiments + ff.experiments)


# ------------------------------------------------------------------------------------------------
# masks (B §4.1)
# ------------------------------------------------------------------------------------------------
def mask(r, length):
    """Time weights that mask ``length`` samples after every change of ``r`` (B §4.1, ``J_m``).

    The signal is taken to be at rest (0) before ``t = 0``, so a step at ``t = 0`` is masked too.

    Parameters
    ----------
    r : array_like
        The reference.
    length : int
        Samples masked after each change.

    Returns
    -------
    ndarray
        Ones and zeros, one per sample of ``r``.

    Notes
    -----
    Not in T: B §4.1 masks the transients after the reference steps, so that IFT fits the rest.

    Examples
    --------
    >>> mask([1, 1, 1, 1, 0, 0, 0, 0], 2)
    array([0., 0., 1., 1., 0., 0., 1., 1.])
    """
    r = _signal(r, "r")
    if int(length) != length or length < 0:
        raise InputError(f"`length` must be a non-negative number of samples, got {length!r}.")
    w = np.ones(r.size)
    prev = np.concatenate([[0.0], r[:-1]])
    for t in np.flatnonzero(r != prev):
        w[t:t + int(length)] = 0.0
    return w


def decreasing_mask(r, length, decrement, minimum=0):
    """A mask whose length decreases by ``decrement`` samples per iteration (B §4.1.1).

    Parameters
    ----------
    r : array_like
        The reference.
    length : int
        Mask length at iteration 0.
    decrement : int
        Samples removed per iteration.
    minimum : int, optional
        Smallest mask length.

    Returns
    -------
    callable
        ``i -> mask(r, max(length - i decrement, minimum))``, for the ``weights`` argument of
        :func:`ift`.

    Raises
    ------
    InputError
        If ``decrement`` or ``minimum`` is negative.

    Notes
    -----
    Not in T: B §4.1.1.
    """
    if decrement < 0 or minimum < 0:
        raise InputError("`decrement` and `minimum` must be non-negative numbers of samples.")
    r = _signal(r, "r")
    return lambda i: mask(r, int(max(length - i * decrement, minimum)))


# ------------------------------------------------------------------------------------------------
# evaluation helpers and known-plant optima
# ------------------------------------------------------------------------------------------------
def _loop_parts(structure, Cy):
    C = _as_rational(structure, "structure")
    if Cy is None:
        return C, C
    Cyr = _as_rational(Cy, "Cy")
    if Cyr.n_params != C.n_params:
        raise InputError("`structure` (C_r) and `Cy` must have the same number of parameters.")
    return C, Cyr


def response(plant, structure, rho, r, *, Cy=None, seed=None, noise=False):
    """Closed-loop output and input for the reference ``r`` from rest: ``u = C_r r - C_y y``.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant.
    structure : Structure or Rational
        The controller (``C_r``, and ``C`` of the 1-DOF loop).
    rho : array_like
        Parameters.
    r : array_like
        Reference.
    Cy : Structure or Rational, optional
        Feedback controller; None for the 1-DOF loop (``C_y = C_r = C``).
    seed : int, SeedSequence or Generator, optional
        Seed of the plant's noise (with ``noise=True``).
    noise : bool
        False (linear plants): the noise-free response; True: one experiment with the plant's
        noise (any plant).

    Returns
    -------
    y, u : ndarray
        Output and input.

    Raises
    ------
    InputError
        If the loop is unstable or diverges.

    Notes
    -----
    Not in T: the normal experiment of B §2.1.
    """
    Cr, Cyr = _loop_parts(structure, Cy)
    rho = _rho(rho, Cr.n_params, "rho")
    r = _signal(r, "r")
    runner = _Runner(plant, seed, np.inf)
    br, ar = Cr.coeffs(rho)
    out = runner.run(lfilter(_trim_back(br), _trim_back(ar), r), Cyr.coeffs(rho), nominal=not noise)
    if out is None:
        raise InputError("the closed loop is unstable (or the experiment diverged) at this `rho`.")
    return out


def criterion(plant, structure, rho, *, r, M=None, yd=None, Cy=None, lam=0.0, weights=None, weights_u=None,
              scale="mean", seed=None, noise=False):
    """The IFT criterion (B (4), §4.1) of one controller, noise-free on a linear plant.

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant.
    structure : Structure or Rational
        The controller (``C_r`` if ``Cy`` is given).
    rho : array_like
        Parameters.
    r : array_like
        Reference (``N`` samples, from rest).
    M : control.TransferFunction, optional
        Reference model: ``y^d = M r`` (B (3)).
    yd : array_like, optional
        Desired output, instead of ``M``.
    Cy : Structure or Rational, optional
        Feedback controller of a 2-DOF loop ``u = C_r r - C_y y`` (``structure`` is then ``C_r``);
        None for the 1-DOF loop ``u = C (r - y)``.
    lam : float
        Weight of the control effort.
    weights, weights_u : array_like, optional
        Time weights of the output error and of the control effort (arrays here, not callables).
    scale : {"mean", "half-mean", "sum"} or float
        As in :func:`ift`.
    seed : int, SeedSequence or Generator, optional
        Seed of the plant's noise (with ``noise=True``).
    noise : bool
        Evaluate on one noisy experiment instead of the noise-free response.

    Returns
    -------
    float
        ``J``; ``inf`` if the loop is unstable.

    Notes
    -----
    Not in T: B (4).  T's criteria are ``J_mr`` (2.1) and ``J`` (2.6), in the frequency domain.
    """
    Ts = float(plant.Ts)
    r = _signal(r, "r")
    ydes = _desired(r, M, yd, Ts)
    try:
        y, u = response(plant, structure, rho, r, Cy=Cy, seed=seed, noise=noise)
    except InputError:
        return np.inf
    N = r.size
    return _crit(y - ydes, u, None, None, _scale(scale, N), lam, _weight_array(weights, N, "weights"),
                 _weight_array(weights_u, N, "weights_u"), None, None)[0]


def gradient_estimate(plant, structure, rho, *, r, M=None, yd=None, Cy=None, lam=0.0, weights=None,
                      weights_u=None, scale="mean", seed=None, reuse_normal=False, hessian="biased"):
    """One IFT gradient estimate at ``rho`` from the experiments of one iteration (B (6)).

    Parameters
    ----------
    plant : LinearPlant or any plant of the plant protocol
        The plant.
    structure : Structure or Rational
        The controller (``C_r`` if ``Cy`` is given).
    rho : array_like
        Parameters (must stabilise the plant).
    r : array_like
        Reference (``N`` samples, from rest).
    M : control.TransferFunction, optional
        Reference model: ``y^d = M r`` (B (3)).
    yd : array_like, optional
        Desired output, instead of ``M``.
    Cy : Structure or Rational, optional
        Feedback controller of a 2-DOF loop ``u = C_r r - C_y y`` (``structure`` is then ``C_r``);
        None for the 1-DOF loop ``u = C (r - y)``.
    lam, weights, weights_u, scale
        As in :func:`ift` (weights of iteration 0 if callables).
    seed : int, SeedSequence or Generator, optional
        Root of the noise of the experiments.
    reuse_normal : bool
        For a 2-DOF loop, use the normal experiment in place of the third one (as in :func:`ift2`).
    hessian : {"biased", "unbiased"}
        As in :func:`ift`.

    Returns
    -------
    J : float
        The measured criterion.
    grad : ndarray
        The gradient estimate.
    R : ndarray
        The Gauss-Newton matrix (8).
    experiments : int
        Plant experiments used.

    Raises
    ------
    InputError
        If ``rho`` is not admissible or does not stabilise the plant, or ``hessian`` is unknown.

    Notes
    -----
    Not in T: B (6) and (8).  With a noise-free linear plant the estimate is the exact gradient of
    ``J``; with noise it is unbiased (B §2.1).  With ``hessian="unbiased"`` the gradient experiments are
    repeated with independent noise, ``grad`` is the mean of the two estimates and ``R`` the symmetrised
    cross product (unbiased, not necessarily positive definite); otherwise ``R`` is (8) from one set
    (biased upwards by the noise).
    """
    Cr, Cyr = _loop_parts(structure, Cy)
    rho = _rho(rho, Cr.n_params, "rho")
    Ts, r, ydes, N, s, wy_of, wu_of, _, _, lim = _setup(plant, r, M, yd, weights, weights_u, None, None, scale, None)
    runner = _Runner(plant, seed, lim)
    prob = _TwoDOF(runner, Cr, Cyr, Cy is None, r, ydes, Cr.num_delay, reuse_normal)
    reason = _admissible(Cr, [Cr, Cyr], rho)
    if reason:
        raise InputError(f"`rho` is not admissible: {reason}.")
    st = prob.normal(rho, 0)
    if st is None:
        raise InputError("`rho` does not stabilise the plant.")
    if hessian not in ("biased", "unbiased"):
        raise InputError(f"`hessian` must be 'biased' or 'unbiased', got {hessian!r}.")
    a = prob.gradient(rho, st)
    J, g, _ = _crit(st["e"], st["u"], a[0], a[1], s, lam, wy_of(0), wu_of(0), None, None)
    b = a
    if hessian == "unbiased":
        b = prob.gradient(rho, st)
        g = 0.5 * (g + _crit(st["e"], st["u"], b[0], b[1], s, lam, wy_of(0), wu_of(0), None, None)[1])
    R = _gn(s, lam, wy_of(0), wu_of(0), a, b, None, None)
    return J, g, R, runner.count


def known_plant_optimum(plant, structure, rho0, *, r, M=None, yd=None, Cy=None, lam=0.0, weights=None,
                        weights_u=None, scale="mean", max_nfev=200):
    """Minimiser of the noise-free IFT criterion computed with the known (linear) plant.

    Parameters
    ----------
    plant : LinearPlant
        The plant (its noise is ignored).
    structure : Structure or Rational
        The controller (``C_r`` if ``Cy`` is given).
    rho0 : array_like
        Starting point.
    r : array_like
        Reference (``N`` samples, from rest).
    M : control.TransferFunction, optional
        Reference model: ``y^d = M r`` (B (3)).
    yd : array_like, optional
        Desired output, instead of ``M``.
    Cy : Structure or Rational, optional
        Feedback controller of a 2-DOF loop ``u = C_r r - C_y y`` (``structure`` is then ``C_r``);
        None for the 1-DOF loop ``u = C (r - y)``.
    lam, weights, weights_u, scale
        As in :func:`ift` (weights of iteration 0 if callables).
    max_nfev : int
        Evaluations of Levenberg-Marquardt.

    Returns
    -------
    rho : ndarray
        The minimiser found.
    J : float
        The criterion there.

    Raises
    ------
    InputTypeError
        If ``plant`` is not a :class:`~ddmrc.plants.LinearPlant`.

    Notes
    -----
    Not in T.  Levenberg-Marquardt on the residuals ``sqrt(s w_y) ytilde`` and ``sqrt(s lam w_u) u``
    with the exact Jacobian (the noise-free IFT gradient signals).  This is the point IFT converges to
    on a noise-free plant from a close enough start; with noise, IFT minimises the expected criterion,
    which also contains the noise term of B (4).
    """
    from scipy.optimize import least_squares

    if not isinstance(plant, LinearPlant):
        raise InputTypeError("`plant` must be a ddmrc.plants.LinearPlant (the optimum needs the known plant).")
    Cr, Cyr = _loop_parts(structure, Cy)
    rho0 = _rho(rho0, Cr.n_params)
    Ts, r, ydes, N, s, wy_of, wu_of, _, _, lim = _setup(plant, r, M, yd, weights, weights_u, None, None, scale, None)
    nz = LinearPlant(plant.G)                                 # noise free
    runner = _Runner(nz, 0, lim)
    prob = _TwoDOF(runner, Cr, Cyr, Cy is None, r, ydes, Cr.num_delay, True)
    wy = wy_of(0)
    wu = wu_of(0)
    sy = np.sqrt(s * (np.ones(N) if wy is None else wy))
    su = np.sqrt(s * lam * (np.ones(N) if wu is None else wu))
    big = 1e6 * (1 + np.sqrt(s * np.sum(ydes ** 2)))
    cache = {}

    def signals(rho):
        key = rho.tobytes()
        if key not in cache:
            st = prob.normal(rho, 0) if _admissible(Cr, [Cr, Cyr], rho) is None else None
            cache.clear()
            cache[key] = st
        return cache[key]

    def fun(rho):
        st = signals(rho)
        if st is None:
            return np.full(2 * N if lam else N, big)
        return np.concatenate([sy * st["e"], su * st["u"]]) if lam else sy * st["e"]

    def jac(rho):
        st = signals(rho)
        if st is None:
            return np.zeros((2 * N if lam else N, rho.size))
        psi, phi = prob.gradient(rho, st)
        Jm = (sy * psi).T
        return np.vstack([Jm, (su * phi).T]) if lam else Jm

    sol = least_squares(fun, rho0, jac=jac, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=max_nfev)
    return sol.x, float(np.sum(sol.fun ** 2))


def model_reference_optimum(G, M, structure, rho0, *, F=None, n=4096, max_nfev=200):
    """Minimiser of T's model reference criterion ``J_mr = ||F (M - C G/(1 + C G))||_2^2`` (T (2.1)).

    Parameters
    ----------
    G : control.TransferFunction
        The known plant.
    M : control.TransferFunction
        Reference model.
    structure : Structure or Rational
        The controller parameterisation.
    rho0 : array_like
        Starting point.
    F : control.TransferFunction, optional
        Weighting filter of (2.1).
    n : int
        Number of equally spaced frequencies (the rectangle rule of
        :func:`ddmrc.evaluation.criterion_Jmr`).
    max_nfev : int
        Evaluations of Levenberg-Marquardt.

    Returns
    -------
    rho : ndarray
        The minimiser found.
    J_mr : float
        ``J_mr`` there; ``inf`` if ``K(rho)`` does not stabilise ``G``.

    Notes
    -----
    The non-convex criterion (2.1), minimised by Levenberg-Marquardt with the exact Jacobian
    ``dT/drho_j = G S^2 dC/drho_j``, from ``rho0``: the floor that both CbT (through its convex
    approximation (2.6)) and IFT (with a white reference and a long horizon) approach.  The frequency
    response of a destabilised loop can still match ``M`` closely, so the unconstrained minimiser may
    lie outside the stabilising set (restrict the structure, e.g. drop an integral term, and minimise
    again).
    """
    from scipy.optimize import least_squares

    C = _as_rational(structure, "structure")
    rho0 = _rho(rho0, C.n_params)
    G = as_tf(G, name="G")
    bg, ag = qcoeffs(G)
    w = 2 * np.pi * (np.arange(n) + 0.5) / n            # off DC: a pole of C or G at 1 stays finite
    Gw = polyval_q(bg, w) / polyval_q(ag, w)
    def resp(sys, name):
        b, a = qcoeffs(as_tf(sys, G.dt, name))
        return polyval_q(b, w) / polyval_q(a, w)
    Mw = resp(M, "M")
    Fw = np.ones(n) if F is None else resp(F, "F")
    sq = np.sqrt(1.0 / n)

    def parts(rho):
        Cw = C.freqresp(rho, w)
        S = 1.0 / (1.0 + Cw * Gw)
        return Cw, S

    def fun(rho):
        Cw, S = parts(rho)
        e = sq * Fw * (Mw - Cw * Gw * S)
        return np.concatenate([e.real, e.imag])

    def jac(rho):
        b, a = C.coeffs(rho)
        _, S = parts(rho)
        A = polyval_q(a, w)
        B = polyval_q(b, w)
        dn, dd = C.dnum(rho), C.dden(rho)
        dC = (np.array([polyval_q(dn[j], w) for j in range(C.n_params)]) * A
              - B * np.array([polyval_q(dd[j], w) for j in range(C.n_params)])) / A ** 2
        dT = -sq * Fw * Gw * S ** 2 * dC
        return np.hstack([dT.real, dT.imag]).T

    sol = least_squares(fun, rho0, jac=jac, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=max_nfev)
    if not is_stabilizing(G, C.controller(sol.x, G.dt)):
        return sol.x, np.inf
    return sol.x, float(np.sum(sol.fun ** 2))


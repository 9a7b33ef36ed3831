"""Controller parameterisations of IFT: ratios of polynomials in q^-1 affine in ``rho`` (B §2.1.2).

:class:`Rational` (affine numerator and denominator, also from a :class:`~ddmrc.structures.Structure` or a
continuous-time parameterisation through the Tustin transform) and :class:`RationalMap` (any smooth map);
:func:`as_rational` turns what a user passes into one of them.
"""

import numpy as np

from ..exceptions import InputError, InputTypeError
from ..polynomials import polymul, polyval_q, trim_q
from ..structures import Structure
from ..systems import qtf

__all__ = ["Rational", "RationalMap"]


def _pad_rows(rows, L):
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    if rows.shape[1] < L:
        rows = np.pad(rows, ((0, 0), (0, L - rows.shape[1])))
    return rows


class Parameterisation:
    """Common methods of the controller parameterisations."""

    num_delay = 0

    def controller(self, rho, Ts=None):
        """``C(rho)`` as a :class:`control.TransferFunction`."""
        b, a = self.coeffs(rho)
        return qtf(trim_q(b), trim_q(a), self.Ts if Ts is None else Ts)

    def freqresp(self, rho, w):
        """``C(e^{jw}, rho)`` at ``w`` (rad/sample)."""
        b, a = self.coeffs(rho)
        return polyval_q(b, w) / polyval_q(a, w)

    def _check_rho(self, rho):
        rho = np.asarray(rho, dtype=float).ravel()
        if rho.size != self.n_params:
            raise InputError(f"`rho` has {rho.size} entries; the controller has {self.n_params} parameters.")
        return rho


class Rational(Parameterisation):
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


class RationalMap(Parameterisation):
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


def as_rational(C, name):
    """``C`` as a parameterisation (a :class:`Rational` for a :class:`~ddmrc.structures.Structure`)."""
    if isinstance(C, Parameterisation):
        return C
    if isinstance(C, Structure):
        return Rational.from_structure(C)
    raise InputTypeError(f"`{name}` must be a ddmrc.structures.Structure (e.g. structures.pid(Ts)) or a "
                         f"ddmrc.iterative.Rational / RationalMap, got {type(C).__name__}.")


# ------------------------------------------------------------------------------------------------

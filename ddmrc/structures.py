"""Linearly parameterised controller structures ``K(q^-1, rho) = beta(q^-1)^T rho`` (T (2.7)).

Every structure is stored in one form: the basis functions share a denominator,

    beta_i(q^-1) = n_i(q^-1) / ( d(q^-1) (1 - q^-1)^m ),

where ``m`` counts the integrators (poles at q = 1) that every basis function carries.  Keeping the integrators apart
lets ddmrc cancel them exactly against the zeros of ``1 - M`` at 1 (T §2.4.1, remark; T §3.2), so that terms such as
``K(rho)(1 - M)`` are evaluated as the stable filters they are, also at DC, instead of dividing zero by zero.

``d`` is stable or has poles on the unit circle other than 1 (e.g. ``z = -1``, as in the test basis of PythonVRFT):
such a basis can be filtered from rest, but its frequency response is infinite at the angle of the pole, and ddmrc
refuses to evaluate it there (periodic steady-state filtering on a DFT grid that contains the angle, a constraint
frequency on it) instead of returning ``inf``.

Parameter order.  ``rho`` follows the order of the basis functions: :func:`integral` and :func:`fixed` list
the numerator coefficients in increasing powers of ``q^-1`` (:func:`integral` compares it with the VRFT peers'
PI bases); to keep a peer's order, give its list of transfer functions to :func:`from_basis`.
"""

import control
import numpy as np
from scipy.signal import lfilter

from .exceptions import InputError, InputTypeError
from .polynomials import divides, lcm, polymul, polyval_q, remove_unit_roots, trim_q, unit_root_multiplicity
from .systems import as_tf, qcoeffs, qtf

__all__ = ["Structure", "fir", "laguerre", "integral", "fixed", "pid", "from_basis"]

_UNIT_TOL = 1e-6          # a pole within this distance of the unit circle is on it
_HIT_TOL = 1e-6           # a frequency e^{jw} within this distance of such a pole is at the pole


def _check_rho(rho, n):
    """The checked parameter vector of a structure with ``n`` parameters."""
    rho = np.asarray(rho, dtype=float).ravel()
    if rho.size != n:
        raise InputError(f"`rho` has {rho.size} entries; this structure has {n} parameters.")
    bad = np.flatnonzero(~np.isfinite(rho))
    if bad.size:
        raise InputError(f"`rho` contains NaN or inf (entries {bad[:5].tolist()}): K(rho) is undefined. A tuning "
                         "result with such parameters comes from a failed design (e.g. data that do not determine "
                         "the parameters, or signals scaled to overflow); check the data, or give finite values.")
    return rho


class Structure:
    """A linearly parameterised controller structure.

    Parameters
    ----------
    nums : array_like, shape (n_params, L)
        Numerators ``n_i`` in powers of q^-1 over the common denominator.
    den : array_like
        Common denominator ``d`` without the integrators: stable, or with poles on the unit
        circle other than 1 (see the module docstring).
    n_int : int
        Number of integrators ``(1 - q^-1)`` in every basis function.
    Ts : float
        Default sampling time of the controllers returned by :meth:`controller`.
    name : str
        Short description.
    fir_delay : int or None
        Set by :func:`fir`: the delay of a plain FIR basis ``q^-(fir_delay + i)``, whose Toeplitz
        structure ddmrc exploits.  Leave it None for other structures.

    Raises
    ------
    InputError
        If ``nums`` is not a finite 2-D array, ``den[0] = 0``, ``den`` has a pole outside the unit
        circle or a root at 1 (those belong in ``n_int``).

    Notes
    -----
    The controller of T (2.7), ``K(q^-1, rho) = beta^T(q^-1) rho``, with the basis (2.8) written as
    ``beta_i = n_i / (d (1 - q^-1)^n_int)``.  T §2.1 requires stable basis functions but allows integrators when ``M``
    is chosen accordingly (§2.4.1, remark; §3.2); keeping them apart lets ddmrc cancel them exactly against the zeros
    of ``1 - M`` at 1.  Other poles on the unit circle are not in T: they are accepted for the peers' bases (see the
    module docstring), and refused wherever a frequency response at their angle would be needed.  Build structures
    with :func:`fir`, :func:`laguerre`, :func:`integral`, :func:`fixed`, :func:`pid` or :func:`from_basis`.
    """

    def __init__(self, nums, den=(1.0,), n_int=0, Ts=1.0, name="custom", fir_delay=None, _laguerre=None):
        nums = np.atleast_2d(np.asarray(nums, dtype=float))
        if nums.ndim != 2 or nums.shape[0] == 0:
            raise InputError("`nums` must be a 2-D array with one numerator per parameter.")
        if not np.all(np.isfinite(nums)):
            raise InputError("`nums` contains NaN or inf.")
        den = trim_q(np.asarray(den, dtype=float))
        if den[0] == 0:
            raise InputError("`den` must have a nonzero leading coefficient.")
        # a Laguerre basis has its poles at the (checked) pole: np.roots of (1 - a q^-1)^n scatters them far
        # outside the unit circle for n >~ 18
        r = np.roots(den) if den.size > 1 and _laguerre is None else np.zeros(0)
        if r.size and np.any(np.abs(r) > 1 + _UNIT_TOL):
            raise InputError(f"the common denominator `den` has poles outside the unit circle "
                             f"({np.round(r[np.abs(r) > 1 + _UNIT_TOL], 4).tolist()}): every K(rho) would be "
                             "unstable. Give a stable denominator (poles on the unit circle are allowed; put "
                             "integrators, poles at 1, in `n_int`).")
        on = np.abs(np.abs(r) - 1) <= _UNIT_TOL
        if np.any(on & (np.abs(r - 1) <= _UNIT_TOL)):
            raise InputError("the common denominator `den` has a root at 1: put integrators in `n_int` (ddmrc "
                             "cancels them against the zeros of 1 - M at 1), or build the structure with "
                             "ddmrc.structures.fixed or from_basis, which do it for you.")
        self._unit_poles = r[on]
        self.nums = nums / den[0]
        self.den = den / den[0]
        self.n_int = int(n_int)
        self.Ts = float(Ts)
        self.name = name
        self._fir_delay = fir_delay
        self._laguerre = _laguerre          # (pole, constant): evaluated and filtered in factored form

    @property
    def n_params(self):
        """Number of parameters ``n_rho``."""
        return self.nums.shape[0]

    @property
    def is_fir(self):
        """True for a plain FIR basis ``q^-(delay+i)``, which ddmrc exploits through its Toeplitz structure."""
        return self._fir_delay is not None

    @property
    def fir_delay(self):
        """The delay ``d`` of a plain FIR basis ``q^-(d+i)`` (None for any other structure)."""
        return self._fir_delay

    def __repr__(self):
        return f"<Structure {self.name}: {self.n_params} parameters, {self.n_int} integrator(s)>"

    def full_den(self):
        """The common denominator of the basis with the integrators.

        Returns
        -------
        numpy.ndarray
            ``den * (1 - q^-1)^n_int``, q^-1 coefficients.
        """
        d = self.den
        for _ in range(self.n_int):
            d = np.convolve(d, [1.0, -1.0])
        return d

    def controller(self, rho, Ts=None):
        """The controller ``K(rho)`` as a :class:`control.TransferFunction`.

        Parameters
        ----------
        rho : array_like
            Parameters, length :attr:`n_params`.
        Ts : float, optional
            Sampling time (default: the structure's ``Ts``).

        Returns
        -------
        control.TransferFunction
            ``K(rho) = beta^T rho`` (T (2.7)).

        Raises
        ------
        InputError
            If ``rho`` has the wrong length or contains NaN or inf.
        """
        rho = _check_rho(rho, self.n_params)
        return qtf(rho @ self.nums, self.full_den(), self.Ts if Ts is None else Ts)

    def realization(self, rho, Ts=None):
        """The controller ``K(rho)`` as a discrete :class:`control.StateSpace`.

        For a Laguerre basis this is the Laguerre network (states are the outputs of the cascaded
        all-pass sections; the state matrix is triangular with the pole on its diagonal), which stays
        exact at any order.  Use it to implement or evaluate high-order Laguerre controllers: their
        transfer function :meth:`controller` has the expanded denominator ``(1 - a q^-1)^(n-1)``, whose
        coefficients do not determine the poles in double precision beyond n ~ 15 (at a = 0.8).
        Other structures: the realisation of :meth:`controller`.

        Parameters
        ----------
        rho : array_like
            Parameters, length :attr:`n_params`.
        Ts : float, optional
            Sampling time (default: the structure's ``Ts``).

        Returns
        -------
        control.StateSpace
            A realisation of ``K(rho)``.

        Raises
        ------
        InputError
            If ``rho`` has the wrong length or contains NaN or inf.

        Notes
        -----
        T §2.5 uses a Laguerre controller of order 30 with poles at 0.8 (Fig. 2.10), beyond the order at
        which the expanded transfer function is reliable.
        """
        rho = _check_rho(rho, self.n_params)
        Ts = self.Ts if Ts is None else Ts
        if self._laguerre is None:
            return control.tf2ss(self.controller(rho, Ts))
        a, constant = self._laguerre
        m = self.n_params - 1 if constant else self.n_params
        g = np.sqrt(1 - a * a)
        # s_1 = g q^-1 /(1 - a q^-1) e,  s_{i+1} = (q^-1 - a)/(1 - a q^-1) s_i:
        # s_1(t+1) = a s_1(t) + g e(t),  s_{i+1}(t+1) = a s_{i+1}(t) + s_i(t) - a s_i(t+1)
        A = np.zeros((m, m))
        B = np.zeros((m, 1))
        A[0, 0], B[0, 0] = a, g
        for i in range(m - 1):
            A[i + 1] = -a * A[i]
            A[i + 1, i] += 1.0
            A[i + 1, i + 1] += a
            B[i + 1, 0] = -a * B[i, 0]
        C = rho[1:][None, :] if constant else rho[None, :]
        D = np.array([[rho[0] if constant else 0.0]])
        return control.ss(A, B, C, D, Ts)

    def basis(self, i, Ts=None):
        """The basis function ``beta_i`` as a transfer function.

        Parameters
        ----------
        i : int
            Index of the basis function, ``0..n_params-1``.
        Ts : float, optional
            Sampling time (default: the structure's ``Ts``).

        Returns
        -------
        control.TransferFunction
            ``beta_i(q^-1)`` of T (2.8).
        """
        return qtf(self.nums[i], self.full_den(), self.Ts if Ts is None else Ts)

    def freqresp(self, w):
        """Basis responses ``beta_i(e^{jw})``.

        Parameters
        ----------
        w : array_like
            Frequencies in rad/sample.

        Returns
        -------
        ndarray of complex, shape (n_params, len(w))
            The responses; infinite at DC when the structure has integrators.

        Raises
        ------
        InputError
            If a frequency is at the angle of a pole on the unit circle other than 1.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        self._check_unit_poles(w, "beta(e^{jw})")
        if self._laguerre is not None:
            return self._laguerre_resp(w)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = polyval_q(self.full_den(), w)
            out = self._num_resp(w)
            out /= d                                # in place: the array can be n_params x n_freq large
            return out

    def _check_unit_poles(self, w, what):
        """Refuse frequencies at the angle of a pole on the unit circle other than 1 (infinite response)."""
        if not self._unit_poles.size or not w.size:
            return
        dist = np.abs(np.exp(1j * w)[:, None] - self._unit_poles[None, :])
        hit = np.flatnonzero(dist.min(axis=1) <= _HIT_TOL)
        if hit.size:
            ang = sorted({round(abs(float(np.angle(p))), 6) for p in self._unit_poles})
            raise InputError(
                f"the controller structure has poles on the unit circle at the angles {ang} rad/sample, so "
                f"{what} is infinite at w = {float(w[hit[0]]):.6g} rad/sample ({hit.size} of the {w.size} frequencies "
                "asked for). Leave those frequencies out (give `frequencies` off the poles; for periodic "
                "steady-state filtering, where the DFT grid 2 pi k/N contains w = pi for even N, filter from rest "
                "with cyclic=False), or use a basis without poles on the unit circle.")

    def _laguerre_resp(self, w):
        """Basis responses of a Laguerre structure, from the factors (exact at any order)."""
        a, constant = self._laguerre
        x = np.exp(-1j * w)
        out = np.empty((self.n_params, w.size), dtype=complex)
        i0 = 0
        if constant:
            out[0] = 1.0
            i0 = 1
        if i0 < self.n_params:
            out[i0] = np.sqrt(1 - a * a) * x / (1 - a * x)
            ratio = (x - a) / (1 - a * x)
            for i in range(i0 + 1, self.n_params):
                np.multiply(out[i - 1], ratio, out=out[i])
        return out

    def _num_resp(self, w):
        if self.is_fir:
            # rows e^{-j w (delay + i)}: exponentials for the first rows, then doubling (rows m..2m-1 are
            # rows 0..m-1 times e^{-j w m}), ~20x faster than n_params x len(w) complex exponentials and
            # as accurate (a handful of roundings per entry)
            n = self.n_params
            out = np.empty((n, w.size), dtype=complex)
            m = min(n, 16)
            out[:m] = np.exp(-1j * np.outer(np.arange(m) + self._fir_delay, w))
            while m < n:
                k = min(m, n - m)
                np.multiply(out[:k], np.exp(-1j * m * w), out=out[m:m + k])
                m += k
            return out
        z1 = np.exp(-1j * w)
        # Horner on all numerators at once
        out = np.zeros((self.n_params, w.size), dtype=complex)
        for c in self.nums.T[::-1]:
            out = out * z1 + c[:, None]
        return out

    def reduce_filter(self, fnum, name):
        """Divide the q^-1 polynomial ``fnum`` (the numerator of a filter such as ``1 - M``) by the structure's
        integrators ``(1 - q^-1)^n_int``, so that ``K(rho) * fnum`` can be filtered stably (T §2.4.1).

        Parameters
        ----------
        fnum : array_like
            q^-1 coefficients of the filter's numerator.
        name : str
            The filter's name in the error message.

        Returns
        -------
        numpy.ndarray
            ``fnum / (1 - q^-1)^n_int``, trimmed.

        Raises
        ------
        InputError
            When ``fnum`` has fewer zeros at 1 than the structure has integrators.
        """
        fnum = trim_q(np.asarray(fnum, dtype=float))
        if self.n_int:
            m = unit_root_multiplicity(fnum)
            if m < self.n_int:
                raise InputError(
                    f"the controller structure has {self.n_int} integrator(s) but {name} has only {m} zero(s) "
                    "at 1, so K(rho)(1 - M) is unstable and the criterion is unbounded (T §2.4.1, §3.2). "
                    "Choose M with unit static gain (M(1) = 1) and as many zeros of 1 - M at 1 as the loop "
                    "has integrators, or drop the integrator from the structure.")
            fnum = remove_unit_roots(fnum, self.n_int)
        return fnum

    def freqresp_times(self, w, fnum, fden, name="the filter"):
        """``beta_i(e^{jw}) F(e^{jw})`` with the integrators cancelled exactly against zeros of ``F`` at 1.

        Parameters
        ----------
        w : array_like
            Frequencies in rad/sample.
        fnum, fden : array_like
            ``F = fnum/fden`` in q^-1 coefficients, typically ``1 - M``.
        name : str, optional
            What ``F`` is, for the error message.

        Returns
        -------
        ndarray of complex, shape (n_params, len(w))
            The products, finite at DC.

        Raises
        ------
        InputError
            If ``F`` has fewer zeros at 1 than the structure has integrators, or a frequency is at
            the angle of a pole on the unit circle other than 1.

        Notes
        -----
        The regressor ``beta (1 - M)`` of the error signals (2.10) and (3.6) in the frequency domain.
        The zeros of ``1 - M`` at 1 that T §3.2 requires make it a stable filter.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        fred = self.reduce_filter(fnum, name)
        self._check_unit_poles(w, f"beta(e^{{jw}}) ({name})")
        if self._laguerre is not None:
            out = self._laguerre_resp(w)
            out *= polyval_q(fred, w) / polyval_q(fden, w)
            return out
        scal = polyval_q(fred, w) / (polyval_q(fden, w) * polyval_q(self.den, w))
        out = self._num_resp(w)
        out *= scal
        return out

    def filter(self, x, fnum=None, fden=(1.0,), name="the filter"):
        """Time-domain signals ``beta_i F x`` from zero initial conditions.

        Without a filter (``fnum=None``, ``F = 1/fden``) the basis functions are applied as they are,
        integrators included.  With a filter numerator ``fnum`` (typically ``1 - M``), its zeros at 1
        cancel the integrators exactly.

        Parameters
        ----------
        x : array_like
            The signal to filter (``N`` samples).
        fnum : array_like, optional
            Numerator of ``F`` in q^-1 coefficients.
        fden : array_like, optional
            Denominator of ``F``.
        name : str, optional
            What ``F`` is, for the error message.

        Returns
        -------
        ndarray, shape (n_params, N)
            One filtered signal per basis function.

        Raises
        ------
        InputError
            If ``fnum`` is given and has fewer zeros at 1 than the structure has integrators.

        Notes
        -----
        The regressors ``beta (1 - M) y`` of the error signal (2.10), i.e. ``phi(t)`` of (2.19)-(2.20).
        """
        if fnum is None:
            fred, den = np.ones(1), self.full_den()
        else:
            fred, den = self.reduce_filter(fnum, name), self.den
        z = lfilter(fred, np.asarray(fden, dtype=float), np.asarray(x, dtype=float))
        n = self.n_params
        if self.is_fir:
            out = np.zeros((n, z.size))
            for i in range(n):
                s = i + self._fir_delay
                out[i, s:] = z[: z.size - s] if s < z.size else 0.0
            return out
        if self._laguerre is not None:
            a, constant = self._laguerre
            out = np.empty((n, z.size))
            i0 = 0
            if constant:
                out[0] = z
                i0 = 1
            if i0 < n:
                out[i0] = lfilter([0.0, np.sqrt(1 - a * a)], [1.0, -a], z)
                for i in range(i0 + 1, n):
                    out[i] = lfilter([-a, 1.0], [1.0, -a], out[i - 1])
            return out
        z = lfilter([1.0], den, z)
        return np.array([lfilter(self.nums[i], [1.0], z) for i in range(n)])

    def unit_static_gain_row(self):
        """Row ``a`` with ``a @ rho = K(1)`` for structures without integrators.

        Returns
        -------
        ndarray
            The static gains ``beta_i(1)`` of the basis functions.

        Raises
        ------
        InputError
            If the structure has integrators (infinite static gain).
        """
        if self.n_int:
            raise InputError("the static gain of a structure with integrators is infinite.")
        return self.nums.sum(axis=1) / self.den.sum()


def fir(order, delay=0, Ts=1.0):
    """FIR structure ``rho_0 q^-delay + ... + rho_order q^-(delay+order)``.

    Parameters
    ----------
    order : int
        FIR order; the structure has ``order + 1`` parameters.
    delay : int, optional
        Delay of the first coefficient.
    Ts : float, optional
        Default sampling time of the controllers.

    Returns
    -------
    Structure
        The structure; its Toeplitz form is exploited by the estimators.

    Raises
    ------
    InputError
        If ``order`` is not a non-negative integer.

    Notes
    -----
    The FIR controllers of T: order 1500 in §2.5 (Fig. 2.10), a 7th-order FIR in §3.6.3.

    Examples
    --------
    >>> from ddmrc.systems import qcoeffs
    >>> qcoeffs(fir(2).controller([1, 0.5, 0.25]))
    (array([1.  , 0.5 , 0.25]), array([1.]))
    """
    if int(order) != order or order < 0:
        raise InputError(f"`order` must be a non-negative integer, got {order!r}.")
    n = int(order) + 1
    nums = np.zeros((n, n + delay))
    nums[np.arange(n), np.arange(n) + delay] = 1.0
    return Structure(nums, [1.0], 0, Ts, name=f"FIR order {order}", fir_delay=int(delay))


def integral(order, Ts=1.0):
    """Integral structure ``(rho_0 + rho_1 q^-1 + ... + rho_order q^-order) / (1 - q^-1)``.

    Parameters
    ----------
    order : int
        Numerator order; the structure has ``order + 1`` parameters.
    Ts : float, optional
        Default sampling time of the controllers.

    Returns
    -------
    Structure
        The structure, with one integrator.

    Raises
    ------
    InputError
        If ``order`` is not a non-negative integer.

    Notes
    -----
    T §3.6.2 uses ``integral(5)`` on the flexible transmission system; the reference model has
    unit static gain, so ``1 - M`` has the zero at 1 that the integrator needs (Lemma 3.1, §3.2).

    Parameter order: ``rho_i`` multiplies ``q^-i / (1 - q^-1)``, so ``integral(1)`` is the PI basis
    ``[z/(z-1), 1/(z-1)]``, as in pyvrft's examples and tests (``p = [0.2, -0.18]`` is
    ``0.2 z/(z-1) - 0.18/(z-1)``) and PythonVRFT's example 4, but reversed with respect to
    PythonVRFT's examples 1-3 (``[1/(z-1), z/(z-1)]``: their ``theta = [-1.08, 1.2]`` is
    ``rho = [1.2, -1.08]`` here).  :func:`from_basis` keeps any order a list gives.

    Examples
    --------
    >>> from ddmrc.systems import qcoeffs
    >>> qcoeffs(integral(1).controller([1.2, -1.08]))      # (1.2 - 1.08 q^-1)/(1 - q^-1)
    (array([ 1.2 , -1.08]), array([ 1., -1.]))
    """
    if int(order) != order or order < 0:
        raise InputError(f"`order` must be a non-negative integer, got {order!r}.")
    n = int(order) + 1
    return Structure(np.eye(n), [1.0], 1, Ts, name=f"integral, numerator order {order}")


def laguerre(n, pole, Ts=1.0, constant=True):
    """Laguerre basis with pole ``pole``.

    With ``constant=True`` the first basis function is 1 (a direct feedthrough) and the other
    ``n - 1`` are the discrete Laguerre functions
    ``sqrt(1 - a^2) q^-1 (q^-1 - a)^(i-1) / (1 - a q^-1)^i``, ``i = 1..n-1``; with
    ``constant=False`` all ``n`` are Laguerre functions.

    Parameters
    ----------
    n : int
        Number of basis functions (parameters).
    pole : float
        The pole ``a``, in ``(-1, 1)``.
    Ts : float, optional
        Default sampling time of the controllers.
    constant : bool, optional
        Whether the first basis function is the constant 1.

    Returns
    -------
    Structure
        The structure.

    Raises
    ------
    InputError
        If ``n`` is not a positive integer or ``pole`` is outside ``(-1, 1)``.

    Notes
    -----
    T §2.5 uses "an orthogonal basis of Laguerre functions with poles in 0.8" of order 30
    (Fig. 2.10), which T §2.1 (after (2.8)) allows as orthogonal basis functions.  Frequency
    responses and filtering are computed from the factors, so any order is accurate; to implement
    or evaluate ``K(rho)`` at high order use :meth:`Structure.realization` (the transfer function of
    :meth:`Structure.controller` has an ill-conditioned expanded denominator).
    """
    if int(n) != n or n < 1:
        raise InputError(f"`n` must be a positive integer, got {n!r}.")
    a = float(pole)
    if not -1 < a < 1:
        raise InputError(f"`pole` must lie in (-1, 1) for a stable basis, got {pole!r}.")
    n = int(n)
    idx = range(0, n) if constant else range(1, n + 1)
    nden = n - 1 if constant else n
    den = polymul(*([[1.0, -a]] * nden)) if nden else np.ones(1)
    g = np.sqrt(1 - a * a)
    nums = []
    for i in idx:
        if i == 0:
            p = den.copy()
        else:
            p = polymul([0.0, g], *([[-a, 1.0]] * (i - 1)), *([[1.0, -a]] * (nden - i)))
        nums.append(p)
    L = max(len(p) for p in nums)
    nums = np.array([np.pad(p, (0, L - len(p))) for p in nums])
    return Structure(nums, den, 0, Ts, name=f"Laguerre n={n}, pole {a}", _laguerre=(a, bool(constant)))


def fixed(num_fixed, den_fixed, order, Ts=1.0):
    """Free FIR numerator of order ``order`` times a fixed factor ``num_fixed/den_fixed``.

    ``K(rho) = (rho_0 + ... + rho_order q^-order) num_fixed(q^-1) / den_fixed(q^-1)``.  Roots of
    ``den_fixed`` at 1 become integrators; other roots on the unit circle (e.g. ``1 + q^-1``, a pole
    at ``z = -1``) stay in the denominator (see the module docstring).  Complex-conjugate factors can
    be given as real polynomials, e.g. ``(1 - z q^-1)(1 - z* q^-1) = 1 - 2 Re(z) q^-1 + |z|^2 q^-2``.
    ``rho_i`` multiplies ``q^-i`` times the fixed factor.

    Parameters
    ----------
    num_fixed, den_fixed : array_like
        The fixed factor in q^-1 coefficients.
    order : int
        Order of the free numerator; the structure has ``order + 1`` parameters.
    Ts : float, optional
        Default sampling time of the controllers.

    Returns
    -------
    Structure
        The structure.

    Raises
    ------
    InputError
        If ``order`` is not a non-negative integer, or the fixed denominator has roots outside the
        unit circle.

    Notes
    -----
    The structure of ``K_1`` in T §2.5: a second-order free numerator times a fixed notch
    (zeros ``0.98 +- 0.15i``) over fixed poles ``0.95 +- 0.14i`` and ``0.7`` (twice).
    """
    if int(order) != order or order < 0:
        raise InputError(f"`order` must be a non-negative integer, got {order!r}.")
    nf = trim_q(np.asarray(num_fixed, dtype=float))
    df = trim_q(np.asarray(den_fixed, dtype=float))
    m = unit_root_multiplicity(df)
    dred = remove_unit_roots(df, m)
    n = int(order) + 1
    nums = np.array([np.convolve(np.eye(n)[i], nf) for i in range(n)])
    return Structure(nums, dred, m, Ts, name=f"fixed factor x FIR order {order}")


def pid(Ts, Tf=0.0, terms="pid"):
    """PID structure, linear in ``rho = [Kp, Ki, Kd]`` (the ones in ``terms``).

    ``K = Kp + Ki Ts / (1 - q^-1) + Kd (1 - q^-1) / (Tf + Ts - Tf q^-1)``: backward-Euler
    integral and a derivative filtered with time constant ``Tf`` (seconds).

    Parameters
    ----------
    Ts : float
        Sampling time (positive).
    Tf : float, optional
        Time constant of the derivative filter in seconds (non-negative).
    terms : str, optional
        Which terms, a combination of ``"p"``, ``"i"``, ``"d"`` (in the order P, I, D in ``rho``).

    Returns
    -------
    Structure
        The structure (with one integrator if ``"i"`` is in ``terms``).

    Raises
    ------
    InputError
        If ``Ts`` is not positive, ``Tf`` is negative or ``terms`` has other letters.

    Notes
    -----
    Not in T: T's examples use FIR, Laguerre and fixed-factor structures.  A PID is linear in its
    gains, so it fits (2.7); it serves the IFT comparison (B uses PID controllers).
    """
    if not np.isfinite(Ts) or Ts <= 0:
        raise InputError(f"`Ts` must be a positive sampling time, got {Ts!r}.")
    if Tf < 0:
        raise InputError(f"`Tf` must be non-negative, got {Tf!r}.")
    terms = terms.lower()
    if not terms or set(terms) - set("pid"):
        raise InputError(f"`terms` must be a combination of 'p', 'i', 'd', got {terms!r}.")
    dd = np.array([Tf + Ts, -Tf]) / (Tf + Ts)          # derivative filter denominator, normalised
    has_i = "i" in terms
    den = dd if "d" in terms else np.ones(1)
    one = [1.0, -1.0] if has_i else [1.0]              # (1 - q^-1)^n_int multiplies non-integral terms
    rows = []
    if "p" in terms:
        rows.append(polymul(one, den))
    if has_i:
        rows.append(Ts * den)
    if "d" in terms:
        rows.append(polymul(one, [1.0, -1.0]) / (Tf + Ts))
    L = max(len(p) for p in rows)
    nums = np.array([np.pad(p, (0, L - len(p))) for p in rows])
    return Structure(nums, den, 1 if has_i else 0, Ts, name=f"{terms.upper()} (Tf={Tf})")


def from_basis(basis, Ts=None, name=None):
    """Structure from a list of basis transfer functions ``[beta_0, beta_1, ...]``, in that order.

    ``K(rho) = rho_0 beta_0 + rho_1 beta_1 + ...`` with ``rho`` in the order of the list, as the VRFT libraries
    PythonVRFT (``control=[...]``) and pyvrft (``C=[[...]]``, one SISO channel) give their bases.  The basis functions
    may share a denominator or not: ddmrc builds their least common denominator (poles matched with multiplicity),
    takes its roots at 1 as integrators, and keeps other poles on the unit circle (such as PythonVRFT's ``z/(z+1)``)
    in the denominator.

    Parameters
    ----------
    basis : sequence
        The basis functions: discrete :class:`control.TransferFunction` (or anything
        :func:`ddmrc.systems.as_tf` accepts, e.g. ``(num, den)`` pairs of q^-1 coefficients),
        proper, with poles inside or on the unit circle, all with the same sampling time.
    Ts : float, optional
        Sampling time; default: that of the transfer functions (1.0 if none has one).
    name : str, optional
        Short description; default ``"basis of n functions"``.

    Returns
    -------
    Structure
        The structure, ``structure.basis(i)`` equal to ``basis[i]``.

    Raises
    ------
    InputError
        If the list is empty, a basis function is zero, not proper (not causal), has a pole outside the unit circle
        or another sampling time.
    InputTypeError
        If ``basis`` is not a sequence of systems.

    Notes
    -----
    The linear parameterisation of T (2.7)-(2.8), ``K = beta^T rho``, with the basis given as its list of transfer
    functions.  T §2.1 asks for stable basis functions (integrators allowed as in §3.2); poles on the unit circle
    other than 1 are not in T (PythonVRFT's unit test uses one).

    Examples
    --------
    >>> import control
    >>> s = from_basis([control.tf([1], [1, -1], 1), control.tf([1, 0], [1, -1], 1)])   # [1/(z-1), z/(z-1)]
    >>> s.n_params, s.n_int
    (2, 1)
    >>> qcoeffs(s.controller([-1.08, 1.2]))                 # -1.08/(z-1) + 1.2 z/(z-1)
    (array([ 1.2 , -1.08]), array([ 1., -1.]))
    """
    if isinstance(basis, (control.TransferFunction, control.StateSpace)) or not hasattr(basis, "__len__"):
        raise InputTypeError(f"`basis` must be a list of transfer functions, got {type(basis).__name__}; wrap a "
                             "single one in a list.")
    items = list(basis)
    if not items:
        raise InputError("`basis` is empty: give at least one basis function.")
    if Ts is None:
        dts = [b.dt for b in items if isinstance(b, control.LTI) and b.dt not in (None, True, False, 0)]
        Ts = float(dts[0]) if dts else 1.0
    elif not np.isfinite(Ts) or Ts <= 0:
        raise InputError(f"`Ts` must be a positive sampling time, got {Ts!r}.")
    nums, dens = [], []
    for i, b in enumerate(items):
        nm = f"basis[{i}]"
        try:
            bn, bd = qcoeffs(as_tf(b, Ts, nm))
        except InputError as exc:
            raise InputError(f"`{nm}`: {exc}") from None
        if not np.any(bn):
            raise InputError(f"`{nm}` is zero: a zero basis function leaves its parameter undetermined; drop it.")
        r = np.roots(bd) if bd.size > 1 else np.zeros(0)
        if np.any(np.abs(r) > 1 + _UNIT_TOL):
            raise InputError(f"`{nm}` has poles outside the unit circle ({np.round(r[np.abs(r) > 1], 4).tolist()}): "
                             "every controller that uses it would be unstable. Give basis functions with poles "
                             "inside or on the unit circle.")
        nums.append(bn)
        dens.append(bd)
    den = dens[0]
    for d in dens[1:]:
        if divides(d, den) is not None:
            continue
        den = d if divides(den, d) is not None else lcm(den, d)
    rows = []
    for i, (bn, bd) in enumerate(zip(nums, dens)):
        cof = divides(bd, den, tol=1e-7)
        if cof is None:                          # cannot happen for an exact LCM; guards against rounding
            raise InputError(f"could not put `basis[{i}]` over the common denominator {np.round(den, 6).tolist()}; "
                             "give the basis functions with a shared denominator.")
        rows.append(np.convolve(bn, cof))
    L = max(r.size for r in rows)
    mat = np.array([np.pad(r, (0, L - r.size)) for r in rows])
    m = unit_root_multiplicity(den)
    return Structure(mat, remove_unit_roots(den, m), m, Ts, name=name or f"basis of {len(items)} functions")

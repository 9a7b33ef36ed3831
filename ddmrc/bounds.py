"""Finite-data stability bounds (T §3.5): Theorems 3.6 and 3.7 and their convex designs.

The constraint ``|Delta-hat(e^{j w_k}, rho)| <= delta_N`` of (3.16) uses an *estimate* of
``Delta(rho) = Ms - K(rho)(1 - Ms)G``.  T §3.5 gives a ``delta_N`` below 1 that covers the
estimation errors, so that ``K(rho)`` stabilises ``G`` with probability ``p``.  Both theorems assume
that the impulse response ``d(k)`` of ``Delta`` satisfies ``|d(k)| <= A gamma^k`` (``gamma < 1``), that
the noise ``v = H_v e`` has ``Phi_v <= ||H_v||_inf^2 sigma^2`` and that the data are ``n_p`` periods of
``Np`` samples in periodic steady state (A5, A6):

* **Theorem 3.6** (spectral estimate (3.15) at the DFT lines)::

      delta_N = 1 - A gamma/(1 - gamma)^2 pi/Np - ||(1 - M)K(rho)||_inf c2,
      c2 = sqrt(-ln(1 - p) ||H_v||_inf^2 sigma^2 / (n_p Phi_r,min)).

  The second term bounds the error between the lines (A.2), the third the noise (A.3).
* **Theorem 3.7** (FIR model (3.31) of length ``Np``, the inverse DFT of ``Delta-hat`` at all ``Np``
  lines, constrained at *all* frequencies (3.32))::

      ||Delta-hat||_inf < delta_N = 1 - 2 A gamma^Np/(1 - gamma) - ||(1 - M)K(rho)||_inf c2.

  The second term bounds the aliasing of the impulse response into one period (A.6).

Both bounds depend on ``rho`` through ``||(1 - M)K(rho)||_inf``.  T: it "can be implemented using an
LMI and (3.16) remains convex".  The designs here minimise the correlation criterion (2.31)
subject to ``|Delta-hat| <= 1 - c1 - c2 t`` and ``t >= ||(1 - M)K(rho)||_inf``, the latter by the
bounded real lemma on a state-space realisation of ``(1 - M)K(rho)`` whose ``A, B`` are fixed and
whose ``C, D`` are affine in ``rho`` (:func:`km_realisation`, ``norm="lmi"``), or by sampling
``|(1 - M)K(rho)(e^{jw})| <= t`` on a grid (``norm="grid"``, a slight under-estimate of the norm).
Theorem 3.7's constraint ``||Delta-hat||_inf <= delta_N`` is imposed by the bounded real lemma on the
shift-register realisation of the FIR model (``hinf="lmi"``, an LMI of size ``Np + 1``), or, with the
same optimum at a fraction of the cost, by cutting planes on the semi-infinite set of frequency
constraints (``hinf="cutting-plane"``).

``A`` and ``gamma`` are "in general not known beforehand and might need to be verified a
posteriori": :func:`decay_fit` fits ``|d(k)| <= A gamma^k`` to an impulse response (the FIR estimate of
the designed ``Delta``, or the true one of a simulated plant, :func:`delta_impulse`), taking the noise
floor of the estimate (:func:`fir_noise_std`) into account.

Notes
-----
A PRBS of period ``Np`` excites the DC line ``Np + 1`` times less than the other lines
(:func:`ddmrc.signals.prbs`), so ``Phi_r,min`` over all ``Np`` lines, which T's theorems use, is
``1/Np`` and the noise term is ``sqrt(Np)`` times larger than at the other lines.  The designs
therefore take ``Phi_r,min`` over the lines they use: Theorem 3.6 on the default, well-excited lines
(:func:`ddmrc.stability.default_lines`, all but DC for a PRBS) with the grid term of the line next to
an unconstrained gap scaled by the width of the gap, and Theorem 3.7 either literally (``dc="data"``)
or with the DC line of the FIR model replaced by an interval derived from the first line
(``dc="robust"``, see :func:`design_theorem37`).  :func:`design_fir_hinf` imposes a fixed bound on the
FIR model at all frequencies ((3.32) without the finite-data terms).  Only open-loop periodic data
are supported (the error (3.6)).

T's probability ``p`` is per frequency: the noise error at *one* line is below the noise term with
probability ``p`` (A.3).  That it stays below at all lines at once, which the stability argument
needs, is not derived in T; a union bound over ``m`` lines would use ``1 - (1 - p)/m`` instead of
``p`` in :func:`noise_factor`.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from .data import Experiment
from .exceptions import InfeasibleError, InputError, InputTypeError, SolverError
from .plotting import new_axes, thesis_context
from .results import TuningResult
from .solve import brl_constraints, fir_brl_constraints, solve_fir_bound, solve_line_bound  # noqa: F401 (re-exported)
from .stability import periodic_constraint
from .structures import Structure
from .systems import check_model, hinfnorm, one_minus, polymul

__all__ = [
    "grid_error", "truncation_error", "noise_factor", "theorem36_delta_N", "theorem37_delta_N",
    "FiniteDataBound", "theorem36_bound", "theorem37_bound", "line_radii",
    "AffineStateSpace", "km_realisation", "km_hinfnorm", "fir_lmi_memory_bytes",
    "FIREstimate", "fir_estimate", "fir_hinfnorm", "fir_noise_std", "noise_variance", "input_spectrum",
    "delta_impulse", "delta_response", "derivative_bound", "tail_bound", "DecayFit", "decay_fit",
    "BoundDesign", "design_theorem36", "design_theorem37", "design_fir_hinf",
]


# --------------------------------------------------------------------------------------------
# argument checks
# --------------------------------------------------------------------------------------------

def _real(x, name, *, low=None, high=None, low_open=False, high_open=False, hint=""):
    if isinstance(x, (bool, np.bool_)):
        raise InputTypeError(f"`{name}` must be a real number, got {x!r}.")
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputTypeError(f"`{name}` must be a real number, got {type(x).__name__}.") from None
    if not np.isfinite(v):
        raise InputError(f"`{name}` must be finite, got {x!r}.")
    bad = ((low is not None and (v < low or (low_open and v == low)))
           or (high is not None and (v > high or (high_open and v == high))))
    if bad:
        if low is not None and high is not None:
            rng = "lie in " + ("(" if low_open else "[") + f"{low:g}, {high:g}" + (")" if high_open else "]")
        elif low is not None:
            rng = ("be > " if low_open else "be >= ") + f"{low:g}"
        else:
            rng = ("be < " if high_open else "be <= ") + f"{high:g}"
        raise InputError(f"`{name}` must {rng}, got {x!r}.{(' ' + hint) if hint else ''}")
    return v


def _integer(x, name, low=1):
    if isinstance(x, (bool, np.bool_)) or int(x) != x or x < low:
        raise InputError(f"`{name}` must be an integer >= {low}, got {x!r}.")
    return int(x)


def _decay(A, gamma):
    A = _real(A, "A", low=0.0, hint="A bounds |d(k)| <= A gamma^k.")
    gamma = _real(gamma, "gamma", low=0.0, high=1.0, high_open=True,
                  hint="Theorems 3.6 and 3.7 need gamma < 1 (an exponentially decaying impulse response).")
    return A, gamma


# --------------------------------------------------------------------------------------------
# the formulas of Theorems 3.6 and 3.7
# --------------------------------------------------------------------------------------------

def grid_error(A, gamma, Np):
    """Error between the DFT lines, Theorem 3.6 / (A.2): ``A gamma/(1 - gamma)^2 * pi/Np``.

    Parameters
    ----------
    A, gamma : float
        ``|d(k)| <= A gamma^k`` for the impulse response ``d`` of ``Delta`` (``A >= 0``, ``0 <= gamma < 1``).
    Np : int
        Period length (the lines are ``2 pi/Np`` apart).

    Returns
    -------
    float
        The bound ``c1`` of Theorem 3.6.

    Raises
    ------
    InputError
        If ``gamma`` is not in ``[0, 1)``, ``A`` is negative or ``Np`` is not a positive integer.

    Notes
    -----
    T Appendix A.2, "Error due to finite frequency grid": ``A gamma/(1 - gamma)^2 = sum_k k A gamma^k``
    bounds ``||d Delta(e^{jw})/dw||_inf`` and ``pi/Np`` is half the distance between two lines, so
    ``|max_k |Delta(e^{j w_k})| - delta| <= A gamma/(1 - gamma)^2 pi/Np``.

    Examples
    --------
    >>> round(grid_error(0.1, 0.5, 255), 6)
    0.002464
    """
    A, gamma = _decay(A, gamma)
    Np = _integer(Np, "Np")
    return A * gamma / (1.0 - gamma) ** 2 * np.pi / Np


def truncation_error(A, gamma, Np):
    """Aliasing error of the FIR model of length ``Np``, Theorem 3.7 / (A.6): ``2 A gamma^Np/(1 - gamma)``.

    Parameters
    ----------
    A, gamma : float
        ``|d(k)| <= A gamma^k`` for the impulse response ``d`` of ``Delta``.
    Np : int
        Length of the FIR model (the period).

    Returns
    -------
    float
        The bound ``c1`` of Theorem 3.7.

    Raises
    ------
    InputError
        If ``gamma`` is not in ``[0, 1)``, ``A`` is negative or ``Np`` is not a positive integer.

    Notes
    -----
    T (A.5)-(A.6): the FIR model of length ``Np`` estimates the periodic impulse response
    ``d_per(t) = d(t) + sum_{i >= 1} d(t + i Np)``, whose error against ``Delta`` at any frequency is at
    most ``2 sum_{t >= Np} |d(t)| <= 2 A gamma^Np/(1 - gamma)``.

    Examples
    --------
    >>> round(truncation_error(0.1, 0.5, 8), 6)
    0.001563
    """
    A, gamma = _decay(A, gamma)
    Np = _integer(Np, "Np")
    return 2.0 * A * gamma ** Np / (1.0 - gamma)


def noise_factor(p, sigma, Hv_inf, n_p, Phi_r_min):
    """Noise factor ``c2 = sqrt(-ln(1 - p) ||H_v||_inf^2 sigma^2 / (n_p Phi_r,min))`` of (A.3).

    The noise error at a line is below ``||(1 - M)K(rho)||_inf c2`` with probability ``p`` (Rayleigh
    distribution of the error of the ETFE, asymptotically in ``N``).

    Parameters
    ----------
    p : float
        Probability, in (0, 1).
    sigma : float
        Standard deviation of the white noise ``e`` driving ``v = H_v e``.
    Hv_inf : float
        ``||H_v||_inf`` (1 for white output noise).
    n_p : float
        Number of periods.
    Phi_r_min : float
        Smallest excitation spectrum ``Phi_r(w_k) = |R_k|^2/Np`` over the lines used.

    Returns
    -------
    float
        ``c2``.

    Raises
    ------
    InputError
        If an argument is out of range (``p`` outside (0, 1), a non-positive ``n_p`` or ``Phi_r_min``).

    Notes
    -----
    T Appendix A.2: the variance of the ETFE at a line is (A.1), bounded by (A.2); the error modulus
    is Rayleigh distributed, so it is below ``x`` of (A.3) with probability ``p``.  That bound holds per
    line; see the module notes for all lines at once.

    Examples
    --------
    >>> round(noise_factor(0.95, 0.5, 1.0, 4, 1.0), 4)
    0.4327
    """
    p = _real(p, "p", low=0.0, high=1.0, low_open=True, high_open=True, hint="p is a probability.")
    sigma = _real(sigma, "sigma", low=0.0)
    Hv_inf = _real(Hv_inf, "Hv_inf", low=0.0)
    n_p = _real(n_p, "n_p", low=0.0, low_open=True, hint="n_p is the number of periods.")
    Phi_r_min = _real(Phi_r_min, "Phi_r_min", low=0.0, low_open=True,
                      hint="Assumption A6: the excitation must have power at every line used.")
    return float(np.sqrt(-np.log1p(-p) * Hv_inf ** 2 * sigma ** 2 / (n_p * Phi_r_min)))


def theorem36_delta_N(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min, KM_inf):
    """``delta_N`` of Theorem 3.6 (spectral estimate at the DFT lines).

    ``delta_N = 1 - A gamma/(1-gamma)^2 pi/Np - KM_inf sqrt(-ln(1-p) Hv_inf^2 sigma^2/(n_p Phi_r_min))``
    with ``KM_inf = ||(1 - M)K(rho)||_inf``.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta`` (:func:`grid_error`).
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length.
    KM_inf : float
        ``||(1 - M)K(rho)||_inf`` of the controller to certify.

    Returns
    -------
    float
        The bound; may be negative, and then no controller can be certified with these data.

    Notes
    -----
    Theorem 3.6: ``K(rho)`` stabilises ``G`` with probability ``p`` if ``|Delta-hat(w_k)| < delta_N`` at
    every line ``k = 0..Np-1`` (proof in T Appendix A.2).

    Examples
    --------
    >>> d = theorem36_delta_N(0.01, 0.9, 0.95, 0.5, 1.0, 4, 255, 1.0, 1.0)
    >>> round(d, 4)
    0.5562
    """
    return theorem36_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min).delta_N(KM_inf)


def theorem37_delta_N(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min, KM_inf):
    """``delta_N`` of Theorem 3.7 (FIR model of length ``Np``, constrained at all frequencies).

    ``delta_N = 1 - 2 A gamma^Np/(1 - gamma) - KM_inf sqrt(-ln(1-p) Hv_inf^2 sigma^2/(n_p Phi_r_min))``.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta`` (:func:`truncation_error`).
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length (the length of the FIR model).
    KM_inf : float
        ``||(1 - M)K(rho)||_inf`` of the controller to certify.

    Returns
    -------
    float
        The bound; may be negative.

    Notes
    -----
    Theorem 3.7: ``K(rho)`` stabilises ``G`` with probability ``p`` if ``||Delta-hat||_inf < delta_N``
    for the FIR model (3.32) (proof in T Appendix A.3).  Tighter than Theorem 3.6, at the price of a
    constraint at all frequencies.

    Examples
    --------
    >>> d = theorem37_delta_N(0.01, 0.9, 0.95, 0.5, 1.0, 4, 255, 1.0, 1.0)
    >>> round(d, 4)
    0.5673
    """
    return theorem37_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min).delta_N(KM_inf)


@dataclass(frozen=True)
class FiniteDataBound:
    """``delta_N(rho) = 1 - c1 - c2 ||(1 - M)K(rho)||_inf`` of Theorem 3.6 or 3.7.

    Attributes
    ----------
    theorem : str
        ``"3.6"`` or ``"3.7"`` (``"(3.32)"`` for the fixed bound of :func:`design_fir_hinf`).
    c1 : float
        Grid error (3.6, (A.2)) or truncation error (3.7, (A.6)).
    c2 : float
        Noise factor (A.3), :func:`noise_factor`.
    params : dict
        The arguments the bound was computed from.

    Notes
    -----
    Both bounds of T §3.5 are affine in ``||(1 - M)K(rho)||_inf``, which T notes "can be implemented
    using an LMI and (3.16) remains convex"; the designs use ``c1`` and ``c2`` that way.
    """

    theorem: str
    c1: float
    c2: float
    params: dict = field(default_factory=dict)

    def delta_N(self, KM_inf):
        """The bound for ``||(1 - M)K(rho)||_inf = KM_inf``.

        Parameters
        ----------
        KM_inf : float
            ``||(1 - M)K(rho)||_inf`` (non-negative).

        Returns
        -------
        float
            ``1 - c1 - c2 KM_inf``.
        """
        KM_inf = _real(KM_inf, "KM_inf", low=0.0, hint="KM_inf is the norm ||(1 - M)K(rho)||_inf.")
        return 1.0 - self.c1 - self.c2 * KM_inf

    @property
    def max_KM(self):
        """Largest ``||(1 - M)K(rho)||_inf`` for which the bound is positive (``inf`` without noise)."""
        return np.inf if self.c2 == 0 else (1.0 - self.c1) / self.c2


def theorem36_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min):
    """:class:`FiniteDataBound` of Theorem 3.6: ``c1`` = :func:`grid_error`, ``c2`` = :func:`noise_factor`.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta``.
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length.

    Returns
    -------
    FiniteDataBound
        The two constants of the bound.

    Notes
    -----
    Theorem 3.6 of T §3.5, for the spectral estimate (3.15) at the DFT lines.
    """
    kw = dict(A=A, gamma=gamma, p=p, sigma=sigma, Hv_inf=Hv_inf, n_p=n_p, Np=Np, Phi_r_min=Phi_r_min)
    return FiniteDataBound("3.6", grid_error(A, gamma, Np), noise_factor(p, sigma, Hv_inf, n_p, Phi_r_min), kw)


def theorem37_bound(A, gamma, p, sigma, Hv_inf, n_p, Np, Phi_r_min):
    """:class:`FiniteDataBound` of Theorem 3.7: ``c1`` = :func:`truncation_error`, ``c2`` = :func:`noise_factor`.

    Parameters
    ----------
    A, gamma : float
        Decay of the impulse response of ``Delta``.
    p, sigma, Hv_inf, n_p, Phi_r_min : float
        As in :func:`noise_factor`.
    Np : int
        Period length (the length of the FIR model).

    Returns
    -------
    FiniteDataBound
        The two constants of the bound.

    Notes
    -----
    Theorem 3.7 of T §3.5, for the FIR model (3.31)-(3.32).
    """
    kw = dict(A=A, gamma=gamma, p=p, sigma=sigma, Hv_inf=Hv_inf, n_p=n_p, Np=Np, Phi_r_min=Phi_r_min)
    return FiniteDataBound("3.7", truncation_error(A, gamma, Np), noise_factor(p, sigma, Hv_inf, n_p, Phi_r_min),
                           kw)


def line_radii(lines, Np):
    """Half-widths of the frequency intervals that the constraint lines cover (rad/sample).

    Every frequency in ``[0, pi]`` is assigned to its nearest constraint line ``w_k = 2 pi k/Np``
    (or to the mirror line ``-w_k`` / ``2 pi - w_k``); the radius of line ``k`` is the largest
    distance of a frequency assigned to it.

    Parameters
    ----------
    lines : array_like of int
        DFT line indices in ``0..Np/2``.
    Np : int
        Period length.

    Returns
    -------
    ndarray
        One radius per (sorted, unique) line.

    Raises
    ------
    InputError
        If a line is out of range.

    Notes
    -----
    With all lines ``k = 0..floor((Np-1)/2)`` every radius is ``pi/Np`` (``Np`` odd), the half-distance
    of (A.2) in T's proof of Theorem 3.6.  Without the DC line, the lowest line covers ``[0, w_k]``
    and its radius is ``w_k``: the grid term of Theorem 3.6 doubles there.

    Examples
    --------
    >>> import numpy as np
    >>> np.round(line_radii([0, 1, 2], 5) / (np.pi / 5), 6)
    array([1., 1., 1.])
    >>> np.round(line_radii([1, 2], 5) / (np.pi / 5), 6)
    array([2., 1.])
    """
    Np = _integer(Np, "Np")
    k = np.unique(np.asarray(lines, dtype=int))
    if k.size == 0 or k.min() < 0 or 2 * k.max() > Np:
        raise InputError(f"`lines` must be DFT line indices in 0..{Np // 2}, got {np.asarray(lines).tolist()[:8]}.")
    w = 2 * np.pi * k / Np
    lo = np.concatenate([[-w[0]], w[:-1]])
    hi = np.concatenate([w[1:], [2 * np.pi - w[-1]]])
    return np.maximum(w - lo, hi - w) / 2.0


# --------------------------------------------------------------------------------------------
# state-space realisations and the bounded real lemma
# --------------------------------------------------------------------------------------------

@dataclass
class AffineStateSpace:
    """``x(t+1) = A x(t) + B u(t)``, ``y(t) = C(rho) x(t) + D(rho) u(t)``, with ``C, D`` affine in ``rho``.

    ``C(rho) = C0 + rho @ C1`` and ``D(rho) = D0 + rho @ D1``; ``A`` and ``B`` do not depend on ``rho``
    (controllable canonical form of a common denominator), so the bounded real lemma is an LMI in
    ``(P, rho, t)``.

    Attributes
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n,)
        Input vector.
    C0 : ndarray, shape (n,)
        Constant part of ``C(rho)``.
    C1 : ndarray, shape (n_params, n)
        Linear part of ``C(rho)``.
    D0 : float
        Constant part of ``D(rho)``.
    D1 : ndarray, shape (n_params,)
        Linear part of ``D(rho)``.
    Ts : float
        Sampling time.

    Notes
    -----
    The realisation of ``(1 - M)K(rho)`` (:func:`km_realisation`) through which the bounds of
    Theorems 3.6 and 3.7 depend on ``rho``; T §3.5 notes that the norm "can be implemented using an
    LMI".
    """

    A: np.ndarray
    B: np.ndarray
    C0: np.ndarray
    C1: np.ndarray
    D0: float
    D1: np.ndarray
    Ts: float = 1.0

    @property
    def n_states(self):
        """Number of states."""
        return self.A.shape[0]

    def C(self, rho):
        """``C(rho)``.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray, shape (n,)
            ``C0 + rho @ C1``.
        """
        return self.C0 + np.asarray(rho, dtype=float) @ self.C1

    def D(self, rho):
        """``D(rho)``.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        float
            ``D0 + rho @ D1``.
        """
        return float(self.D0 + np.asarray(rho, dtype=float) @ self.D1)

    def freqresp(self, w, rho):
        """Frequency response at ``w`` (rad/sample).

        Parameters
        ----------
        w : array_like
            Frequencies in rad/sample.
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray of complex
            ``D(rho) + C(rho) (e^{jw} I - A)^-1 B``.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return self.freqresp_basis(w) @ np.concatenate([[1.0], np.asarray(rho, dtype=float)])

    def freqresp_basis(self, w):
        """Responses of the offset ``(C0, D0)`` and of each ``(C1[i], D1[i])``.

        Parameters
        ----------
        w : array_like
            Frequencies in rad/sample.

        Returns
        -------
        ndarray of complex, shape (len(w), 1 + n_params)
            Column 0 the offset, column ``i + 1`` parameter ``i``.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        n = self.n_states
        z = np.exp(1j * w)
        Cs = np.vstack([self.C0, self.C1])
        Ds = np.concatenate([[self.D0], self.D1])
        if n == 0:
            return np.tile(Ds.astype(complex), (w.size, 1))
        # (zI - A)^-1 B for every z, batched
        X = np.linalg.solve(z[:, None, None] * np.eye(n)[None] - self.A[None], np.broadcast_to(self.B, (w.size, n))
                            [..., None].astype(complex))[..., 0]
        return X @ Cs.T + Ds[None, :]

    def ss(self, rho):
        """The system as a :class:`control.StateSpace`.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        control.StateSpace
            ``(A, B, C(rho), D(rho))`` with sampling time ``Ts``.
        """
        import control
        return control.ss(self.A, self.B.reshape(-1, 1), self.C(rho).reshape(1, -1), [[self.D(rho)]], self.Ts)


def _controllable_form(nums, den):
    """Controllable canonical form of ``nums[i](q^-1)/den(q^-1)`` (q^-1 coefficients, shared ``den``).

    Returns ``A, B, C, D`` with ``C`` of shape ``(len(nums), n)`` and ``D`` of shape ``(len(nums),)``.
    """
    den = np.trim_zeros(np.asarray(den, dtype=float), "b")
    nums = np.atleast_2d(np.asarray(nums, dtype=float))
    if den.size == 0 or den[0] == 0:
        raise InputError("the denominator must have a nonzero leading coefficient.")
    nums = nums / den[0]
    den = den / den[0]
    last = [np.flatnonzero(r)[-1] + 1 if np.any(r) else 1 for r in nums]
    n = max(den.size, max(last)) - 1
    a = np.pad(den, (0, n + 1 - den.size))
    b = np.zeros((nums.shape[0], n + 1))
    m = min(nums.shape[1], n + 1)
    b[:, :m] = nums[:, :m]
    A = np.zeros((n, n))
    if n:
        A[0, :] = -a[1:]
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros(n)
    if n:
        B[0] = 1.0
    D = b[:, 0].copy()
    C = b[:, 1:] - D[:, None] * a[None, 1:]
    return A, B, C, D


def km_realisation(structure, M, Ts=None):
    """State-space realisation of ``(1 - M) K(rho)``, affine in ``rho``.

    ``(1 - M)K(rho) = sum_i rho_i n_i(q^-1) P(q^-1) / (d(q^-1) den_M(q^-1))`` where ``n_i/d`` are the basis
    functions of ``structure`` and ``P`` is the numerator of ``1 - M`` with the structure's integrators
    cancelled exactly against its zeros at 1.  In controllable canonical form ``A, B`` come from the
    common denominator and ``C, D`` are linear in ``rho``.

    Parameters
    ----------
    structure : Structure
        The controller structure.
    M : control.TransferFunction
        The model ``Ms`` of the stability condition (``M`` for open-loop data, Lemma 3.1).
    Ts : float, optional
        Sampling time to check ``M`` against (default: the structure's).

    Returns
    -------
    AffineStateSpace
        The realisation.

    Raises
    ------
    InputError
        If ``1 - M`` has fewer zeros at 1 than the structure has integrators (``(1 - M)K`` unbounded).
    InputTypeError
        If ``structure`` is not a Structure.

    Notes
    -----
    The remark after Theorem 3.6: ``||(1 - M)K(rho)||_inf`` "can be implemented using an LMI"; with this
    realisation the bounded real lemma (:func:`ddmrc.solve.brl_constraints`) is that LMI.

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import structures
    >>> from ddmrc.plants import benchmarks as bm
    >>> ss = km_realisation(structures.integral(5), bm.flexible_reference(0.606))
    >>> ss.n_states
    7
    """
    if not isinstance(structure, Structure):
        raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
    Ts = structure.Ts if Ts is None else Ts
    mn, md = check_model(M, Ts, "M")
    onum, oden = one_minus(mn, md)
    fred = structure.reduce_filter(onum, "1 - M")
    den = polymul(oden, structure.den)
    nums = np.array([polymul(row, fred) for row in structure.nums])
    A, B, C, D = _controllable_form(nums, den)
    return AffineStateSpace(A, B, np.zeros(A.shape[0]), C, 0.0, D, float(Ts))


def km_hinfnorm(structure, M, rho, n=1 << 14):
    """``||(1 - M)K(rho)||_inf`` on a dense grid refined around the peak (:func:`ddmrc.systems.hinfnorm`).

    Parameters
    ----------
    structure : Structure
        The controller structure.
    M : control.TransferFunction
        The model ``Ms`` of the stability condition.
    rho : array_like
        Parameters.
    n : int, optional
        Grid size.

    Returns
    -------
    float
        The norm.

    Notes
    -----
    The factor of the noise term of Theorems 3.6 and 3.7 (the noise reaches ``eps_s`` through
    ``(1 - M)K(rho)``, (3.6)).
    """
    onum, oden = one_minus(*check_model(M, None, "M"))
    fred = structure.reduce_filter(onum, "1 - M")
    num = polymul(np.asarray(rho, dtype=float) @ structure.nums, fred)
    return hinfnorm((num, polymul(oden, structure.den)), n)[0]


def fir_lmi_memory_bytes(Np):
    """Memory of the dense KKT block an interior-point solver forms for :func:`ddmrc.solve.fir_brl_constraints`.

    Parameters
    ----------
    Np : int
        Length of the FIR model.

    Returns
    -------
    float
        ``8 d^2`` bytes with ``d = (Np + 1)(Np + 2)/2``, the number of entries of the cone of the
        ``(Np + 1) x (Np + 1)`` LMI (8.7 GB at ``Np = 255``).

    Notes
    -----
    T §3.5 warns that the FIR approach of Theorem 3.7 "leads to a large LMI, for which the
    computational load is considerable"; this is how large for Clarabel.

    Examples
    --------
    >>> round(fir_lmi_memory_bytes(255) / 1e9, 1)
    8.7
    """
    Np = _integer(Np, "Np")
    d = (Np + 1) * (Np + 2) / 2
    return 8.0 * d * d


# --------------------------------------------------------------------------------------------
# data: the FIR estimate (3.31), spectra, noise
# --------------------------------------------------------------------------------------------

def _check_data(experiment, name="experiment"):
    if not isinstance(experiment, Experiment):
        raise InputTypeError(f"`{name}` must be a ddmrc.Experiment, got {type(experiment).__name__}.")
    if not experiment.periodic:
        raise InputError(f"`{name}` must be periodic data (declare `period`): the bounds of T §3.5 assume a periodic "
                         "excitation in periodic steady state (A5, A6).")
    if experiment.closed_loop:
        raise InputError(f"`{name}` holds closed-loop data; the finite-data bounds are implemented for the open-loop "
                         "error (3.6) eps_s = Ms r - K(rho)(1 - Ms) y only.")


def input_spectrum(experiment):
    """Excitation spectrum ``Phi_r(w_k) = |R_k|^2/Np`` at all ``Np`` lines of one (averaged) period.

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data.

    Returns
    -------
    ndarray, shape (Np,)
        The spectrum (2.16).

    Notes
    -----
    ``Phi_r,min``, its minimum, enters the noise term of Theorems 3.6 and 3.7 (T defines it over the
    lines ``k = 0..Np-1``).
    """
    _check_data(experiment)
    R = experiment.dft["R"]
    return np.abs(R) ** 2 / experiment.period


def noise_variance(experiment):
    """Variance of the output noise from the scatter of the periods about their mean.

    ``sigma-hat^2 = sum_i sum_t (y_i(t) - y-bar(t))^2 / (Np (n_p - 1))``: unbiased for stationary noise
    on periodic data (the noise-free output is the same in every period).  For white noise it
    estimates ``sigma^2`` (``||H_v||_inf = 1``).

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data with at least 2 periods.

    Returns
    -------
    float
        ``sigma-hat^2``.

    Raises
    ------
    InputError
        With fewer than 2 periods.

    Notes
    -----
    Not in T, which takes ``sigma`` as a priori information in Theorems 3.6 and 3.7; an estimate from
    the data makes the resulting bound itself an estimate.
    """
    _check_data(experiment)
    if experiment.n_periods < 2:
        raise InputError("`experiment` has one period: the noise variance needs at least 2 periods to compare.")
    Y = experiment.y.reshape(-1, experiment.period)
    return float(np.sum((Y - Y.mean(axis=0)) ** 2) / (Y.size - Y.shape[1]))


@dataclass
class FIREstimate:
    """FIR estimate (3.31) of ``Delta(rho)``, affine in ``rho``: ``theta-hat(rho) = theta0 - Theta @ rho``.

    ``theta-hat`` is the inverse DFT of ``Delta-hat(e^{j w_k}, rho) = c_k - D_k rho`` at all ``Np`` lines
    (the deconvolution of ``R_{r eps_s}`` by ``R_r``), and ``Delta-hat(e^{jw}) = Gamma(e^{jw})^T theta-hat``
    (3.32) interpolates the line values.

    Attributes
    ----------
    theta0 : ndarray, shape (Np,)
        Constant part of ``theta-hat``.
    Theta : ndarray, shape (Np, n_params)
        Linear part of ``theta-hat``.
    c : ndarray, shape (Np,)
        ``Delta-hat`` at all lines ``k = 0..Np-1`` is ``c - D @ rho``.
    D : ndarray, shape (Np, n_params)
        Linear part of the line values.
    Np : int
        Length of the model (the period).
    Phi_r : ndarray, shape (Np,)
        Excitation spectrum at the lines.

    Notes
    -----
    T §3.5, "Implementation using finite impulse response model": the estimate is the time-domain
    equivalent of ``Delta-hat(e^{j w_k}, rho)``, with expectation ``d_per``.
    """

    theta0: np.ndarray
    Theta: np.ndarray
    c: np.ndarray
    D: np.ndarray
    Np: int
    Phi_r: np.ndarray

    def theta(self, rho, dc=None):
        """FIR coefficients at ``rho``.

        Parameters
        ----------
        rho : array_like
            Parameters.
        dc : float, optional
            A real number that replaces the DC line value ``Delta-hat(1)``.

        Returns
        -------
        ndarray, shape (Np,)
            ``theta-hat(rho)``.
        """
        th = self.theta0 - self.Theta @ np.asarray(rho, dtype=float)
        if dc is not None:
            th = th + (float(dc) - float(np.real(self.line_values(rho)[0]))) / self.Np
        return th

    def line_values(self, rho):
        """``Delta-hat(e^{j w_k}, rho)`` at all ``Np`` lines.

        Parameters
        ----------
        rho : array_like
            Parameters.

        Returns
        -------
        ndarray of complex, shape (Np,)
            ``c - D @ rho``.
        """
        return self.c - self.D @ np.asarray(rho, dtype=float)

    def freqresp(self, w, rho, dc=None):
        """``Delta-hat(e^{jw}, rho)`` of the FIR model (3.32) at ``w`` (rad/sample).

        Parameters
        ----------
        w : array_like
            Frequencies in rad/sample.
        rho : array_like
            Parameters.
        dc : float, optional
            Replacement DC line value, as in :meth:`theta`.

        Returns
        -------
        ndarray of complex
            ``Gamma(e^{jw})^T theta-hat``.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        return np.exp(-1j * np.outer(w, np.arange(self.Np))) @ self.theta(rho, dc)

    def hinfnorm(self, rho, dc=None):
        """``||Delta-hat||_inf`` of the FIR model, over all frequencies (:func:`fir_hinfnorm`).

        Parameters
        ----------
        rho : array_like
            Parameters.
        dc : float, optional
            Replacement DC line value, as in :meth:`theta`.

        Returns
        -------
        float
            The norm.
        """
        return fir_hinfnorm(self.theta(rho, dc))


def fir_hinfnorm(theta, oversample=32):
    """H-infinity norm of the FIR filter ``sum_t theta_t q^-t``.

    Parameters
    ----------
    theta : array_like
        FIR coefficients.
    oversample : int, optional
        The FFT grid has at least ``oversample * len(theta)`` points (and at least 4096).

    Returns
    -------
    float
        The norm, refined around the peak of the grid (a lower bound that is tight to the grid's
        resolution).

    Notes
    -----
    ``||Delta-hat||_inf`` of the FIR model (3.32), the quantity that Theorem 3.7 bounds.
    """
    theta = np.asarray(theta, dtype=float)
    n = max(1 << int(np.ceil(np.log2(oversample * theta.size))), 1 << 12)
    return hinfnorm((theta, np.ones(1)), n)[0]


def _all_lines(experiment, structure, Ms):
    """``(c, D)`` of ``Delta-hat`` at all ``Np`` lines (conjugate symmetry above ``Np/2``)."""
    Np = experiment.period
    R = experiment.dft["R"]
    if np.any(np.abs(R) <= 1e-8 * np.abs(R).max()):
        raise InputError("the FIR estimate (3.31) needs every DFT line excited (assumption A6; Psi Psi^T is "
                         "singular otherwise): the excitation has no power at the lines "
                         f"{np.flatnonzero(np.abs(R) <= 1e-8 * np.abs(R).max())[:6].tolist()}. Use a PRBS or a full "
                         "multisine.")
    k = np.arange(Np // 2 + 1)
    con = periodic_constraint(experiment, structure, Ms=Ms, frequencies=2 * np.pi * k / Np)
    c = np.empty(Np, dtype=complex)
    D = np.empty((Np, structure.n_params), dtype=complex)
    c[k] = con.c
    D[k] = con.D
    up = np.arange(Np // 2 + 1, Np)
    c[up] = np.conj(c[Np - up])
    D[up] = np.conj(D[Np - up])
    return c, D


def fir_estimate(experiment, structure, *, Ms):
    """FIR estimate (3.31) of ``Delta(rho) = Ms - K(rho)(1 - Ms)G`` of length ``Np``, affine in ``rho``.

    ``theta-hat = [Psi Psi^T]^-1 Psi eps_s`` with ``psi(t) = [r(t) .. r(t - Np + 1)]``; for periodic data
    it is the deconvolution of ``R_{r eps_s}`` by ``R_r``, i.e. the inverse DFT of
    ``Delta-hat(e^{j w_k}, rho)`` at all lines ``k = 0..Np-1``.  Computed from the DFT lines.

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data (every line excited).
    structure : Structure
        The controller structure.
    Ms : control.TransferFunction
        ``M`` for stable minimum-phase plants (Lemma 3.1).

    Returns
    -------
    FIREstimate
        The affine estimate.

    Raises
    ------
    InputError
        If ``Ms`` is missing, the data are not open-loop periodic data, or a DFT line is not excited
        (A6: ``Psi Psi^T`` is singular).
    InputTypeError
        If ``experiment`` or ``structure`` has the wrong type.

    Notes
    -----
    T §3.5: "the FIR estimate ``theta-hat`` is the deconvolution of ``R-hat_{r eps_s}(tau)`` and
    ``R_r(tau)``.  This is the inverse Fourier transform of ``Delta-hat(e^{-j w_k}, rho)``".

    Examples
    --------
    >>> import numpy as np
    >>> from ddmrc import plants, signals, structures
    >>> from ddmrc.plants import benchmarks as bm
    >>> G, M = bm.flexible_transmission(), bm.flexible_reference(0.606)
    >>> exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(5, 2), period=31)
    >>> fe = fir_estimate(exp, structures.integral(5), Ms=M)
    >>> fe.Theta.shape
    (31, 6)
    """
    _check_data(experiment)
    if not isinstance(structure, Structure):
        raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
    if Ms is None:
        raise InputError("`Ms` is required (Lemma 3.1: Ms = M for a stable minimum-phase plant).")
    c, D = _all_lines(experiment, structure, Ms)
    theta0 = np.real(np.fft.ifft(c))
    Theta = np.real(np.fft.ifft(D, axis=0))
    return FIREstimate(theta0, Theta, c, D, experiment.period, input_spectrum(experiment))


def fir_noise_std(experiment, structure, rho, *, Ms, dc="data", pooled=True):
    """Standard deviation of each coefficient of the FIR estimate (3.31) at ``rho``, from the periods.

    The estimate is the mean of the ``n_p`` one-period estimates; their scatter gives the noise
    level of the mean (``std / sqrt(n_p)``).  Below this floor ``|d(k)| <= A gamma^k`` cannot be
    verified from the data.  The noise of the line values is independent from line to line, so
    the covariance of ``theta-hat`` is circulant and every coefficient has the same variance: by
    default the variance is pooled over the coefficients (``(n_p - 1) Np`` degrees of freedom
    instead of ``n_p - 1``).

    Parameters
    ----------
    experiment : Experiment
        At least 2 periods.
    structure, rho, Ms
        The structure, the parameters and ``Ms``, as in :func:`fir_estimate`.
    dc : {"data", "line1"}
        ``"data"``: the FIR model of all lines (3.31); ``"line1"``: its DC line replaced by
        ``Re Delta-hat(e^{j w_1})`` (as :func:`design_theorem37` does with ``dc="robust"``).
    pooled : bool
        Pool the variance over the coefficients (default) or return one estimate per coefficient.

    Returns
    -------
    ndarray, shape (Np,)
        The standard deviations.

    Raises
    ------
    InputError
        With fewer than 2 periods or an unknown ``dc``.

    Notes
    -----
    The circulant covariance is that of T Appendix A.3 ("``[Psi Psi^T]`` and ``S_theta`` are circulant
    matrices").  The noise floor serves the a-posteriori check of ``A, gamma`` that T §3.5 asks for.
    """
    _check_data(experiment)
    if dc not in ("data", "line1"):
        raise InputError(f"`dc` must be 'data' or 'line1', got {dc!r}.")
    n_p, Np = experiment.n_periods, experiment.period
    if n_p < 2:
        raise InputError("`experiment` has one period: the scatter needs at least 2 periods.")
    th = []
    for i in range(n_p):
        sl = slice(i * Np, (i + 1) * Np)
        e = Experiment(experiment.r[sl], experiment.y[sl], Ts=experiment.Ts, period=Np)
        fe = fir_estimate(e, structure, Ms=Ms)
        th.append(fe.theta(rho, None if dc == "data" else float(np.real(fe.line_values(rho)[1]))))
    var = np.array(th).var(axis=0, ddof=1) / n_p
    if pooled:
        var = np.full(Np, var.mean())
    return np.sqrt(var)


# --------------------------------------------------------------------------------------------
# impulse responses and the decay constants A, gamma
# --------------------------------------------------------------------------------------------

def delta_impulse(Ms, G, K, n):
    """First ``n`` samples of the impulse response ``d(k)`` of the true ``Delta = Ms - K(1 - Ms)G``.

    For a simulated plant, to compare the a-posteriori estimate of ``A, gamma`` with the truth.

    Parameters
    ----------
    Ms : control.TransferFunction
        Model of the stability condition.
    G : control.TransferFunction
        The plant.
    K : control.TransferFunction
        The controller.
    n : int
        Number of samples.

    Returns
    -------
    ndarray, shape (n,)
        ``d(0..n-1)``.

    Raises
    ------
    InputError
        If ``Delta`` is unstable (then no ``A, gamma`` with ``gamma < 1`` exist).

    Notes
    -----
    ``d(k)`` is the impulse response of T §3.5's assumption ``|d(k)| <= A gamma^k``.
    """
    from scipy.signal import lfilter

    from .evaluation import delta_tf, stable_den
    n = _integer(n, "n")
    num, den = delta_tf(Ms, G, K)
    if not stable_den(den):
        raise InputError("Delta = Ms - K(1 - Ms)G is unstable for this controller: no A, gamma < 1 exist "
                         "(Condition 1 of Theorem 3.1 fails).")
    u = np.zeros(n)
    u[0] = 1.0
    return lfilter(num, den, u)


def delta_response(Ms, G, K, w):
    """Frequency response ``Delta(e^{jw}) = Ms - K(1 - Ms)G`` of the true ``Delta`` at ``w`` (rad/sample).

    Parameters
    ----------
    Ms : control.TransferFunction
        Model of the stability condition.
    G : control.TransferFunction
        The plant.
    K : control.TransferFunction
        The controller.
    w : array_like
        Frequencies in rad/sample.

    Returns
    -------
    ndarray of complex
        ``Delta(e^{jw})``, with the integrators of ``K`` cancelled exactly against the zeros of
        ``1 - Ms`` at 1.

    Notes
    -----
    ``Delta(rho)`` of Theorem 3.1, what ``Delta-hat`` of (3.15) or (3.32) estimates.
    """
    from .evaluation import delta_tf
    from .systems import freqresp
    return freqresp(delta_tf(Ms, G, K), np.asarray(w, dtype=float))


def derivative_bound(d):
    """``sum_k k |d(k)|``: a bound on ``||d Delta/dw||_inf`` from the impulse response itself.

    Parameters
    ----------
    d : array_like
        Impulse response ``d(0), d(1), ...``.

    Returns
    -------
    float
        The bound.

    Notes
    -----
    T Appendix A.2 bounds the derivative by ``A gamma/(1-gamma)^2``, which over-estimates this sum
    when ``|d(k)| <= A gamma^k``.
    """
    d = np.asarray(d, dtype=float)
    return float(np.sum(np.arange(d.size) * np.abs(d)))


def tail_bound(d, Np):
    """``2 sum_{k >= Np} |d(k)|``: the aliasing bound (A.6) before ``|d(k)| <= A gamma^k`` is used.

    Parameters
    ----------
    d : array_like
        Impulse response ``d(0), d(1), ...`` (long enough to cover the tail).
    Np : int
        Period length.

    Returns
    -------
    float
        The bound.

    Notes
    -----
    The middle term of T (A.6); :func:`truncation_error` is its right-hand side.
    """
    Np = _integer(Np, "Np")
    return float(2 * np.sum(np.abs(np.asarray(d, dtype=float)[Np:])))


@dataclass
class DecayFit:
    """``|d(k)| <= A gamma^k``, fitted by :func:`decay_fit`.

    Attributes
    ----------
    A, gamma : float
        The decay constants.
    objective : str
        ``"grid"`` (minimises :func:`grid_error`), ``"truncation"`` (minimises :func:`truncation_error`)
        or ``"fixed"`` (``gamma`` given).
    value : float
        The minimised term for ``Np`` (``nan`` without ``Np``).
    envelope : ndarray
        The values the fit bounds: ``|d(k)|``, less ``z * noise_std`` when a noise floor was given.
    verifiable : int
        Number of lags where the envelope is above zero (significantly nonzero coefficients).

    Notes
    -----
    The assumption of T §3.5 on the impulse response of ``Delta``, "verified a posteriori".
    """

    A: float
    gamma: float
    objective: str
    value: float
    envelope: np.ndarray
    verifiable: int

    def bound(self, k):
        """``A gamma^k``.

        Parameters
        ----------
        k : array_like
            Lags.

        Returns
        -------
        ndarray
            The envelope at ``k``.
        """
        return self.A * self.gamma ** np.asarray(k, dtype=float)

    def check(self, d, noise_std=0.0, z=None):
        """True if ``|d(k)| <= A gamma^k + z noise_std`` at every lag of ``d`` (a-posteriori check).

        Parameters
        ----------
        d : array_like
            Impulse response to check.
        noise_std : float or array_like, optional
            Standard deviation of each ``d(k)``.
        z : float, optional
            Number of standard deviations; ``None``: the two-sided normal quantile at a family-wise level
            of 5 % over the lags (Bonferroni), so that an estimate that satisfies the bound fails the check
            in at most 5 % of the noise realisations.

        Returns
        -------
        bool
            Whether every lag is within the bound.
        """
        d = np.abs(np.asarray(d, dtype=float))
        z = _bonferroni_z(d.size) if z is None else float(z)
        return bool(np.all(d <= self.bound(np.arange(d.size)) + z * np.asarray(noise_std) + 1e-15))


def _bonferroni_z(n, alpha=0.05):
    """Two-sided normal quantile at family-wise level ``alpha`` over ``n`` coefficients."""
    from scipy.stats import norm
    return float(norm.isf(alpha / (2 * max(int(n), 1))))


def decay_fit(d, *, Np=None, objective="grid", gamma=None, noise_std=None, z=None, gammas=None):
    """Fit ``|d(k)| <= A gamma^k`` to an impulse response (T §3.5: verify ``A, gamma`` a posteriori).

    For each ``gamma`` the smallest ``A`` is ``max_k e(k)/gamma^k`` with ``e(k)`` the envelope ``|d(k)|``
    (or ``max(|d(k)| - z noise_std(k), 0)`` for a noisy estimate such as the FIR estimate (3.31): only
    what stands out of the noise can be verified).  ``gamma`` is chosen on a grid to minimise the
    term the bound is used for.

    Parameters
    ----------
    d : array_like
        Impulse response ``d(0), d(1), ...`` (true, or estimated: ``theta-hat``).
    Np : int, optional
        Period; needed for ``objective="truncation"`` and to report ``value``.
    objective : {"grid", "truncation"}
        Minimise ``A gamma/(1-gamma)^2`` (Theorem 3.6) or ``2 A gamma^Np/(1-gamma)`` (Theorem 3.7).
    gamma : float, optional
        Fix ``gamma`` and return the smallest ``A``.
    noise_std : float or array_like, optional
        Standard deviation of each ``d(k)`` (e.g. :func:`fir_noise_std`).
    z : float, optional
        Number of standard deviations of the noise floor; default the two-sided normal quantile at
        a family-wise level of 5 % over the lags (Bonferroni: 3.66 for 255 lags), so that pure
        noise rarely passes for a coefficient.
    gammas : array_like, optional
        Grid of ``gamma`` values in (0, 1) (default: 4000 values, dense near 1).

    Returns
    -------
    DecayFit
        The fit.

    Raises
    ------
    InputError
        On an empty or non-finite ``d``, an unknown ``objective``, ``objective="truncation"`` without
        ``Np``, or values out of range.

    Notes
    -----
    A finite record says nothing about lags beyond it, and a noisy one nothing below its noise floor:
    the fit is a *consistency check*, not a proof (T §3.5: ``A`` and ``gamma`` "are in general not
    known beforehand and might need to be verified a posteriori").

    Examples
    --------
    >>> import numpy as np
    >>> f = decay_fit(0.5 * 0.8 ** np.arange(60), Np=60)
    >>> round(f.A, 3), round(f.gamma, 2)
    (0.5, 0.8)
    """
    d = np.abs(np.asarray(d, dtype=float).ravel())
    if d.size == 0 or not np.all(np.isfinite(d)):
        raise InputError("`d` must be a non-empty finite impulse response.")
    if objective not in ("grid", "truncation"):
        raise InputError(f"`objective` must be 'grid' (Theorem 3.6) or 'truncation' (Theorem 3.7), got {objective!r}.")
    if Np is not None:
        Np = _integer(Np, "Np")
    if objective == "truncation" and Np is None and gamma is None:
        raise InputError("`Np` is needed for objective='truncation' (the term 2 A gamma^Np/(1-gamma)).")
    env = d.copy()
    if noise_std is not None:
        ns = np.broadcast_to(np.asarray(noise_std, dtype=float), d.shape)
        if np.any(ns < 0) or not np.all(np.isfinite(ns)):
            raise InputError("`noise_std` must be finite and non-negative.")
        z = _bonferroni_z(d.size) if z is None else _real(z, "z", low=0.0)
        env = np.maximum(d - z * ns, 0.0)
    k = np.arange(d.size)
    verifiable = int(np.count_nonzero(env > 0))

    def term(A, g):
        if Np is None:
            return np.nan
        return (A * g / (1 - g) ** 2 * np.pi / Np) if objective == "grid" else 2 * A * g ** Np / (1 - g)

    if not np.any(env > 0):
        g = 0.0 if gamma is None else _real(gamma, "gamma", low=0.0, high=1.0, high_open=True)
        return DecayFit(0.0, g, "fixed" if gamma is not None else objective, 0.0 if Np else np.nan, env, 0)
    nz = env > 0
    if gamma is not None:
        g = _real(gamma, "gamma", low=0.0, high=1.0, low_open=True, high_open=True)
        A = float(np.max(env[nz] / g ** k[nz]))
        return DecayFit(A, g, "fixed", term(A, g), env, verifiable)
    if gammas is None:
        gammas = np.unique(np.concatenate([np.linspace(0.01, 0.9, 200), 1 - np.logspace(-4, -1, 3800)]))
    gammas = np.asarray(gammas, dtype=float)
    if np.any((gammas <= 0) | (gammas >= 1)):
        raise InputError("`gammas` must lie in (0, 1).")
    # log A(gamma) = max_k (log e(k) - k log gamma), for all gammas at once
    logA = np.max(np.log(env[nz])[None, :] - np.outer(np.log(gammas), k[nz]), axis=1)
    if objective == "grid":
        crit = logA + np.log(gammas) - 2 * np.log1p(-gammas)
    else:
        crit = logA + Np * np.log(gammas) - np.log1p(-gammas)
    i = int(np.argmin(crit))
    A, g = float(np.exp(logA[i])), float(gammas[i])
    return DecayFit(A, g, objective, term(A, g), env, verifiable)


# --------------------------------------------------------------------------------------------
# the convex designs
# --------------------------------------------------------------------------------------------

@dataclass(repr=False)
class BoundDesign(TuningResult):
    """Result of :func:`design_theorem36`, :func:`design_theorem37` or :func:`design_fir_hinf`: a :class:`TuningResult`.

    The fields of :class:`~ddmrc.results.TuningResult` with their meaning in these designs, and four more.

    Attributes
    ----------
    rho, controller, status, solve_time, structure, timings
        As in :class:`~ddmrc.results.TuningResult`.
    criterion : float
        Correlation criterion ``J_{N,l1}(rho)`` (2.31).
    delta_hat : float
        ``max_k |Delta-hat(e^{j w_k})|`` at the constraint lines.
    active : ndarray of bool
        Theorem 3.6: which constraint lines bind.  Theorem 3.7 and (3.32): one entry, whether the H-infinity
        constraint on the FIR model binds.
    frequencies : ndarray
        Constraint lines (rad/sample).
    Delta_hat : ndarray
        ``Delta-hat(e^{j w_k})`` at those lines.
    delta_N : float
        ``1 - c1 - c2 KM_inf``: the bound at the solution (for Theorem 3.6 at the lines with the
        largest grid term).
    method : str
        ``"Theorem 3.6"``, ``"Theorem 3.7"`` or ``"(3.32)"``.
    info : dict
        Design details (lines, ``Phi_r,min``, DC handling, FIR coefficients, ...).
    theorem : str
        ``"3.6"``, ``"3.7"`` or ``"(3.32)"``.
    bound : FiniteDataBound
        ``c1``, ``c2`` of the theorem.
    t : float
        The solver's bound ``t >= ||(1 - Ms)K(rho)||_inf`` (equal to it when a constraint is active;
        otherwise any feasible value is optimal and ``KM_inf`` is the one to read).
    KM_inf : float
        ``||(1 - Ms)K(rho)||_inf`` computed on a refined grid.
    fir_hinf : float or None
        ``||Delta-hat||_inf`` of the FIR model(s) (Theorem 3.7, (3.32)).

    Notes
    -----
    Stability is guaranteed with probability ``p`` (per line, see the module notes) by Theorem 3.6 or
    3.7 if the assumed ``A, gamma`` and ``sigma`` hold; ``delta_hat <= delta_N`` is what the solver
    enforced.
    """

    theorem: str = ""
    bound: FiniteDataBound = None
    t: float = float("nan")
    KM_inf: float = float("nan")
    fir_hinf: float = None

    def __repr__(self):
        rho = np.array2string(np.asarray(self.rho), precision=4, threshold=8)
        f = "" if self.fir_hinf is None else f", ||Delta-hat||_inf={self.fir_hinf:.4g}"
        return (f"BoundDesign(Theorem {self.theorem}: rho={rho}, delta_N={self.delta_N:.4g}, "
                f"delta_hat={self.delta_hat:.4g}{f}, ||(1-M)K||_inf={self.KM_inf:.4g}, status={self.status!r})")

    def plot(self, ax=None, Ts=None):
        """Plot ``|Delta-hat|`` against the bound the design enforced.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure if None.
        Ts : float, optional
            Sampling time for the frequency axis in rad/s; by default the controller's ``dt``.

        Returns
        -------
        matplotlib.axes.Axes
            The axes.

        Notes
        -----
        Theorem 3.6: ``|Delta-hat(e^{j w_k})|`` at the lines against ``1 - c1_k - c2 t`` (active lines
        circled).  Theorem 3.7 and (3.32): the FIR model(s) ``|Gamma^T theta-hat|`` (3.31) at every frequency,
        the estimate at the lines, and ``delta_N``.
        """
        with thesis_context():
            ax = new_axes(ax, figsize=(6, 3.2))
            Ts = Ts if Ts is not None else (getattr(self.controller, "dt", 1.0) or 1.0)
            w = self.frequencies / Ts
            mag = np.abs(self.Delta_hat)
            if self.theorem == "3.6":
                ax.semilogx(w, mag, "k.-", ms=3, lw=0.8, label=r"$|\hat\Delta(e^{j\omega_k})|$")
                ax.semilogx(w, 1 - self.info["c1_lines"] - self.bound.c2 * self.t, color="0.5", ls="--",
                            label="bound of Theorem 3.6")
                if self.active is not None and self.active.any():
                    ax.plot(w[self.active], mag[self.active], "o", mfc="none", ms=7, color="k", label="active")
            else:
                nfft = 1 << 14
                wf = 2 * np.pi * np.arange(1, nfft // 2 + 1) / nfft
                for j, th in enumerate(self.info.get("thetas", [])):
                    ax.semilogx(wf / Ts, np.abs(np.fft.fft(th, nfft))[1: nfft // 2 + 1], "k-", lw=0.8,
                                alpha=1.0 if j == 0 else 0.5, label="FIR model (3.31)" if j == 0 else None)
                ax.semilogx(w, mag, "k.", ms=3, label=r"$|\hat\Delta(e^{j\omega_k})|$ at the lines")
                ax.axhline(self.delta_N, color="0.5", ls="--", label=r"$\delta_N$")
            ax.set_xlabel("frequency [rad/s]")
            ax.set_ylabel("magnitude")
            ax.legend(frameon=False)
        return ax


def _infeasible_msg(what, bound, extra=""):
    return (f"no controller in the structure satisfies {what}: the finite-data bound delta_N = 1 - c1 - c2 "
            f"||(1-M)K(rho)||_inf with c1 = {bound.c1:.4g} and c2 = {bound.c2:.4g} is too small (it is negative for "
            f"||(1-M)K||_inf > {bound.max_KM:.4g}).{extra} Use more periods n_p (c2 ~ 1/sqrt(n_p)), a lower "
            "probability p, a better signal-to-noise ratio or a stronger excitation (larger Phi_r,min), a longer "
            "period Np, or check A and gamma; a reference model the plant cannot follow makes it infeasible too "
            "(T §3.6.1).")


def _setup(experiment, M, structure, l1, Ms, L, F, instruments):
    from .correlation import correlation_problem
    _check_data(experiment)
    if not isinstance(structure, Structure):
        raise InputTypeError(f"`structure` must be a ddmrc.structures.Structure, got {type(structure).__name__}.")
    ms = M if Ms is None else Ms
    prob, _, _ = correlation_problem(experiment, M, structure, l1=l1, F=F, instruments=instruments, L=L)
    km = km_realisation(structure, ms, experiment.Ts)
    return prob, km, ms


def _noise_args(A, gamma, p, sigma, Hv_inf):
    A, gamma = _decay(A, gamma)
    p = _real(p, "p", low=0.0, high=1.0, low_open=True, high_open=True, hint="p is a probability.")
    sigma = _real(sigma, "sigma", low=0.0, hint="sigma is the standard deviation of the output noise.")
    Hv_inf = _real(Hv_inf, "Hv_inf", low=0.0)
    return A, gamma, p, sigma, Hv_inf


def _check_norm(norm, n_grid):
    if norm not in ("lmi", "grid"):
        raise InputError(f"`norm` must be 'lmi' (bounded real lemma) or 'grid' (sampled), got {norm!r}.")
    if norm == "grid":
        _integer(n_grid, "n_grid", low=2)


def _result(theorem, structure, experiment, prob, rho, t, bound, ms, w, Dh, active, delta_N_fn, solve_time, timings,
            info, fir_hinf=None):
    KM = km_hinfnorm(structure, ms, rho)
    status = "optimal (constraints active)" if np.any(active) else "optimal"
    return BoundDesign(rho=rho, controller=structure.controller(rho, experiment.Ts), status=status,
                       criterion=prob.criterion(rho), delta_hat=float(np.max(np.abs(Dh))), active=np.asarray(active),
                       solve_time=solve_time, frequencies=w, Delta_hat=Dh, delta_N=float(delta_N_fn(KM)),
                       structure=structure, method="Theorem " + theorem if theorem[0] != "(" else theorem,
                       timings=timings, info=info, theorem=theorem, bound=bound, t=float(t), KM_inf=float(KM),
                       fir_hinf=fir_hinf)


def design_theorem36(experiment, M, structure, *, l1, A, gamma, p, sigma, Hv_inf=1.0, Ms=None, L="1-M", F=None,
                     instruments="two-sided", frequencies=None, norm="lmi", n_grid=1024, solver="CLARABEL",
                     solver_options=None, tol=1e-6):
    """CbT with the finite-data stability constraint of Theorem 3.6, solved as one convex problem.

    Minimises ``J_{N,l1}(rho)`` (2.31) subject to::

        |Delta-hat(e^{j w_k}, rho)| <= 1 - c1_k - c2 t   at the constraint lines,
        t >= ||(1 - Ms)K(rho)||_inf,

    with ``c2`` = :func:`noise_factor` (``Phi_r,min`` over the constraint lines) and
    ``c1_k = A gamma/(1-gamma)^2 r_k``, ``r_k`` = :func:`line_radii` (``pi/Np`` for T's full set of
    lines; the line next to the DC gap covers twice as much when DC is left out).

    Parameters
    ----------
    experiment : Experiment
        Open-loop periodic data.
    M : control.TransferFunction
        Reference model.
    structure : Structure
        The controller structure.
    l1 : int
        Instrument lags of the correlation criterion.
    A, gamma : float
        ``|d(k)| <= A gamma^k`` for the impulse response of ``Delta`` (assumed; check a posteriori
        with :func:`decay_fit`).
    p : float
        Probability of the guarantee.
    sigma : float
        Standard deviation of the white noise ``e`` (``v = H_v e``); a priori information.
    Hv_inf : float
        ``||H_v||_inf`` (1 for white output noise).
    Ms : control.TransferFunction, optional
        Model of the stability condition (default ``M``, Lemma 3.1).
    L, F, instruments
        As in :func:`ddmrc.cbt` (default ``L="1-M"``, as in T §3.6.2).
    frequencies : array_like, optional
        Constraint lines (rad/sample); default the well-excited lines
        (:func:`ddmrc.stability.default_lines`: for a PRBS all but DC).  T's theorem uses all lines
        ``k = 0..floor((Np-1)/2)``: pass ``ddmrc.systems.dft_frequencies(Np)``.
    norm : {"lmi", "grid"}
        ``t >= ||(1 - Ms)K(rho)||_inf`` by the bounded real lemma on :func:`km_realisation` (exact), or
        by ``|(1 - Ms)K(rho)(e^{jw})| <= t`` on ``n_grid`` frequencies in ``[0, pi]`` (slightly
        optimistic between the grid points).
    n_grid : int
        Number of frequencies of ``norm="grid"``.
    solver : str
        cvxpy solver (``"CLARABEL"`` or ``"SCS"``).
    solver_options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    tol : float
        A line is reported active within ``tol`` of its bound.

    Returns
    -------
    BoundDesign
        ``delta_N`` is the smallest line bound ``1 - max_k c1_k - c2 ||(1 - Ms)K(rho)||_inf``.

    Raises
    ------
    InfeasibleError
        When no controller meets the bound (e.g. ``c1 >= 1``, or the noise term leaves no room).
        When the LMI solve fails numerically, as interior-point solvers may on infeasible problems,
        the problem with the grid norm (a relaxation) is solved: if it is infeasible, so is the LMI
        problem.
    SolverError
        When the solver fails otherwise.

    Notes
    -----
    The design T §3.5 proposes after Theorem 3.6: (3.16) with the bound of the theorem, convex
    because ``||(1 - M)K(rho)||_inf`` enters through an LMI.
    """
    _check_norm(norm, n_grid)
    A, gamma, p, sigma, Hv_inf = _noise_args(A, gamma, p, sigma, Hv_inf)
    t_start = time.perf_counter()
    prob, km, ms = _setup(experiment, M, structure, l1, Ms, L, F, instruments)
    con = periodic_constraint(experiment, structure, Ms=ms, frequencies=frequencies)
    k = con.info["lines"]
    Np = experiment.period
    Phi = input_spectrum(experiment)
    bound = theorem36_bound(A, gamma, p, sigma, Hv_inf, experiment.n_periods, Np, float(Phi[k].min()))
    Lip = A * gamma / (1 - gamma) ** 2
    c1k = Lip * line_radii(k, Np)
    info = {"lines": k, "c1_lines": c1k, "Phi_r_min": float(Phi[k].min()), "norm": norm, "L": Lip}
    worst = int(k[np.argmax(c1k)])
    where = (f" The largest grid term, {np.max(c1k):.3g} at line k = {worst}"
             + (" (next to the unconstrained DC line, which doubles its radius)" if 0 not in k and worst == k.min()
                else "") + ",")
    if np.max(c1k) >= 1:
        raise InfeasibleError(_infeasible_msg("Theorem 3.6", bound, where + " leaves no bound for any controller."))
    t_build = time.perf_counter()
    msg = _infeasible_msg("the constraints of Theorem 3.6 at the lines", bound, where + " and the noise term")
    out = solve_line_bound(prob, con.c, con.D, 1 - c1k, bound.c2, km, norm=norm, n_grid=n_grid, solver=solver,
                           solver_options=solver_options, infeasible=msg)
    r, tv, st = out.rho, out.t, out.solve_time
    Dh = con.values(r)
    active = np.abs(Dh) >= (1 - c1k - bound.c2 * tv) * (1 - tol) - tol
    info.update(solver_status=out.status)
    timings = {"build": t_build - t_start, "solve": st, "total": time.perf_counter() - t_start}
    return _result("3.6", structure, experiment, prob, r, tv, bound, ms, con.w, Dh, active,
                   lambda KM: 1 - np.max(c1k) - bound.c2 * KM, st, timings, info)


def _fir_models(fe, dc, c2=0.0, half_width=0.0):
    """FIR models ``theta = a + B rho + e t``: T's (3.31) (``dc="data"``), the DC line replaced by
    ``Re Delta-hat_1`` (``"line1"``) or by the two ends of ``Re Delta-hat_1 +- (half_width + c2 t)`` (``"robust"``)."""
    Np = fe.Np
    if dc == "data":
        return [(fe.theta0, -fe.Theta, np.zeros(Np))]
    ones = np.ones(Np) / Np
    th0 = fe.theta0 - ones * np.real(fe.c[0])            # the DC line removed ...
    Th = -fe.Theta + np.outer(ones, np.real(fe.D[0]))
    s0, s1 = np.real(fe.c[1]), -np.real(fe.D[1])          # ... and replaced by s(rho) = Re Delta-hat_1
    if dc == "line1":
        return [(th0 + ones * s0, Th + np.outer(ones, s1), np.zeros(Np))]
    return [(th0 + ones * (s0 + sg * half_width), Th + np.outer(ones, s1), sg * c2 * ones) for sg in (1, -1)]


def _check_fir_args(dc, allowed, hinf, oversample, max_iter):
    if dc not in allowed:
        raise InputError(f"`dc` must be one of {', '.join(repr(a) for a in allowed)}, got {dc!r}.")
    if hinf not in ("lmi", "cutting-plane"):
        raise InputError(f"`hinf` must be 'lmi' (bounded real lemma) or 'cutting-plane', got {hinf!r}.")
    _integer(oversample, "oversample", low=2)
    _integer(max_iter, "max_iter", low=1)


def _fir_finish(theorem, experiment, structure, prob, ms, fe, models, out, bound, delta_fn, info, t_start, t_build):
    r, tv, sec = out.rho, out.t, out.solve_time
    thetas = [a + B @ r + e * (0.0 if np.isnan(tv) else tv) for a, B, e in models]
    fir_h = max(fir_hinfnorm(th) for th in thetas)
    kk = np.arange(1, (experiment.period - 1) // 2 + 1)
    w = 2 * np.pi * kk / experiment.period
    Dh = fe.line_values(r)[kk]
    dv = delta_fn(0.0 if np.isnan(tv) else tv)
    info.update(solver_status=out.status, iterations=out.iterations, thetas=thetas, fir=fe, n_cuts=out.n_cuts)
    timings = {"build": t_build - t_start, "solve": sec, "total": time.perf_counter() - t_start}
    return _result(theorem, structure, experiment, prob, r, tv, bound, ms, w, Dh,
                   np.array([fir_h >= dv * (1 - 1e-4) - 1e-6]), delta_fn, sec, timings, info,
                   fir_hinf=float(fir_h))


def _fir_solve(prob, Np, models, delta0, c2, km, norm, n_grid, hinf, solver, solver_options, tol, max_iter,
               oversample, max_memory, infeasible, theorem, dc):
    """:func:`ddmrc.solve.solve_fir_bound`, refused beforehand when the LMI would not fit in ``max_memory``."""
    if hinf == "lmi":
        need = len(models) * fir_lmi_memory_bytes(Np)
        if solver == "CLARABEL" and need > max_memory:
            raise SolverError(f"the bounded-real-lemma LMI of the FIR model has size {Np + 1} ({len(models)} of them); "
                              f"Clarabel would need about {need / 1e9:.1f} GB for its KKT system (limit "
                              f"{max_memory / 1e9:.1f} GB, `max_memory`). Use hinf='cutting-plane' (the same optimum "
                              "by second-order cones) or solver='SCS'.")
    if dc == "data":
        infeasible += (" The FIR model (3.31) uses the DC line, which a PRBS excites Np + 1 times less than the "
                       "others (Phi_r(0) = 1/Np): try dc='robust' (Theorem 3.7) or dc='line1'.")
    return solve_fir_bound(prob, Np, models, delta0, c2, km, norm=norm, n_grid=n_grid, hinf=hinf, solver=solver,
                           solver_options=solver_options, tol=tol, max_iter=max_iter, oversample=oversample,
                           infeasible=infeasible, what=f"the {theorem} design")


def design_theorem37(experiment, M, structure, *, l1, A, gamma, p, sigma, Hv_inf=1.0, Ms=None, L="1-M", F=None,
                     instruments="two-sided", dc="robust", hinf="cutting-plane", norm="lmi", n_grid=1024,
                     solver="CLARABEL", solver_options=None, tol=1e-6, max_iter=60, oversample=16, max_memory=6e9):
    """CbT with the finite-data stability constraint of Theorem 3.7 (FIR model, all frequencies).

    Minimises ``J_{N,l1}(rho)`` (2.31) subject to::

        ||Delta-hat(rho)||_inf <= 1 - c1 - c2 t,    t >= ||(1 - Ms)K(rho)||_inf,

    where ``Delta-hat(e^{jw}, rho) = Gamma(e^{jw})^T theta-hat(rho)`` is the FIR model (3.31)-(3.32) of
    length ``Np`` (:func:`fir_estimate`), ``c1`` = :func:`truncation_error` and ``c2`` = :func:`noise_factor`.

    Parameters
    ----------
    experiment, M, structure, l1, A, gamma, p, sigma, Hv_inf, Ms, L, F, instruments
        As in :func:`design_theorem36`.
    dc : {"robust", "data"}
        ``"data"``: the FIR model of all ``Np`` lines, as T defines it, with ``Phi_r,min`` over all
        lines.  For a PRBS ``Phi_r(0) = 1/Np``: the DC line is ``sqrt(Np)`` times noisier, and so is the
        noise term.  ``"robust"`` (default): the DC value of the FIR model is only known to lie in
        ``Re Delta-hat(e^{j w_1}) +- (c2 t + A gamma/(1-gamma)^2 w_1)`` (the noise at line 1 and the change
        of ``Delta`` over ``[0, w_1]``, ``w_1 = 2 pi/Np``); the constraint is imposed on the FIR models at
        both ends of the interval, which covers every value in it (the norm is convex in the DC
        value), and ``Phi_r,min`` is taken over the lines ``k != 0``.
    hinf : {"cutting-plane", "lmi"}
        ``"lmi"``: the bounded real lemma on the shift-register realisation of the FIR model
        (:func:`ddmrc.solve.fir_brl_constraints`), one LMI of size ``Np + 1`` per model (``O(Np^6)`` work for an
        interior-point solver).  ``"cutting-plane"`` (default): the same semi-infinite constraint
        ``|Delta-hat(e^{jw})| <= bound`` for all ``w``, imposed at a working set of frequencies (first the
        DFT lines) that grows by the violated local maxima of ``|Delta-hat|`` (found on an
        ``oversample * Np`` FFT grid and refined) until no frequency violates it by more than ``tol``
        (relative): the optimum of the LMI problem, by second-order cones.
    norm, n_grid
        ``t >= ||(1 - Ms)K(rho)||_inf``, as in :func:`design_theorem36`.
    solver : str
        cvxpy solver.  For the LMI ``"CLARABEL"`` (accurate; its dense KKT block needs about
        ``2 Np^4`` bytes) or ``"SCS"`` (first order).
    solver_options : dict, optional
        Passed to ``cvxpy.Problem.solve``.
    tol : float
        Relative tolerance of the cutting-plane scheme.
    max_iter : int
        Iterations of the cutting-plane scheme.
    oversample : int
        FFT oversampling of the frequency check of the cutting-plane scheme.
    max_memory : float
        With ``hinf="lmi"`` and Clarabel, refuse (:class:`~ddmrc.SolverError`) when the KKT system
        would need more bytes than this (:func:`fir_lmi_memory_bytes`).

    Returns
    -------
    BoundDesign
        ``fir_hinf`` holds ``||Delta-hat||_inf`` of the FIR model (the larger of the two with
        ``dc="robust"``), computed on a refined grid; ``info["thetas"]`` the FIR coefficients.

    Raises
    ------
    InfeasibleError
        When no controller meets the bound.
    SolverError
        When the solver fails or the cutting planes do not converge.

    Notes
    -----
    T's probability ``p`` is per frequency (the Rayleigh bound (A.3) at one line), and for the FIR
    model it relies on the asymptotic independence of the real and imaginary parts (T's remark after
    (A.8)).
    """
    _check_norm(norm, n_grid)
    _check_fir_args(dc, ("robust", "data"), hinf, oversample, max_iter)
    A, gamma, p, sigma, Hv_inf = _noise_args(A, gamma, p, sigma, Hv_inf)
    t_start = time.perf_counter()
    prob, km, ms = _setup(experiment, M, structure, l1, Ms, L, F, instruments)
    Np = experiment.period
    fe = fir_estimate(experiment, structure, Ms=ms)
    lines = np.arange(Np) if dc == "data" else np.arange(1, Np)
    bound = theorem37_bound(A, gamma, p, sigma, Hv_inf, experiment.n_periods, Np, float(fe.Phi_r[lines].min()))
    Lip = A * gamma / (1 - gamma) ** 2
    hw = Lip * 2 * np.pi / Np
    info = {"dc": dc, "hinf": hinf, "norm": norm, "Phi_r_min": float(fe.Phi_r[lines].min()), "L": Lip,
            "dc_half_width": hw if dc == "robust" else None}
    if bound.c1 >= 1:
        raise InfeasibleError(_infeasible_msg("Theorem 3.7", bound, f" Here the truncation term alone is "
                                              f"{bound.c1:.3g} >= 1."))
    models = _fir_models(fe, dc, bound.c2, hw)
    t_build = time.perf_counter()
    extra = (f" With dc='robust' the DC value is uncertain by +-(c2 t + {hw:.3g}) (A gamma/(1-gamma)^2 w_1), "
             "which the bound must also absorb at w = 0." if dc == "robust" else "")
    out = _fir_solve(prob, Np, models, 1 - bound.c1, bound.c2, km, norm, n_grid, hinf, solver, solver_options, tol,
                     max_iter, oversample, max_memory,
                     _infeasible_msg("||Delta-hat||_inf <= delta_N of Theorem 3.7 (FIR model)", bound, extra),
                     "3.7", dc)
    return _fir_finish("3.7", experiment, structure, prob, ms, fe, models, out, bound,
                       lambda KM: 1 - bound.c1 - bound.c2 * KM, info, t_start, t_build)


def design_fir_hinf(experiment, M, structure, *, l1, delta_N, Ms=None, L="1-M", F=None, instruments="two-sided",
                    dc="line1", hinf="cutting-plane", solver="CLARABEL", solver_options=None, tol=1e-6, max_iter=60,
                    oversample=16, max_memory=6e9):
    """CbT with ``||Delta-hat||_inf <= delta_N`` at *all* frequencies for the FIR model (3.31)-(3.32).

    A fixed bound, without the finite-data terms of Theorem 3.7 (:func:`design_theorem37`).

    Parameters
    ----------
    experiment, M, structure, l1, Ms, L, F, instruments
        As in :func:`design_theorem36`.
    delta_N : float
        Bound, in (0, 1].
    dc : {"line1", "data"}
        ``"data"``: T's model of all lines; ``"line1"`` (default): the DC line, which a PRBS hardly
        excites, replaced by ``Re Delta-hat(e^{j w_1})``.
    hinf, solver, solver_options, tol, max_iter, oversample, max_memory
        As in :func:`design_theorem37`.

    Returns
    -------
    BoundDesign
        With ``theorem="(3.32)"`` and ``bound.c1 = 1 - delta_N``, ``bound.c2 = 0``.

    Raises
    ------
    InfeasibleError
        When no controller satisfies the constraint.
    SolverError
        When the solver fails or the cutting planes do not converge.

    Notes
    -----
    T (3.32): "The constraint ``||Delta-hat||_inf < 1`` can be implemented using an LMI based on a
    state-space representation of the FIR model ([8], chapter 2, bounded real lemma)".
    """
    _check_fir_args(dc, ("line1", "data"), hinf, oversample, max_iter)
    delta_N = _real(delta_N, "delta_N", low=0.0, high=1.0, low_open=True, hint="Theorem 3.1 needs delta_N <= 1.")
    t_start = time.perf_counter()
    prob, _, ms = _setup(experiment, M, structure, l1, Ms, L, F, instruments)
    fe = fir_estimate(experiment, structure, Ms=ms)
    models = _fir_models(fe, dc)
    bound = FiniteDataBound("(3.32)", 1 - delta_N, 0.0, {"delta_N": delta_N})
    t_build = time.perf_counter()
    out = _fir_solve(prob, experiment.period, models, delta_N, 0.0, None, "lmi", 256, hinf, solver, solver_options,
                     tol, max_iter, oversample, max_memory,
                     f"no controller in the structure satisfies ||Delta-hat||_inf <= {delta_N:.4g} for the FIR model "
                     "(3.32): reconsider the reference model (T §3.6.1) or delta_N.", "(3.32)", dc)
    return _fir_finish("(3.32)", experiment, structure, prob, ms, fe, models, out, bound, lambda KM: delta_N,
                       {"dc": dc, "hinf": hinf}, t_start, t_build)

"""State-space realisations affine in ``rho``: ``(1 - Ms)K(rho)`` for the bounded real lemma (T §3.5)."""

from dataclasses import dataclass

import control
import numpy as np

from ..exceptions import InputError, InputTypeError
from ..structures import Structure
from ..systems import check_model, hinfnorm, one_minus, polymul
from .checks import integer_number

__all__ = ["AffineStateSpace", "km_realisation", "km_hinfnorm", "fir_lmi_memory_bytes"]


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
    Np = integer_number(Np, "Np")
    d = (Np + 1) * (Np + 2) / 2
    return 8.0 * d * d

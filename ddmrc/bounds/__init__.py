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

The package's modules: :mod:`~ddmrc.bounds.theorems` (the formulas of Theorems 3.6 and 3.7),
:mod:`~ddmrc.bounds.realisation` (``(1 - Ms)K(rho)`` affine in ``rho``, for the bounded real lemma),
:mod:`~ddmrc.bounds.fir` (the FIR estimate (3.31), input spectrum, noise), :mod:`~ddmrc.bounds.decay`
(impulse responses and ``A, gamma``), :mod:`~ddmrc.bounds.designs` (the convex designs, solved by
:mod:`ddmrc.solve`) and :mod:`~ddmrc.bounds.checks` (argument checks).  Every public name is importable
from ``ddmrc.bounds``.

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

from ..solve import brl_constraints, fir_brl_constraints  # noqa: F401 (ddmrc.bounds.brl_constraints keeps working)
from . import checks, decay, designs, fir, realisation, theorems  # noqa: F401 (the submodules, as attributes)
from .decay import DecayFit, decay_fit, delta_impulse, delta_response, derivative_bound, tail_bound
from .designs import BoundDesign, design_fir_hinf, design_theorem36, design_theorem37
from .fir import FIREstimate, fir_estimate, fir_hinfnorm, fir_noise_std, input_spectrum, noise_variance
from .realisation import AffineStateSpace, fir_lmi_memory_bytes, km_hinfnorm, km_realisation
from .theorems import (
                       FiniteDataBound,
                       grid_error,
                       line_radii,
                       noise_factor,
                       theorem36_bound,
                       theorem36_delta_N,
                       theorem37_bound,
                       theorem37_delta_N,
                       truncation_error,
)

__all__ = [
    "grid_error", "truncation_error", "noise_factor", "theorem36_delta_N", "theorem37_delta_N",
    "FiniteDataBound", "theorem36_bound", "theorem37_bound", "line_radii",
    "AffineStateSpace", "km_realisation", "km_hinfnorm", "fir_lmi_memory_bytes",
    "FIREstimate", "fir_estimate", "fir_hinfnorm", "fir_noise_std", "noise_variance", "input_spectrum",
    "delta_impulse", "delta_response", "derivative_bound", "tail_bound", "DecayFit", "decay_fit",
    "BoundDesign", "design_theorem36", "design_theorem37", "design_fir_hinf",
]



"""Prediction-error identification: Box-Jenkins models, and controller identification (T §2.3, §5.1.1, §5.1.3).

Three estimators share one Gauss-Newton engine (:func:`scipy.optimize.least_squares`, trust-region
reflective, analytic Jacobian):

* :func:`box_jenkins` fits ``y = B/F q^-nk u + C/D e`` (monic ``F``, ``C``, ``D``);
* :func:`pem` identifies the controller on the scheme of T Fig 2.4 (open-loop data, ``F = 1``,
  ``L = 1 - M``): ``s(t) = K(rho) y_c(t) + H e(t)`` with ``s = (1 - M) M r`` and
  ``y_c = (1 - M)^2 y``, either with an independent noise model ``H = C/D`` (the Box-Jenkins
  structure of T Table 5.1) or with T's tailor-made ``H = K(rho) C/D`` ((2.22));
* :func:`inverse_controller` identifies ``K^{-1}(rho)`` from the noise-free ``s`` to the noisy
  ``y_c`` (T §5.1.3, "Inv", error (5.10)).

The engine
----------
Every model is ``y = w(theta) + (C/D) e`` with a "plant part" ``w`` and a free monic ARMA noise
model, so the prediction error is ``eps = (D/C)(y - w)`` and its gradient needs only filtering:
``d eps/d theta = -(D/C) dw/d theta``, ``d eps/d c_i = -(1/C) eps(t-i)``,
``d eps/d d_i = (1/C)(y - w)(t-i)``.  For the Box-Jenkins plant part ``w = B/F u`` two filterings
(``D/(CF) u`` and ``D/(CF) w``) give all the ``b`` and ``f`` columns as shifts; for ``pem`` the
regressors ``phi = beta y_c`` are filtered once by ``D/C``; for ``K^{-1}`` one filtering by
``D/(C N(rho))`` and the FIR numerators of the structure.  A Jacobian thus costs a handful of
``lfilter`` passes, O(N n).  Stability of ``F``, ``C``, ``D`` (and of ``K^{-1}``, whose poles
are the zeros of ``K``) is enforced by *rejecting* trial steps that leave the unit disc: the
residual is then ``inf`` and the trust region shrinks (scipy's ``trf`` does this for non-finite
residuals).  The fit starts from a consistent linear estimate:

* ``box_jenkins``: ARX least squares, then two instrumental-variable passes with instruments from
  the simulated noise-free output (consistent for ``B/F`` whatever the noise); the noise model
  from the residual ``y - B/F u`` by Hannan-Rissanen (a high-order AR gives the innovations,
  then one linear regression gives ``C`` and ``D``);
* ``pem`` and ``inverse_controller``: CbT (T (2.31), instruments ``r`` lagged, consistent) or the
  least squares (2.23), with the noise model from their residual as above.

Box-Jenkins: ddmrc's implementation against sippy-unipi
-------------------------------------------------------
``sippy-unipi`` 1.0.1 installs here from the package index, with ``casadi`` 3.8.2 (IPOPT),
``sympy`` and ``tf2ss`` (evaluated from a scratch directory; it is not a ddmrc dependency).  Its
Box-Jenkins fit is a multiple-shooting NLP: the model output and the two auxiliary signals are
``3 N`` extra variables tied by ``3 N`` equality constraints, built symbolically (CasADi SX) sample
by sample, started from zero coefficients, all variables boxed to ``[-100, 100]``; stability is
an option (an infinity-norm bound on the companion matrices), off by default.  Compared by
``benchmarks/bench_identification.py`` (results in ``benchmarks/RESULTS.md``) on simulated
Box-Jenkins data, ``B = 0.6 q^-1 + 0.3 q^-2``, ``F = 1 - 1.3 q^-1 + 0.6 q^-2``,
``C = 1 + 0.5 q^-1``, ``D = 1 - 0.85 q^-1``, white unit ``u``, ``std(e) = 0.3``, on the 2-core
Xeon (load 1-2.3), whole calls:

========================================================  =====================  ============
                                                          ddmrc ``box_jenkins``  sippy ``BJ``
========================================================  =====================  ============
one fit, N = 500 [s]                                      0.0038                 0.25
one fit, N = 2000 [s]                                     0.0041                 1.17
200 fits, N = 500, new u and e each: median time [s]      0.0051                 0.26
solver converged                                          200/200                200/200
RMS parameter error                                       0.0243                 0.0245
fits with a parameter error > 0.2                         0                      0
========================================================  =====================  ============

Both programs find the same estimates up to a fraction of their statistical error (largest
parameter difference per fit: median 0.005, at most 0.06, against standard deviations of
0.013-0.044).  Scored by the zero-initial-state prediction-error loss, sippy's estimate is never
better than ddmrc's (higher by a median 9e-5 relative, at most 1e-2): it minimises a slightly
different criterion (predictions from the first ``max-order`` samples on, rescaled data) to
IPOPT's tolerance.  The empirical standard deviations of ddmrc's estimates match the asymptotic
ones it reports (``BJResult.cov``) within 12 %.  ddmrc therefore keeps its own implementation:
as accurate, as robust on this problem (no failure in 200 fits; it starts from a consistent IV
estimate instead of zero), 50-290 times faster, and without the CasADi/IPOPT dependency.

References: T (2.18)-(2.23) and §5.1; L. Ljung, *System Identification*, 2nd ed., §7.4 and
§10.2 (prediction-error methods, Gauss-Newton); E. J. Hannan and J. Rissanen, Biometrika 69,
1982 (the ARMA initialisation).
"""

from .controllers import inverse_controller, pem
from .plant_models import BJResult, box_jenkins, oe

__all__ = ["BJResult", "box_jenkins", "oe", "pem", "inverse_controller"]

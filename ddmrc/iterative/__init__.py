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

The modules of the subpackage, in the order of the data line:

* ``parameterisations``: :class:`Rational`, :class:`RationalMap` (controllers affine or smooth in ``rho``);
* ``runner``: the closed-loop experiments on a plant (``Runner``; every experiment is counted);
* ``gradient``: the gradient filters ``(1/C) dC/drho`` and the admissibility of an iterate;
* ``inputs``: the checks of the arguments shared by the entry points;
* ``descent``: the descent loop shared by every scheme (criterion, Gauss-Newton, BFGS, step halving);
* ``tuning``: :func:`ift` and :func:`ift2`; ``hfs_scheme``: :func:`hfs`; ``masks``: the time weights;
* ``evaluate``: :func:`response`, :func:`criterion`, :func:`gradient_estimate`;
* ``optima``: :func:`known_plant_optimum`, :func:`model_reference_optimum`;
* ``results``: :class:`IFTResult`, :class:`IFTIteration`, :class:`HFSResult`;
* ``plants``: the plants of B that the book's IFT notebooks share (:class:`Bindi3`, :func:`robot_joint`, B's PID).
"""

from .evaluate import criterion, gradient_estimate, response
from .hfs_scheme import hfs
from .masks import decreasing_mask, mask
from .optima import known_plant_optimum, model_reference_optimum
from .parameterisations import Rational, RationalMap
from .plants import Bindi3, pid_gains, pid_parameters, robot_joint, tustin_pid, zoh
from .results import HFSResult, IFTIteration, IFTResult
from .tuning import ift, ift2

__all__ = ["ift", "ift2", "hfs", "IFTResult", "IFTIteration", "HFSResult", "Rational", "RationalMap", "mask",
           "decreasing_mask", "gradient_estimate", "criterion", "response", "known_plant_optimum",
           "model_reference_optimum", "Bindi3", "robot_joint", "tustin_pid", "pid_parameters", "pid_gains", "zoh"]

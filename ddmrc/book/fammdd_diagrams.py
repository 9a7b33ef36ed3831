r"""Diagrams of the FAMMDD robot (T Fig 2.6, 2.7, 2.8), drawn from code.

* :func:`schematic`: top view of the five-bar with the angles ``alpha1``, ``alpha2``, ``alpha`` and the
  wrist distance ``l`` (T Fig 2.6, a line drawing from the model's kinematics);
* :func:`change_of_variables`: the controlled variables as implemented on the robot (T Fig 2.7):
  ``u_m1 = u_k1 + u_k2``, ``u_m2 = u_k1 - u_k2`` into the motors, ``alpha = (alpha1 + alpha2)/2`` and
  ``l~ = (alpha1 - alpha2)/2`` out of the encoders;
* :func:`tuning_setup`: the closed-loop setup used for controller tuning (T Fig 2.8): ``K_alpha`` on
  ``alpha_d - alpha``, the excitation ``r`` added at its output, ``K_l~`` holding ``l~``.

The block diagrams use the drawing helper of :mod:`ddmrc.book.diagrams` (schemdraw, thesis style) and are
returned as matplotlib figures made without pyplot.

Examples
--------
>>> from ddmrc.book import fammdd_diagrams as fd
>>> fig = fd.change_of_variables()
>>> {"$u_{k1}$", "$u_{m2}$", r"$\tilde\ell$"} <= {t.get_text() for t in fig.axes[0].texts}
True
"""

import numpy as np
import schemdraw.dsp as dsp
from matplotlib.patches import Arc, Circle

from ..plants.fammdd import FammddParameters, five_bar
from .diagrams import DiagramFigure, Sketch

__all__ = ["schematic", "change_of_variables", "tuning_setup"]


def change_of_variables(ax=None):
    r"""T Fig 2.7: controlled variables as implemented on the FAMMDD.

    Inputs ``u_k1``, ``u_k2`` (the outputs of the ``alpha`` and ``l~`` controllers) give the motor inputs
    ``u_m1 = u_k1 + u_k2`` and ``u_m2 = u_k1 - u_k2``; the measured motor angles give
    ``alpha = (alpha1 + alpha2)/2`` and ``l~ = (alpha1 - alpha2)/2``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        The block diagram.

    Notes
    -----
    T §2.5, Fig. 2.7: the two motors are driven through this change of variables, so that ``alpha``
    (the rotation of the arm) and ``l~`` (a function of the wrist distance) are controlled separately.
    """
    sk = Sketch()
    yt, yb = 0.0, -2.0
    sk.source((0, yt), "$u_{k1}$")
    sk.source((0, yb), "$u_{k2}$")
    a = sk.dot((0.7, yt))
    b = sk.dot((1.1, yb))
    s1 = sk.sum(2.4, yt, W="+", S="+")
    s2 = sk.sum(2.4, yb, W="-", N="+")
    sk.wire((0, yt), s1.W)
    sk.wire((0, yb), s2.W)
    # cross connections: u_k1 down to the second junction, u_k2 up to the first
    sk.wire(a, (a[0], -1.1), (s2.x, -1.1), s2.N)
    sk.wire(b, (b[0], -0.9), (s1.x, -0.9), s1.S)
    px = 5.0
    sk.d.add(dsp.Box(w=2.0, h=2.8).anchor("center").at((px, -1.0)).label("FAMMDD"))
    sk.wire(s1.E, (px - 1.0, yt))
    sk.wire(s2.E, (px - 1.0, yb))
    sk.signal((3.3, yt), "$u_{m1}$")
    sk.signal((3.3, yb), "$u_{m2}$")
    c = sk.dot((6.7, yt))
    d = sk.dot((7.1, yb))
    sk.wire((px + 1.0, yt), c, arrow=False)
    sk.wire((px + 1.0, yb), d, arrow=False)
    sk.signal((6.35, yt), r"$\alpha_1$")
    sk.signal((6.35, yb), r"$\alpha_2$")
    t1 = sk.sum(8.4, yt, W="+", S="+")
    t2 = sk.sum(8.4, yb, W="-", N="+")
    sk.wire(c, t1.W)
    sk.wire(d, t2.W)
    sk.wire(c, (c[0], -1.1), (t2.x, -1.1), t2.N)
    sk.wire(d, (d[0], -0.9), (t1.x, -0.9), t1.S)
    g1 = sk.block(9.8, yt, r"$\frac{1}{2}$")
    g2 = sk.block(9.8, yb, r"$\frac{1}{2}$")
    sk.wire(t1.E, g1.W)
    sk.wire(t2.E, g2.W)
    sk.wire(g1.E, (g1.E[0] + 0.9, yt))
    sk.wire(g2.E, (g2.E[0] + 0.9, yb))
    sk.text(g1.E[0] + 1.0, yt, r"$\alpha$", ha="left")
    sk.text(g2.E[0] + 1.0, yb, r"$\tilde\ell$", ha="left")
    return sk.finish(ax)


def tuning_setup(ax=None):
    r"""T Fig 2.8: closed-loop setup used for controller tuning.

    ``u1 = K_alpha (alpha_d - alpha)``, ``u2 = u_k1 = u1 + r`` (the excitation is added at the controller
    output, as in T Fig 2.2); ``u_k2 = K_l~ (l~_ref - l~)``; the block "FAMMDD" includes the change of
    variables of T Fig 2.7.  The recorded signals are ``r``, ``u1``, ``u2`` and ``alpha``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        The block diagram.

    Notes
    -----
    T §2.5, Fig. 2.8: the closed-loop scheme of Fig. 2.2 with the initial controller ``K_alpha`` and a
    reference ``alpha_d``; the data of the closed-loop error (2.11).
    """
    sk = Sketch()
    y1, y2 = 0.0, -2.2
    sk.source((0, y1), r"$\alpha_d$")
    se = sk.sum(1.0, y1, W="+", N="-")
    sk.wire((0, y1), se.W)
    k = sk.block(2.5, y1, r"$K_\alpha$")
    sk.wire(se.E, k.W)
    sr = sk.sum(4.4, y1, W="+", N="+")
    sk.wire(k.E, sr.W)
    sk.signal((3.55, y1), "$u_1$")
    sk.wire((4.4, 1.1), sr.N)
    sk.text(4.4, 1.2, "$r$", va="bottom")
    px = 8.0
    sk.d.add(dsp.Box(w=2.2, h=3.0).anchor("center").at((px, (y1 + y2) / 2)).label("FAMMDD\n(Fig. 2.7)"))
    sk.wire(sr.E, (px - 1.1, y1))
    sk.signal((5.75, y1), r"$u_2 = u_{k1}$")
    ya = sk.dot((10.0, y1))
    sk.wire((px + 1.1, y1), (10.9, y1))
    sk.text(11.0, y1, r"$\alpha$", ha="left")
    sk.wire(ya, (ya[0], 1.8), (se.x, 1.8), se.N)
    yl = sk.dot((10.0, y2))
    sk.wire((px + 1.1, y2), (10.9, y2))
    sk.text(11.0, y2, r"$\tilde\ell$", ha="left")
    sl = sk.sum(10.0, y2 - 1.6, N="-", E="+")
    sk.wire(yl, sl.N)
    sk.wire((11.2, y2 - 1.6), sl.E)
    sk.text(11.3, y2 - 1.6, r"$\tilde\ell_{\mathrm{ref}}$", ha="left")
    kl = sk.block(7.4, y2 - 1.6, r"$K_{\tilde\ell}$")
    sk.wire(sl.W, kl.E)
    sk.wire(kl.W, (5.6, y2 - 1.6), (5.6, y2), (px - 1.1, y2))
    sk.signal((6.3, y2), "$u_{k2}$")
    return sk.finish(ax)


def schematic(ax=None, params=None, ltilde=None, alpha=0.35):
    r"""T Fig 2.6: schematic top view of the FAMMDD with ``alpha1``, ``alpha2``, ``alpha`` and ``l``.

    Drawn from the kinematics of :func:`ddmrc.plants.fammdd.wrist_distance` at ``l~`` (default: nominal)
    and the rotation ``alpha`` (rad).

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure.
    params : FammddParameters, optional
        Geometry (default: the nominal parameters).
    ltilde : float, optional
        ``l~`` in rad (default: the nominal one).
    alpha : float, optional
        Rotation of the arm in rad.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax`` (or the new one).

    Notes
    -----
    T §2.5, Fig. 2.6 (a schematic); ``l`` is a nonlinear function of ``l~ = (alpha1 - alpha2)/2``.
    """
    P = FammddParameters() if params is None else params
    lt = P.nominal_ltilde if ltilde is None else float(ltilde)
    new = ax is None
    fig = DiagramFigure() if new else ax.figure
    if new:
        fig.set_size_inches(4.6, 4.2)
        ax = fig.add_axes((0, 0, 1, 1))
    b1, b2 = alpha + lt, alpha - lt
    E1, E2, W, _, _ = five_bar(P, b1, b2)
    O0 = np.zeros(2)
    kw = dict(color="k", lw=2.2, solid_capstyle="round")
    ax.plot(*np.c_[O0, E1], **kw)
    ax.plot(*np.c_[O0, E2], **kw)
    ax.plot(*np.c_[E1, W], color="0.35", lw=2.2, solid_capstyle="round")
    ax.plot(*np.c_[E2, W], color="0.35", lw=2.2, solid_capstyle="round")
    for p, r in ((O0, 0.02), (E1, 0.012), (E2, 0.012), (W, 0.02)):
        ax.add_patch(Circle(p, r, fc="white", ec="k", lw=1.2, zorder=3))
    # reference direction and the bisector (alpha) with the wrist distance l
    ax.plot([0, 0.3], [0, 0], color="0.5", lw=0.8, ls="--")
    ax.plot(*np.c_[O0, W], color="0.5", lw=0.8, ls=":")
    for ang, rad, lab, off in ((b1, 0.12, r"$\alpha_1$", 0.02), (b2, 0.16, r"$\alpha_2$", 0.02),
                               (alpha, 0.22, r"$\alpha$", 0.02)):
        t0, t1 = sorted((0.0, np.degrees(ang)))
        ax.add_patch(Arc(O0, 2 * rad, 2 * rad, theta1=t0, theta2=t1, color="k", lw=0.8))
        mid = np.radians((t0 + t1) / 2)
        ax.text((rad + off + 0.01) * np.cos(mid), (rad + off + 0.01) * np.sin(mid), lab, ha="center", va="center",
                fontsize=11, family="serif")
    mid = W / 2 + 0.03 * np.array([-np.sin(alpha), np.cos(alpha)])
    ax.text(*mid, r"$\ell$", fontsize=12, family="serif", ha="center", va="center")
    ax.text(*(W + np.array([0.02, 0.02])), "wrist", fontsize=9, family="serif")
    ax.text(-0.03, -0.045, "main axes", fontsize=9, family="serif", ha="center")
    ax.set_aspect("equal")
    pts = np.array([O0, E1, E2, W])
    ax.set_xlim(pts[:, 0].min() - 0.08, pts[:, 0].max() + 0.1)
    ax.set_ylim(pts[:, 1].min() - 0.08, pts[:, 1].max() + 0.08)
    ax.set_axis_off()
    return fig

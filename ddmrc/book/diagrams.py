r"""Block diagrams of the thesis (T Fig. 2.1-2.4, 3.1, 4.1 and 4.2), drawn from code.

Each public function draws one figure of the thesis with schemdraw and returns it as a matplotlib
:class:`~matplotlib.figure.Figure`, styled like the thesis: black on white, thin lines, serif text and
mathtext labels.  The figures are made without pyplot, so they work under the Agg backend (nothing is
left open) and in a Jupyter notebook (a figure returned by a cell is shown once).  Pass ``ax=`` to draw
into an existing axes instead, for example to put two diagrams side by side.

The thesis text has only the captions, so the diagrams are rebuilt from the equations next to each
caption: the error signals (2.10), (2.11), (2.19), (4.2), (4.3) and the loop of Theorem 3.1.
:data:`FIGURES` maps the thesis figure numbers to the functions.

Examples
--------
>>> import io
>>> from ddmrc.book.diagrams import open_loop_experiment
>>> fig = open_loop_experiment()
>>> labels = {t.get_text() for t in fig.axes[0].texts}
>>> {"$G$", "$M$", "$1-M$", "$L$", "$y$", "$v$"} <= labels
True
>>> fig.savefig(io.BytesIO(), format="png")
"""

import io
from dataclasses import dataclass

import schemdraw
import schemdraw.dsp as dsp
import schemdraw.elements as elm
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.textpath import TextPath
from schemdraw.segments import SegmentText

__all__ = [
    "open_loop_experiment",
    "closed_loop_experiment",
    "open_loop_experiment_one_minus_m",
    "controller_identification",
    "stability_interconnection",
    "stability_test_open_loop",
    "stability_test_closed_loop",
    "FIGURES",
    "Sketch",
]

_LW = 1.0           # line width [pt]
_FONTSIZE = 11      # labels [pt]; the +/- signs of the summing junctions are smaller
_SIGNSIZE = 9
_INCH = 0.42        # inches per drawing unit
_H = 0.8            # block height
_R = 0.2            # summing junction radius
_MARGIN = 0.3       # white space around the drawing (drawing units)
# where the sign of an input goes, relative to the junction's centre, by the port the input enters
_SIGN_OFFSET = {"W": (-0.4, 0.27), "E": (0.4, -0.27), "N": (0.27, 0.4), "S": (0.27, -0.4)}


def _width(label):
    """Width of a block for ``label``: the text's width plus padding, at least 1.2 units."""
    prop = FontProperties(family="serif", size=_FONTSIZE, math_fontfamily="cm")
    inches = TextPath((0, 0), label, prop=prop).get_extents().width / 72
    return max(1.2, round(inches / _INCH + 0.6, 1))


class DiagramFigure(Figure):
    """A pyplot-free white figure that shows itself in Jupyter even before pyplot set up the inline backend.

    Notes
    -----
    Not in T: the canvas of the block diagrams (T Fig. 2.1-2.4, 3.1, 4.1, 4.2) and of
    :mod:`ddmrc.book.fammdd_diagrams` (T Fig. 2.6-2.8). Public for those two modules but not in ``__all__``:
    as a matplotlib ``Figure`` it would bring matplotlib's own docstrings onto the API page.
    """

    def __init__(self):
        super().__init__(facecolor="white")

    def _repr_png_(self):
        buffer = io.BytesIO()
        self.savefig(buffer, format="png")
        return buffer.getvalue()


@dataclass(frozen=True)
class _Node:
    """A block or a summing junction: centre ``(x, y)`` and half sizes, with its four ports."""

    x: float
    y: float
    hw: float
    hh: float

    W = property(lambda self: (self.x - self.hw, self.y))
    E = property(lambda self: (self.x + self.hw, self.y))
    N = property(lambda self: (self.x, self.y + self.hh))
    S = property(lambda self: (self.x, self.y - self.hh))


class Sketch:
    """A schemdraw drawing in explicit coordinates (x to the right, y up, one block is 0.8 high).

    Notes
    -----
    Not in T: the drawing helper behind every block diagram of this module (T Fig. 2.1-2.4, 3.1, 4.1,
    4.2) and of :mod:`ddmrc.book.fammdd_diagrams` (T Fig. 2.7, 2.8).
    """

    def __init__(self):
        self.d = schemdraw.Drawing(show=False, canvas="matplotlib")
        self.d.config(lw=_LW, fontsize=_FONTSIZE, font="serif", mathfont="cm", color="black", margin=_MARGIN)

    def block(self, x, y, label, w=None):
        """Box centred at ``(x, y)`` with a mathtext label, by default just wide enough for it.

        Parameters
        ----------
        x, y : float
            Centre of the box (drawing units).
        label : str
            Mathtext label.
        w : float, optional
            Width; by default just wide enough for ``label``.

        Returns
        -------
        _Node
            The box, with its ports ``W``, ``E``, ``N``, ``S``.
        """
        w = _width(label) if w is None else w
        self.d.add(dsp.Box(w=w, h=_H).anchor("center").at((x, y)).label(label))
        return _Node(x, y, w / 2, _H / 2)

    def sum(self, x, y, **signs):
        """Summing junction at ``(x, y)``; ``signs`` maps the ports of its inputs to ``"+"`` or ``"-"``.

        Parameters
        ----------
        x, y : float
            Centre of the junction (drawing units).
        **signs : str
            ``"+"`` or ``"-"`` by the port (``W``, ``E``, ``N``, ``S``) an input enters.

        Returns
        -------
        _Node
            The junction, with its ports.
        """
        self.d.add(dsp.Circle(radius=_R).anchor("center").at((x, y)))
        for port, sign in signs.items():
            dx, dy = _SIGN_OFFSET[port]
            self.text(x + dx, y + dy, "$+$" if sign == "+" else "$-$", size=_SIGNSIZE)
        return _Node(x, y, _R, _R)

    def dot(self, xy, open=False):
        """Branch point (``open``: the end of a cut wire).

        Parameters
        ----------
        xy : tuple of float
            Where the point goes.
        open : bool, optional
            An open circle (the end of a cut wire) instead of a filled dot.

        Returns
        -------
        tuple of float
            ``xy``.
        """
        self.d.add(dsp.Dot(radius=0.08 if open else 0.06, open=open).at(xy))
        return xy

    def wire(self, *points, arrow=True):
        """Polyline through ``points``, with an arrowhead at the last one.

        Parameters
        ----------
        *points : tuple of float
            The corners of the wire, in order.
        arrow : bool, optional
            Put an arrowhead at the last point.
        """
        for i, (p, q) in enumerate(zip(points[:-1], points[1:])):
            last = arrow and i == len(points) - 2
            element = dsp.Arrow(arrowwidth=0.16, arrowlength=0.24) if last else dsp.Line()
            self.d.add(element.at(p).to(q))

    def text(self, x, y, s, ha="center", va="center", size=None):
        """Text at ``(x, y)`` (mathtext between dollars).

        Parameters
        ----------
        x, y : float
            Anchor of the text.
        s : str
            The text.
        ha, va : str, optional
            Horizontal and vertical alignment, as in matplotlib.
        size : float, optional
            Font size [pt]; by default that of the labels.
        """
        text = elm.Element().at((x, y)).theta(0)
        text.segments.append(SegmentText((0, 0), s, align=(ha, va), fontsize=size or _FONTSIZE))
        self.d.add(text)

    def signal(self, xy, s, where="above"):
        """Signal name next to a wire: ``above`` a horizontal one, ``right`` or ``left`` of a vertical one.

        Parameters
        ----------
        xy : tuple of float
            A point of the wire.
        s : str
            The signal's name.
        where : {"above", "right", "left"}, optional
            Side of the wire.
        """
        x, y = xy
        if where == "above":
            self.text(x, y + 0.12, s, va="bottom")
        elif where == "right":
            self.text(x + 0.14, y, s, ha="left")
        else:
            self.text(x - 0.14, y, s, ha="right")

    def source(self, xy, s):
        """Name of an exogenous signal, left of the start ``xy`` of its wire.

        Parameters
        ----------
        xy : tuple of float
            Start of the signal's wire.
        s : str
            The signal's name.
        """
        self.text(xy[0] - 0.1, xy[1], s, ha="right")

    def finish(self, ax=None):
        """Draw on ``ax`` and return its figure.

        By default on a new pyplot-free figure sized to the drawing; on a given axes smaller than that,
        the text shrinks with the drawing so that the labels still fit in their blocks.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw into.

        Returns
        -------
        matplotlib.figure.Figure
            The figure of ``ax`` (or the new one).
        """
        new = ax is None
        fig = DiagramFigure() if new else ax.figure
        ax = fig.add_axes((0, 0, 1, 1)) if new else ax
        ntexts = len(ax.texts)
        self.d.draw(show=False, canvas=ax)
        bbox = self.d.get_bbox()
        x0, x1 = bbox.xmin - _MARGIN, bbox.xmax + _MARGIN
        y0, y1 = bbox.ymin - _MARGIN, bbox.ymax + _MARGIN
        ax.set(xlim=(x0, x1), ylim=(y0, y1), aspect="equal")
        ax.set_axis_off()
        if new:
            fig.set_size_inches(_INCH * (x1 - x0), _INCH * (y1 - y0))
        else:
            box = ax.get_position()
            scale = min(1.0, box.width * fig.get_figwidth() / (_INCH * (x1 - x0)),
                        box.height * fig.get_figheight() / (_INCH * (y1 - y0)))
            for text in ax.texts[ntexts:]:
                text.set_fontsize(text.get_fontsize() * scale)
        return fig


def _open_loop_scheme(sk, upper, lower, post, error):
    """One open-loop experiment ``r -> G -> (+v) -> y`` and the error ``post [lower r - upper y]``.

    ``upper`` lists the labels of the blocks in series on ``y`` (first applied first), ``lower`` the
    block on ``r``, ``post`` the filter on the difference (``None``: none) and ``error`` its name.
    """
    sk.source((0, 0), "$r$")
    r = sk.dot((0.8, 0))
    g = sk.block(2.2, 0, "$G$")
    sk.wire((0, 0), g.W)
    sv = sk.sum(3.6, 0, W="+", N="+")
    sk.wire(g.E, sv.W)
    sk.wire((3.6, 1.2), sv.N)
    sk.text(3.6, 1.3, "$v$", va="bottom")
    sk.signal((4.7, 0), "$y$")
    out = _series(sk, sv.E, upper, 5.4, 0)
    se = sk.sum(out[0] + 1.0, -1.6, W="+", N="-")
    sk.wire(out, (se.x, 0), se.N)
    m = sk.block((r[0] + se.W[0]) / 2, -1.6, lower)
    sk.wire(r, (r[0], -1.6), m.W)
    sk.wire(m.E, se.W)
    _output(sk, se, post, error)


def _output(sk, junction, post, error):
    """Error out of ``junction`` to the right, through the filter ``post`` unless it is ``None``."""
    x, y = junction.E
    if post is not None:
        x = _series(sk, junction.E, [post], x + 0.8, y)[0]
    sk.wire((x, y), (x + 1.0, y))
    sk.text(x + 1.1, y, error, ha="left")


def _closed_loop_experiment(sk, controller):
    """The plant under a stabilising controller, excitation ``r`` at the plant input: ``u2 = u1 + r``.

    The plant row is at ``y = 0`` (``r -> (+) -> u2 -> G -> (+v) -> y``); the controller
    ``u1 = controller * (-y)`` is on the row ``y = -1.8``, drawn right to left.  Returns the points
    where ``r``, ``u2``, ``u1`` and ``y`` can be tapped.
    """
    sk.source((0, 0), "$r$")
    su = sk.sum(2.2, 0, W="+", S="+")
    sk.wire((0, 0), su.W)
    g = sk.block(4.4, 0, "$G$")
    sk.wire(su.E, g.W)
    sk.signal((2.7, 0), "$u_2$")
    sv = sk.sum(5.8, 0, W="+", S="+")
    sk.wire(g.E, sv.W)
    sk.wire((5.8, -1.0), sv.S)
    sk.text(5.8, -1.05, "$v$", va="top")
    y = sk.dot((7.2, 0))
    sk.wire(sv.E, y, arrow=False)
    sk.signal((6.6, 0), "$y$")
    sf = sk.sum(6.6, -1.8, E="-")
    sk.wire(y, (y[0], -1.8), sf.E)
    k = sk.block(4.4, -1.8, controller)
    sk.wire(sf.W, k.E)
    sk.wire(k.W, (su.x, -1.8), su.S)
    sk.signal((su.x, -0.95), "$u_1$", where="right")
    return {"r": (0.8, 0), "u2": (3.3, 0), "u1": (su.x, -1.8), "y": y}


def _series(sk, start, labels, x, y):
    """Blocks ``labels`` in series on the row ``y`` from ``x`` on (0.8 apart), fed from ``start``.

    Returns the output port of the last block.
    """
    prev = start
    for label in labels:
        w = _width(label)
        b = sk.block(x + w / 2, y, label, w=w)
        sk.wire(prev, b.W)
        x, prev = b.E[0] + 0.8, b.E
    return prev


def open_loop_experiment(ax=None):
    r"""Correlation-based tuning with one open-loop experiment (stable plants).

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        ``r -> G -> (+ v) -> y`` and the error ``eps_c = L [M r - K(rho) (1 - M) y]``.

    Notes
    -----
    T Fig. 2.1 and (2.10) (T §2.2.1).
    """
    sk = Sketch()
    _open_loop_scheme(sk, [r"$1-M$", r"$K(\rho)$"], "$M$", "$L$", r"$\varepsilon_c$")
    return sk.finish(ax)


def open_loop_experiment_one_minus_m(ax=None):
    r"""The open-loop tuning scheme with the filter ``L = 1 - M``, as analysed with prediction-error methods.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        :func:`open_loop_experiment` with ``L = 1 - M``: ``eps_c = (1 - M) [M r - K(rho) (1 - M) y]``.

    Notes
    -----
    T Fig. 2.3 (T §2.3, ``F = 1``, ``L = 1 - M`` in (2.10)).
    """
    sk = Sketch()
    _open_loop_scheme(sk, [r"$1-M$", r"$K(\rho)$"], "$M$", "$1-M$", r"$\varepsilon_c$")
    return sk.finish(ax)


def closed_loop_experiment(ax=None):
    r"""Correlation-based tuning with one closed-loop experiment (unstable plants).

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        The plant under the stabilising ``K_s``, excited at its input (``u2 = u1 + r``), and the error
        ``eps_c = L [M u2 - K(rho) (1 - M) y]``.

    Notes
    -----
    T Fig. 2.2 and (2.11) (T §2.2.2).
    """
    sk = Sketch()
    p = _closed_loop_experiment(sk, "$K_s$")
    out = _series(sk, p["y"], [r"$1-M$", r"$K(\rho)$"], 7.9, 0)
    se = sk.sum(out[0] + 1.0, 1.8, W="+", S="-")
    sk.wire(out, (se.x, 0), se.S)
    sk.dot(p["u2"])
    m = sk.block(7.8, 1.8, "$M$")
    sk.wire(p["u2"], (p["u2"][0], 1.8), m.W)
    sk.wire(m.E, se.W)
    _output(sk, se, "$L$", r"$\varepsilon_c$")
    return sk.finish(ax)


def controller_identification(ax=None):
    r"""The open-loop scheme with ``L = 1 - M`` rearranged as the identification of ``K(rho)`` from noisy input.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        The noise-free ``s = K* y_c*`` (``y_c* = (1 - M)^2 G r``) against ``s-hat = K(rho) y_c``, whose input
        ``y_c = y_c* + y~_c`` carries the noise ``y~_c = (1 - M)^2 v``; ``eps_c = s - s-hat``.

    Notes
    -----
    T Fig. 2.4, (2.18)-(2.19) (T §2.3.1).
    """
    sk = Sketch()
    sk.source((0, 0), "$r$")
    g = sk.block(1.3, 0, "$G$")
    sk.wire((0, 0), g.W)
    f = sk.block(3.4, 0, "$(1-M)^2$")
    sk.wire(g.E, f.W)
    yc = sk.dot((5.4, 0))
    sk.wire(f.E, yc, arrow=False)
    sk.signal((4.9, 0), "$y_c^*$")
    sn = sk.sum(6.4, 0, W="+", N="+")
    sk.wire(yc, sn.W)
    fn = sk.block(6.4, 2.0, "$(1-M)^2$")
    sk.wire((6.4, 3.2), fn.N)
    sk.text(6.4, 3.3, "$v$", va="bottom")
    sk.wire(fn.S, sn.N)
    sk.signal((6.4, 0.95), r"$\tilde y_c$", where="right")
    k = sk.block(8.6, 0, r"$K(\rho)$")
    sk.wire(sn.E, k.W)
    sk.signal((7.45, 0), "$y_c$")
    se = sk.sum(11.0, -1.8, W="+", N="-")
    sk.wire(k.E, (se.x, 0), se.N)
    sk.signal((10.1, 0), r"$\hat s$")
    ks = sk.block(7.6, -1.8, "$K^*$")
    sk.wire(yc, (yc[0], -1.8), ks.W)
    sk.wire(ks.E, se.W)
    sk.signal((9.5, -1.8), "$s$")
    _output(sk, se, None, r"$\varepsilon_c$")
    return sk.finish(ax)


def stability_interconnection(opened=False, ax=None):
    r"""The loop with ``K(rho)`` written as ``K_s`` plus the controller error ``K(rho) - K_s``.

    Parameters
    ----------
    opened : bool, optional
        Open the loop at ``q`` (small-gain view): the error block's output ``q_out`` is no longer fed
        back to ``q_in``.  The transfer function from ``q_in`` to ``q_out`` is
        ``-(K(rho) - K_s) G / (1 + K_s G) = Delta(rho) = M_s - K(rho) G (1 - M_s)`` (T (3.2)).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        ``e = r - y``, ``u = K_s e + q``, ``q = (K(rho) - K_s) e``, ``y = G u + v``.

    Notes
    -----
    T Fig. 3.1, Theorem 3.1 and (3.1)-(3.2) (T §3.1).
    """
    sk = Sketch()
    sk.source((0, 0), "$r$")
    s1 = sk.sum(1.2, 0, W="+", S="-")
    sk.wire((0, 0), s1.W)
    e = sk.dot((2.4, 0))
    sk.wire(s1.E, e, arrow=False)
    sk.signal((1.9, 0), "$e$")
    ks = sk.block(4.0, 0, "$K_s$")
    sk.wire(e, ks.W)
    dk = sk.block(4.0, 2.0, r"$K(\rho)-K_s$")
    sk.wire(e, (e[0], 2.0), dk.W)
    s2 = sk.sum(6.2, 0, W="+", N="+")
    sk.wire(ks.E, s2.W)
    if opened:
        sk.wire(dk.E, (s2.x, 2.0), sk.dot((s2.x, 1.4), open=True), arrow=False)
        sk.signal((s2.x, 1.45), r"$q_{\mathrm{out}}$", where="right")
        sk.wire(sk.dot((s2.x, 0.95), open=True), s2.N)
        sk.signal((s2.x, 0.75), r"$q_{\mathrm{in}}$", where="left")
    else:
        sk.wire(dk.E, (s2.x, 2.0), s2.N)
        sk.signal((s2.x, 1.1), "$q$", where="right")
    g = sk.block(8.2, 0, "$G$")
    sk.wire(s2.E, g.W)
    sk.signal((7.05, 0), "$u$")
    sv = sk.sum(9.6, 0, W="+", N="+")
    sk.wire(g.E, sv.W)
    sk.wire((9.6, 1.2), sv.N)
    sk.text(9.6, 1.3, "$v$", va="bottom")
    y = sk.dot((10.8, 0))
    sk.wire(sv.E, (11.8, 0))
    sk.signal((11.3, 0), "$y$")
    sk.wire(y, (y[0], -1.3), (s1.x, -1.3), s1.S)
    return sk.finish(ax)


def stability_test_open_loop(ax=None):
    r"""Data-driven stability test of a controller ``K`` with one open-loop experiment.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        ``r -> G -> (+ v) -> y`` and the error ``eps_s = X(rho) r - (1 - X(rho)) K y``.

    Notes
    -----
    T Fig. 4.1 and (4.2), Lemma 4.1 case a) (stable minimum-phase plants, T §4.2).
    """
    sk = Sketch()
    _open_loop_scheme(sk, ["$K$", r"$1-X(\rho)$"], r"$X(\rho)$", None, r"$\varepsilon_s$")
    return sk.finish(ax)


def stability_test_closed_loop(ax=None):
    r"""Data-driven stability test of a controller ``K`` with one closed-loop experiment under ``K_0``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default a new figure sized to the diagram.

    Returns
    -------
    matplotlib.figure.Figure
        The plant under the stabilising ``K_0``, excited at its input (``u2 = u1 + r``), and the error
        ``eps_s = (1 - X(rho)) r - X(rho) u1 - X(rho) K y``.

    Notes
    -----
    T Fig. 4.2 and (4.3), Lemma 4.1 case b) (unstable minimum-phase plants, T §4.2).
    """
    sk = Sketch()
    p = _closed_loop_experiment(sk, "$K_0$")
    out = _series(sk, p["y"], ["$K$", r"$X(\rho)$"], 7.9, 0)
    se = sk.sum(out[0] + 1.0, -3.2, W="-", N="-", S="+")
    sk.wire(out, (se.x, 0), se.N)
    sk.dot(p["u1"])
    xu = sk.block(7.2, -3.2, r"$X(\rho)$")
    sk.wire(p["u1"], (p["u1"][0], -3.2), xu.W)
    sk.wire(xu.E, se.W)
    sk.dot(p["r"])
    xr = sk.block(7.2, -4.4, r"$1-X(\rho)$")
    sk.wire(p["r"], (p["r"][0], -4.4), xr.W)
    sk.wire(xr.E, (se.x, -4.4), se.S)
    _output(sk, se, None, r"$\varepsilon_s$")
    return sk.finish(ax)


FIGURES = {
    "2.1": open_loop_experiment,
    "2.2": closed_loop_experiment,
    "2.3": open_loop_experiment_one_minus_m,
    "2.4": controller_identification,
    "3.1": stability_interconnection,
    "4.1": stability_test_open_loop,
    "4.2": stability_test_closed_loop,
}
"""Thesis figure number (``"2.1"``, ...) -> function drawing it.

:meta hide-value:
"""

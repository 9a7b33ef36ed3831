"""Figure styling in one place: thesis-like, black and grey lines, serif text, log frequency axes."""

import numpy as np

from .systems import freqresp

__all__ = ["thesis_style", "bode_magnitude", "mag_db"]

_STYLE = {
    "figure.figsize": (6.0, 3.6),
    "figure.dpi": 110,
    "font.family": "serif",
    "font.size": 10,
    "axes.grid": True,
    "grid.color": "0.85",
    "grid.linewidth": 0.6,
    "axes.prop_cycle": __import__("cycler").cycler(color=["k", "0.45", "0.7"]),
    "lines.linewidth": 1.2,
    "legend.frameon": False,
    "savefig.bbox": "tight",
}


def thesis_style():
    """Apply the book's matplotlib style (call once per notebook)."""
    import matplotlib as mpl
    mpl.rcParams.update(_STYLE)


def mag_db(h):
    """Magnitude in dB."""
    return 20 * np.log10(np.maximum(np.abs(h), 1e-300))


def bode_magnitude(ax, sys, w, Ts=1.0, db=True, **kw):
    """Plot ``|sys(e^{j w Ts})|`` against ``w`` in rad/s (``w`` in rad/s, ``Ts`` the sampling time).

    ``sys`` may be a transfer function or precomputed complex values at ``w``.
    """
    h = np.asarray(sys) if isinstance(sys, np.ndarray) else freqresp(sys, np.asarray(w) * Ts)
    y = mag_db(h) if db else np.abs(h)
    line, = ax.semilogx(w, y, **kw)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("magnitude [dB]" if db else "magnitude")
    return line

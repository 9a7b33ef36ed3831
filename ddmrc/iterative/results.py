"""Results of IFT runs: :class:`IFTResult` (one per tuning), :class:`IFTIteration`, :class:`HFSResult`."""

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InputError
from ..plotting import thesis_style

__all__ = ["IFTResult", "IFTIteration", "HFSResult"]


@dataclass
class IFTIteration:
    """One iterate of an IFT run.

    Attributes
    ----------
    iteration : int
        ``i`` (0: the initial controller).
    rho : ndarray
        ``rho_i``.
    J : float
        The criterion measured in the normal experiment of ``rho_i`` (noise included; with the
        weights of iteration ``i``).
    J_nominal : float
        The same criterion without noise (linear plants; NaN otherwise).
    grad_norm : float
        Norm of the gradient estimate at ``rho_i`` (NaN for the last iterate, whose gradient is not
        estimated).
    experiments : int
        Plant experiments spent to obtain ``rho_i`` (0 for ``rho_0``; the normal experiment of
        ``rho_i`` itself, which measures ``J``, is counted with the next iteration).
    step : float
        Step ``gamma`` that produced ``rho_i`` (after halvings; NaN for ``rho_0``).
    halvings : int
        Step halvings needed to reach an admissible, stabilising ``rho_i``.
    aborted : int
        Of those, the candidates whose normal experiment was run and found unstable or diverging (they
        are counted in ``experiments``); the others had unstable gradient filters and were rejected
        before any experiment.

    Notes
    -----
    Not in T: B (7) is the update from ``rho_i`` to ``rho_{i+1}``.
    """

    iteration: int
    rho: np.ndarray
    J: float
    J_nominal: float
    grad_norm: float
    experiments: int
    step: float
    halvings: int
    aborted: int = 0


@dataclass
class IFTResult:
    """Result of an IFT run (:func:`ift`, :func:`ift2`, the phases of :func:`hfs`).

    Attributes
    ----------
    rho : ndarray
        Final parameters.
    controller : control.TransferFunction or tuple
        ``C(rho)`` (1-DOF) or ``(C_r(rho), C_y(rho))`` (2-DOF).
    history : list of IFTIteration
        One entry per iterate, ``rho_0`` first.
    experiments : int
        Plant experiments run in all (including aborted ones and the normal experiment of the last
        iterate).
    status : str
        ``"completed"``, ``"converged (tol)"`` or ``"stalled: ..."`` (no admissible step).
    method : str
        Which scheme produced the result.
    settings : dict
        The arguments of the run.

    Notes
    -----
    Not in T.  ``experiments`` is the cost to compare with T's methods, which use one experiment.
    """

    rho: np.ndarray
    controller: object
    history: list
    experiments: int
    status: str
    method: str = "IFT"
    settings: dict = field(default_factory=dict, repr=False)

    def _per_iterate(self, attr):
        return np.array([getattr(h, attr) for h in self.history])

    @property
    def J(self):
        """Measured criterion per iterate."""
        return self._per_iterate("J")

    @property
    def J_nominal(self):
        """Noise-free criterion per iterate (NaN where unknown)."""
        return self._per_iterate("J_nominal")

    @property
    def rhos(self):
        """Parameters per iterate, shape (iterations + 1, n_params)."""
        return self._per_iterate("rho")

    @property
    def experiments_per_iterate(self):
        """Experiments spent to obtain each iterate."""
        return self._per_iterate("experiments")

    @property
    def halvings(self):
        """Total number of step halvings."""
        return int(self._per_iterate("halvings").sum())

    @property
    def aborted(self):
        """Experiments run with a rejected (unstable or diverging) candidate."""
        return int(self._per_iterate("aborted").sum())

    def __repr__(self):
        rho = np.array2string(np.asarray(self.rho), precision=4, threshold=8)
        per = self.settings.get("experiments_per_iteration")
        cost = f"{self.experiments} experiments" + (f" ({per} per iteration)" if per else "")
        extra = "".join(f", {n} {w}" for n, w in ((self.halvings, "step halvings"), (self.aborted, "aborted"))
                        if n)
        J = f"J {self.history[0].J:.4g} -> {self.history[-1].J:.4g}" if self.history else "no iterate"
        return (f"IFTResult({self.method}: {len(self.history) - 1} iterations, {cost}{extra}, {J}, rho={rho}, "
                f"status={self.status!r})")

    def plot(self, ax=None, x="iteration", nominal=True, label=None, **kw):
        """Plot ``J`` against the iteration (``x="iteration"``) or the experiments (``x="experiments"``).

        The measured ``J`` is drawn; with ``nominal`` and a linear plant, the noise-free ``J`` too (dashed).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; if None, a new figure in the book's thesis style
            (:func:`ddmrc.plotting.thesis_style`, applied to this figure only).
        x : {"iteration", "experiments"}
            The horizontal axis.
        nominal : bool
            Also draw the noise-free ``J`` when it is known and differs.
        label : str, optional
            Legend label of the measured ``J``.
        **kw
            Passed to :meth:`matplotlib.axes.Axes.semilogy`.

        Returns
        -------
        matplotlib.axes.Axes
            The axes.
        """
        import matplotlib as mpl
        import matplotlib.pyplot as plt

        if x not in ("iteration", "experiments"):
            raise InputError(f"`x` must be 'iteration' or 'experiments', got {x!r}.")
        if ax is not None:
            return self._draw(ax, x, nominal, label, kw)
        with mpl.rc_context():
            thesis_style()
            _, ax = plt.subplots(figsize=(6, 3.2))
            return self._draw(ax, x, nominal, label, kw)

    def _draw(self, ax, x, nominal, label, kw):
        xs = (np.arange(len(self.history)) if x == "iteration" else self.experiments_per_iterate)
        style = "o-" if len(xs) <= 60 else "-"
        line, = ax.semilogy(xs, self.J, style, ms=2.5, label=label or "measured $J$", **kw)
        Jn = self.J_nominal
        if nominal and np.all(np.isfinite(Jn)) and not np.allclose(Jn, self.J):
            ax.semilogy(xs, Jn, "--", color=line.get_color(), lw=1, label="noise-free $J$")
        ax.set_xlabel("IFT iteration" if x == "iteration" else "plant experiments")
        ax.set_ylabel("$J$")
        ax.legend(frameon=False)
        return ax

    def plot_parameters(self, ax=None, names=None):
        """Plot each parameter against the iteration (B Fig. 2.18-2.24, 5.20).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Where to draw; a new figure in the thesis style if None.
        names : sequence of str, optional
            Legend labels of the parameters (default ``rho_1, rho_2, ...``).

        Returns
        -------
        matplotlib.axes.Axes
            The axes.
        """
        import matplotlib as mpl
        import matplotlib.pyplot as plt

        if ax is None:
            with mpl.rc_context():
                thesis_style()
                _, ax = plt.subplots(figsize=(6, 3.2))
                return self.plot_parameters(ax, names)
        R = self.rhos
        for j in range(R.shape[1]):
            ax.plot(R[:, j], label=(names[j] if names else rf"$\rho_{{{j + 1}}}$"))
        ax.set_xlabel("IFT iteration")
        ax.set_ylabel("parameter")
        ax.legend(frameon=False, ncol=min(4, R.shape[1]), fontsize=8)
        return ax


@dataclass
class HFSResult:
    """Result of :func:`hfs`: the feedback phase, then the feedforward phase (B §4.3).

    Attributes
    ----------
    feedback : IFTResult
        Tuning of ``K`` on ``J_fb`` (Experiments A and B).
    feedforward : IFTResult
        Tuning of ``F`` on ``J_ff`` with ``K`` fixed (Experiments C and D).
    K, F : control.TransferFunction
        Final controllers.
    experiments : int
        Plant experiments run in both phases.

    Notes
    -----
    Not in T: B §4.3.
    """

    feedback: IFTResult
    feedforward: IFTResult
    K: object
    F: object
    experiments: int

    def __repr__(self):
        return (f"HFSResult({self.experiments} experiments: feedback {self.feedback!r}; "
                f"feedforward {self.feedforward!r})")

    def plot(self, axes=None):
        """``J_fb`` and ``J_ff`` against the iteration (B Fig. 4.20, 4.23).

        Parameters
        ----------
        axes : sequence of two matplotlib.axes.Axes, optional
            Where to draw; a new figure in the thesis style if None.

        Returns
        -------
        sequence of matplotlib.axes.Axes
            The two axes.
        """
        import matplotlib as mpl
        import matplotlib.pyplot as plt

        if axes is None:
            with mpl.rc_context():
                thesis_style()
                _, axes = plt.subplots(1, 2, figsize=(7, 2.8))
                return self.plot(axes)
        self.feedback.plot(axes[0], label="$J_{fb}$")
        self.feedforward.plot(axes[1], label="$J_{ff}$")
        axes[0].set_ylabel("$J_{fb}$")
        axes[1].set_ylabel("$J_{ff}$")
        return axes

"""Tests of ddmrc.book.diagrams: each thesis block diagram is a figure with its labels and signs, and saves to PNG."""

import collections
import io

import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure

from ddmrc.book import diagrams

PNG = b"\x89PNG\r\n\x1a\n"

# thesis figure -> (labels the diagram must show, number of "+" and of "-" signs at its summing junctions)
EXPECTED = {
    "2.1": ({"$r$", "$v$", "$y$", "$G$", "$M$", "$1-M$", r"$K(\rho)$", "$L$", r"$\varepsilon_c$"}, 3, 1),
    "2.2": ({"$r$", "$u_1$", "$u_2$", "$y$", "$v$", "$K_s$", "$G$", "$M$", "$1-M$", r"$K(\rho)$", "$L$",
             r"$\varepsilon_c$"}, 5, 2),
    "2.3": ({"$r$", "$v$", "$y$", "$G$", "$M$", "$1-M$", r"$K(\rho)$", r"$\varepsilon_c$"}, 3, 1),
    "2.4": ({"$r$", "$v$", "$G$", "$(1-M)^2$", "$y_c^*$", r"$\tilde y_c$", "$y_c$", r"$K(\rho)$", "$K^*$", "$s$",
             r"$\hat s$", r"$\varepsilon_c$"}, 3, 1),
    "3.1": ({"$r$", "$e$", "$u$", "$q$", "$v$", "$y$", "$K_s$", r"$K(\rho)-K_s$", "$G$"}, 5, 1),
    "4.1": ({"$r$", "$v$", "$y$", "$G$", "$K$", r"$X(\rho)$", r"$1-X(\rho)$", r"$\varepsilon_s$"}, 3, 1),
    "4.2": ({"$r$", "$u_1$", "$u_2$", "$y$", "$v$", "$K_0$", "$G$", "$K$", r"$X(\rho)$", r"$1-X(\rho)$",
             r"$\varepsilon_s$"}, 5, 3),
}


def _texts(fig):
    return collections.Counter(t.get_text() for ax in fig.axes for t in ax.texts)


def test_figures_cover_the_thesis_diagrams():
    assert set(diagrams.FIGURES) == set(EXPECTED)
    assert {f.__name__ for f in diagrams.FIGURES.values()} <= set(diagrams.__all__)


@pytest.mark.parametrize("number", sorted(EXPECTED))
def test_diagram_labels_signs_and_png(number, tmp_path):
    labels, plus, minus = EXPECTED[number]
    draw = diagrams.FIGURES[number]
    fig = draw()
    assert isinstance(fig, Figure)
    texts = _texts(fig)
    assert labels <= set(texts), labels - set(texts)
    assert (texts["$+$"], texts["$-$"]) == (plus, minus)
    assert f"T Fig. {number}" in draw.__doc__
    path = tmp_path / f"fig_{number}.png"
    fig.savefig(path)
    assert path.read_bytes().startswith(PNG)
    assert plt.get_fignums() == []  # built without pyplot: nothing left open, shown once in Jupyter


def test_repeated_blocks():
    assert _texts(diagrams.open_loop_experiment_one_minus_m())["$1-M$"] == 2  # L = 1 - M
    assert _texts(diagrams.controller_identification())["$(1-M)^2$"] == 2
    assert _texts(diagrams.stability_test_closed_loop())[r"$X(\rho)$"] == 2


def test_stability_interconnection_opened_at_q():
    texts = _texts(diagrams.stability_interconnection(opened=True))
    assert {r"$q_{\mathrm{in}}$", r"$q_{\mathrm{out}}$"} <= set(texts)
    assert "$q$" not in texts


def test_jupyter_png_repr():
    assert diagrams.stability_test_open_loop()._repr_png_().startswith(PNG)


def test_draw_into_given_axes_shrinks_text():
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(6, 1.5))
    assert diagrams.stability_test_open_loop(ax=ax1) is fig
    assert diagrams.stability_test_closed_loop(ax=ax2) is fig
    sizes = {t.get_text(): t.get_fontsize() for t in ax2.texts}
    assert sizes["$K_0$"] < 11 and ax1.texts and not ax2.axison
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    assert buffer.getvalue().startswith(PNG)

"""Book-only code: reproduction records, printed precision, the Sphinx extension and the block diagrams.

The book (``book/``, ``notebooks/``) needs these modules and the library does not: ``import ddmrc`` does
not load this package, and its modules need the ``book`` extra (schemdraw, matplotlib, Sphinx through
Jupyter Book; ``pip install -e ".[book]"``).

* :mod:`ddmrc.book.report`: every reproduced number compared with the thesis (``report.record``);
* :mod:`ddmrc.book.precision`: numbers printed at the precision their tolerance supports;
* :mod:`ddmrc.book.sphinxext`: the generated "Reproduction status" and "Figures side by side" pages;
* :mod:`ddmrc.book.diagrams`: the thesis's block diagrams drawn from code;
* :mod:`ddmrc.book.fammdd_diagrams`: the diagrams of the FAMMDD robot (T Fig 2.6-2.8).

The submodules are loaded on first use (PEP 562): ``ddmrc.book.report`` imports neither schemdraw nor
Sphinx.
"""

import importlib

__all__ = ["diagrams", "fammdd_diagrams", "precision", "report", "sphinxext"]


def __getattr__(name):
    if name not in __all__:
        raise AttributeError(f"module 'ddmrc.book' has no attribute {name!r}")
    value = importlib.import_module(f".{name}", __name__)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

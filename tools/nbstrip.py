"""Strip notebook outputs except those of cells that nbval checks (``# NBVAL_CHECK_OUTPUT``).

Usage: python tools/nbstrip.py notebooks/*.ipynb

Figures are regenerated when the book is built, so only the text outputs that nbval compares are
committed (with their execution counts).
"""

import sys

import nbformat


def strip(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        if "NBVAL_CHECK_OUTPUT" in cell.source:
            cell.outputs = [o for o in cell.outputs if o.get("output_type") == "stream" and o.get("name") == "stdout"
                            or o.get("output_type") == "execute_result" and "image/png" not in o.get("data", {})]
        else:
            cell.outputs = []
            cell.execution_count = None
        cell.metadata.pop("execution", None)
    nb.metadata.pop("widgets", None)
    nbformat.write(nb, path)


if __name__ == "__main__":
    for p in sys.argv[1:]:
        strip(p)
        print("stripped", p)

"""Strip notebook outputs except those of cells that nbval checks (``# NBVAL_CHECK_OUTPUT``).

Usage: python tools/nbstrip.py notebooks/*.ipynb
       python tools/nbstrip.py --outputs-from _build/executed notebooks/*.ipynb

Figures are regenerated when the book is built, so only the text outputs that nbval compares are
committed (with their execution counts).

With ``--outputs-from DIR`` the outputs are first taken from the executed copies that ``make nbval``
saved in DIR (``notebooks/conftest.py``): after changing a notebook or the library, run
``make nbval``, read the failures, and when the new outputs are right, commit them with this command
instead of executing every notebook again.  A notebook whose code cells differ from its executed
copy is left alone (it was edited after the run).
"""

import sys
from pathlib import Path

import nbformat


def strip(path, executed=None):
    nb = nbformat.read(path, as_version=4)
    if executed is not None:
        run = nbformat.read(str(executed), as_version=4)
        code, code_run = ([c for c in n.cells if c.cell_type == "code"] for n in (nb, run))
        if [c.source for c in code] != [c.source for c in code_run]:
            print(f"{path}: its code cells differ from {executed}; not updated", file=sys.stderr)
            return False
        for c, r in zip(code, code_run):
            c.outputs, c.execution_count = r.outputs, r.execution_count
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
    nb.metadata.pop("ddmrc_execution", None)
    nbformat.write(nb, path)
    return True


if __name__ == "__main__":
    args = sys.argv[1:]
    source = None
    if args[:1] == ["--outputs-from"]:
        source, args = Path(args[1]), args[2:]
    ok = True
    for p in args:
        executed = None if source is None else source / Path(p).name
        if executed is not None and not executed.exists():
            print(f"{p}: no executed copy in {source}", file=sys.stderr)
            ok = False
            continue
        if strip(p, executed):
            print("stripped", p)
        else:
            ok = False
    sys.exit(0 if ok else 1)

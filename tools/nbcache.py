"""Put the notebooks that nbval executed into the book's execution cache (jupyter-cache).

Usage: python tools/nbcache.py EXECUTED_DIR CACHE_DIR notebooks/*.ipynb

``make nbval`` saves every notebook it runs, with that run's outputs, to ``_build/executed``
(``notebooks/conftest.py``).  This script merges those outputs into the committed notebooks and
caches them, keyed by the hash of their code cells (jupyter-cache's key, the one myst-nb matches
in ``execute_notebooks: cache`` mode).  The book build of ``make test`` then renders the outputs of
the run that nbval checked instead of executing every notebook again.

A notebook is not cached, and the script fails, when its executed copy is missing or has different
code cells (the notebook was edited after the run): the book would otherwise show outputs of other
code.  (Markdown may differ: the book shows the committed prose with the run's outputs.)  ``make nbval``
removes the executed copies before it runs, so they never outlive a change of the library.
"""

import sys
from pathlib import Path

import nbformat
from jupyter_cache import get_cache
from jupyter_cache.base import CacheBundleIn


def merged(source_path, executed_path):
    """The committed notebook with the executed copy's outputs, or the reason it cannot be."""
    if not executed_path.exists():
        return None, "no executed copy (did nbval run it?)"
    src = nbformat.read(str(source_path), as_version=4)
    run = nbformat.read(str(executed_path), as_version=4)
    code_src = [c for c in src.cells if c.cell_type == "code"]
    code_run = [c for c in run.cells if c.cell_type == "code"]
    if [c.source for c in code_src] != [c.source for c in code_run]:
        return None, "its code cells differ from the executed copy's"
    for a, b in zip(code_src, code_run):
        a.outputs, a.execution_count = b.outputs, b.execution_count
    return (src, run.metadata.get("ddmrc_execution", {}).get("seconds")), None


def main(executed, cache_dir, notebooks):
    cache = get_cache(cache_dir)
    failed = []
    for path in map(Path, notebooks):
        result, why = merged(path, Path(executed) / path.name)
        if result is None:
            failed.append(f"{path}: {why}")
            continue
        nb, seconds = result
        cache.cache_notebook_bundle(CacheBundleIn(nb, str(path.resolve()), data={"execution_seconds": seconds}),
                                    check_validity=False, overwrite=True)
        print(f"cached {path} ({seconds:.0f} s in nbval)" if seconds is not None else f"cached {path}")
    if failed:
        print("not cached (the book build would execute them again):\n  " + "\n  ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2], sys.argv[3:]))

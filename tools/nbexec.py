"""Execute notebooks in place with the current Python (nbclient), then strip them (tools/nbstrip.py).

Usage: python tools/nbexec.py notebooks/ch03_delay.ipynb [...]

Set NBEXEC_KEEP=<folder> to keep a copy with all outputs.
"""

import os
import sys
import time

import nbformat
from nbclient import NotebookClient

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from nbstrip import strip  # noqa: E402

for path in sys.argv[1:]:
    t0 = time.perf_counter()
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=1800, kernel_name="python3",
                   resources={"metadata": {"path": path.rsplit("/", 1)[0] or "."}}).execute()
    nbformat.write(nb, path)
    keep = os.environ.get("NBEXEC_KEEP")       # a folder for the full executed copy, e.g. to read timings
    if keep:
        nbformat.write(nb, os.path.join(keep, os.path.basename(path)))
    strip(path)
    print(f"executed {path} in {time.perf_counter() - t0:.0f} s")

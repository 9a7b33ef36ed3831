"""Compare the reproduction records of two runs of the notebooks (``make portability``).

Usage: python tools/portability.py REFERENCE_RECORDS OTHER_RECORDS [--checked EXECUTED_DIR] [--all]

``make nbval`` writes the records of its run to ``_build/reproduction``; ``make portability`` runs the
notebooks again under a second floating-point configuration and writes them elsewhere.  nbval has
already compared the checked outputs with the committed ones; this script looks at what nbval cannot
see, the full-precision value of every recorded quantity:

* an outcome (matches / differs) that changed, or a one-line form (what a notebook prints) that
  changed and is printed in a checked cell: the script fails.  ``--checked`` names the folder of the
  reference run's executed notebooks (``_build/executed``), where the script looks for the lines
  that checked cells print; without it every line counts as checked;
* every quantity whose value moved at all, with its *margin*: the distance from the value to the
  nearest rounding boundary of its printed digits (:meth:`ddmrc.book.report.Record.resolution`), divided by
  how far it moved.  A value printed as a bound (``below 5e-11``) has the margin bound / value.  A
  margin below 30 is listed as fragile: a machine that moves the value 30 times as far as this second
  configuration did would print another digit (a closed-loop simulation with quantisation moved
  by about twice as much on another processor).  Print such a quantity at a coarser resolution (a
  bound, fewer digits, ``digits=`` of :func:`ddmrc.book.report.record`) or make it less sensitive.
  Quantities whose lines only unchecked cells print are listed apart: they may move.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

from ddmrc.book import report

FRAGILE = 30.0


def _numbers(x):
    try:
        a = np.asarray(x, dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    return a if a.size and not np.issubdtype(np.asarray(x).dtype, np.bool_) else None


def margin(rec_a, rec_b):
    """(relative change, margin) of a pair of records of one quantity; margin inf if nothing moved."""
    a, b = _numbers(rec_a.ours), _numbers(rec_b.ours)
    if a is None or b is None or a.shape != b.shape:
        return 0.0, math.inf
    steps = rec_a.resolution()
    steps = np.atleast_1d(np.asarray([np.nan if q is None else q for q in np.atleast_1d(steps)], dtype=float))
    worst_rel, worst_margin = 0.0, math.inf
    for x, y, q in zip(a, b, np.broadcast_to(steps, a.shape)):
        if not (math.isfinite(x) and math.isfinite(y)) or x == y:
            continue
        worst_rel = max(worst_rel, abs(x - y) / max(abs(x), 1e-300))
        if not math.isfinite(q) or q <= 0:
            continue
        if abs(x) < q / 2:                                     # printed as a bound ("below q/2")
            worst_margin = min(worst_margin, q / 2 / max(abs(x), abs(y)))
            continue
        frac = x / q - math.floor(x / q)                       # position between two multiples of q
        to_boundary = abs(frac - 0.5) * q                      # rounding boundaries at (k + 1/2) q
        worst_margin = min(worst_margin, to_boundary / abs(x - y))
    return worst_rel, worst_margin


def checked_text(executed_dir):
    """Everything the checked cells of the executed notebooks printed, by notebook name."""
    out = {}
    for path in sorted(Path(executed_dir).glob("*.ipynb")):
        cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
        out[path.stem] = "\n".join(
            "".join("".join(o.get("text", "")) + "".join(o.get("data", {}).get("text/plain", ""))
                    for o in c.get("outputs", []))
            for c in cells if c["cell_type"] == "code" and "NBVAL_CHECK_OUTPUT" in "".join(c["source"]))
    return out


def main(ref_dir, other_dir, show_all=False, executed=None):
    ref = {s["notebook"]: s for s in report.load_records(ref_dir)}
    other = {s["notebook"]: s for s in report.load_records(other_dir)}
    if not ref:
        print(f"{ref_dir}: no records (run `make nbval` first)", file=sys.stderr)
        return 2
    printed = None if executed is None else checked_text(executed)
    failures, moved, unchecked, n = [], [], [], 0
    for nb in sorted(ref):
        if nb not in other:
            failures.append(f"{nb}: no records in {other_dir}")
            continue
        ra = [report.Record.from_dict(d) for d in ref[nb]["records"]]
        rb = [report.Record.from_dict(d) for d in other[nb]["records"]]
        if [r.quantity for r in ra] != [r.quantity for r in rb]:
            failures.append(f"{nb}: the two runs recorded different quantities")
            continue
        for x, y in zip(ra, rb):
            n += 1
            where = f"{nb} | {x.item} | {x.quantity}"
            is_checked = printed is None or str(x) in printed.get(nb, "")
            if x.status != y.status:
                failures.append(f"{where}: {x.status} -> {y.status}")
            elif str(x) != str(y) and is_checked:
                failures.append(f"{where}: prints {x.shown()!r} -> {y.shown()!r}")
            rel, m = margin(x, y)
            if rel > 0:
                (moved if is_checked else unchecked).append((m, rel, where, x.shown()))
    moved.sort(key=lambda t: t[0])
    fragile = [t for t in moved if t[0] < FRAGILE]
    print(f"{n} recorded quantities in {len(ref)} notebooks; {len(moved)} moved between the two runs, "
          f"{len(fragile)} with a margin below {FRAGILE:g}")
    for m, rel, where, shown in (moved if show_all else fragile):
        print(f"  margin {m:10.3g}  moved {rel:8.1e} (relative)  printed {shown:>12s}  {where[:150]}")
    if moved and not show_all:
        print(f"largest relative move: {max(t[1] for t in moved):.1e} (--all lists every quantity that moved)")
    if unchecked:
        unchecked.sort(key=lambda t: t[0])
        print(f"{len(unchecked)} more moved whose lines no checked cell prints (a record asserts its outcome "
              f"wherever it is called); the least robust:")
        for m, rel, where, shown in unchecked[:len(unchecked) if show_all else 5]:
            print(f"  margin {m:10.3g}  moved {rel:8.1e} (relative)  printed {shown[:40]:>12s}  {where[:150]}")
    for f in failures:
        print("CHANGED:", f, file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    argv = sys.argv[1:]
    executed = None
    if "--checked" in argv:
        k = argv.index("--checked")
        executed = Path(argv[k + 1])
        del argv[k:k + 2]
    args = [a for a in argv if not a.startswith("--")]
    if len(args) != 2:
        sys.exit(__doc__)
    sys.exit(main(Path(args[0]), Path(args[1]), "--all" in argv, executed))

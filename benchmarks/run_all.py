"""Every measurement of the book's Performance page (``book/performance.md``), in one run.

Three benchmarks run one after the other in one process on one machine, so their numbers can be
compared with each other:

(1) **FIR design at the FAMMDD scale of T §2.5**, with the closed-loop data of ``bench_cbt.py``
    (N = 150 x 4095 samples, causal instruments (2.48), l1 = 2047, SNR 10) and an FIR controller of
    100 .. 1500 parameters. The FIR-1500 is the design of T §2.5. Each size is designed

    * without constraint: ``ddmrc.cbt`` (Cholesky factor, closed form) against the straightforward
      cvxpy formulation ``minimize sum_squares(A rho - b)`` (Clarabel), with ddmrc's own ``A, b``;
    * with the stability constraint delta_N = 0.9 at all 2048 lines (3.16)/(3.19): ``ddmrc.cbt``
      (active-set method, the default) against ``method="direct"``, the whole SOCP (2048 cones,
      n variables) in one cvxpy + Clarabel call.

    Both sides start from the same DFTs of the raw signals (``Experiment.dft``, computed once). The
    ddmrc times are whole ``cbt`` calls (correlation problem, constraint, solve). The cvxpy times
    include building the same correlation problem (and constraint). The ddmrc FIR-1500 designs are
    also timed from the raw signals (``Experiment`` construction included).

(2) **DFT form (3.16) against the circulant LMI (3.26)** (Theorem 3.5) on the delay example of
    T §3.6.1 (G = q^-1, K = rho, M = 0.95 + 0.05 q^-1, Ms = 0.95 + 0.0475 q^-1, delta_N = 0.999,
    SNR 10, seed 0), as the record length grows as in T: (Np, N) = (63, 252), (127, 1016),
    (255, 2040), (1023, 8184). The DFT form is solved by the active-set method and as one SOCP. The LMI
    is solved with Clarabel (interior point) where its dense KKT block fits in the library's 6 GB
    limit, and with SCS (first order, tolerance 1e-7). Each LMI solve runs in a child process with a
    time cap (``--lmi-timeout``). T's Matlab times (YALMIP + SeDuMi, 3 GHz Mac, 2008) are put beside ours.

(3) **The book's execution time**: every notebook of ``book/_toc.yml`` executed with nbclient, as the
    book build does (kernel ``python3``, cwd ``notebooks/``, inline matplotlib). Nothing is written
    back to the notebooks. The notebooks themselves still write their reproduction records to
    ``_build/reproduction/`` and use the simulation caches in ``.ddmrc_cache/``. Whether those caches
    existed, and how large they were, is recorded with the times.

Run from the repository root::

    .venv/bin/python benchmarks/run_all.py            # the full run, 30 min or more on a quiet 2-core machine
    .venv/bin/python benchmarks/run_all.py --quick    # small sizes, short LMI cap, two notebooks (~2 min)
    .venv/bin/python benchmarks/run_all.py --report-only   # rebuild the page fragment and figures from the JSON

It writes ``benchmarks/results/performance.json`` (all numbers, with machine information and load
averages), ``book/performance_results.md`` (the Markdown fragment that ``book/performance.md``
includes) and the figures ``book/figures/performance/*.png``. Times are wall clock
(``time.perf_counter``). The ddmrc times are medians of repetitions. The cvxpy and LMI times come from
one solve each.
"""

import argparse
import datetime as dt
import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import bench_cbt as B  # noqa: E402  (the FAMMDD-scale scenario, timing and machine helpers)

import ddmrc  # noqa: E402
from ddmrc import plants, signals, structures  # noqa: E402
from ddmrc.correlation import correlation_problem  # noqa: E402
from ddmrc.plants import benchmarks as bm  # noqa: E402
from ddmrc.stability import lmi_memory_bytes, stability_constraint  # noqa: E402

SIZES = (100, 200, 400, 800, 1500)
DELTA_N = B.DELTA_N                        # 0.9, the FAMMDD designs of T §2.5
DELAY_CASES = ((6, 4), (7, 8), (8, 8), (10, 8))   # (nbits, periods): Np = 63, 127, 255, 1023
DELAY_DELTA_N, DELAY_SNR, DELAY_A = 0.999, 10, 0.05
LMI_MAX_MEMORY = 6e9                       # ddmrc.stability.solve_circulant_lmi's default limit for Clarabel
SCS_OPTS = {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 100000}
# T §3.6.1 (Matlab 7.4, YALMIP + SeDuMi, Mac 3 GHz, 5 GB; thesis 2010): seconds, or a remark
T_TIMES = {63: (0.7, 2.0), 127: (2.2, 13.0), 255: (3.0, "out of memory"), 1023: ("< 10", None)}
QUICK_NOTEBOOKS = ("ift_bindi", "compare_ift_cbt")

OUT_JSON = HERE / "results" / "performance.json"
OUT_MD = ROOT / "book" / "performance_results.md"
FIG_DIR = ROOT / "book" / "figures" / "performance"


def now():
    return dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat()


def load():
    return round(os.getloadavg()[0], 2)


def median_time(fn, reps):
    out, ts = B.timed(fn, reps)
    return out, B.summary(ts)


# --- (1) FIR design: ddmrc against the straightforward cvxpy formulation ---------------------------------

def _problem(sc, n, exp, delta_N):
    """The correlation criterion (and constraint) exactly as ``cbt`` builds them for ``bench_cbt.design``."""
    K = structures.fir(n - 1)
    prob, _, _ = correlation_problem(exp, sc["M"], K, l1=B.L1, instruments="causal", L="exact")
    con = None
    if delta_N is not None:
        con = stability_constraint(exp, K, delta_N=delta_N, Ms=None, frequencies=sc["frequencies"])
    return prob, con


def cvxpy_unconstrained(sc, n, exp):
    """``minimize ||A rho - b||^2`` written in cvxpy and solved by Clarabel (problem building included)."""
    import cvxpy as cp

    prob, _ = _problem(sc, n, exp, None)
    rho = cp.Variable(n)
    p = cp.Problem(cp.Minimize(cp.sum_squares(prob.A @ rho - prob.b)))
    p.solve(solver="CLARABEL")
    return {"rho": np.asarray(rho.value), "criterion": float(prob.criterion(rho.value)), "status": p.status}


def _rel(a, b):
    return float((a - b) / b)


def fir_sweep(sc, sizes, cvxpy_max, reps, raw_reps):
    exp = B.experiment(sc)
    exp.dft                                      # the same data reduction (DFTs of the raw signals) for all
    rows = []
    for n in sizes:
        row = {"n_params": n}
        ru, tu = median_time(lambda: B.design(sc, n, exp=exp), reps)
        rc, tc = median_time(lambda: B.design(sc, n, delta_N=DELTA_N, exp=exp), reps)
        row["unconstrained"] = {"ddmrc": {"time": tu, "criterion": ru.criterion, "delta_hat": ru.delta_hat,
                                          "stabilising": B.stabilises(sc["G"], ru.controller)}}
        row["constrained"] = {"ddmrc": {"time": tc, "criterion": rc.criterion, "n_active": rc.n_active,
                                        "iterations": int(rc.info["iterations"]),
                                        "working_set": int(len(rc.info["working_set"])),
                                        "max_violation": B.max_violation(rc),
                                        "stabilising": B.stabilises(sc["G"], rc.controller)}}
        if n <= cvxpy_max:
            cu, tcu = median_time(lambda: cvxpy_unconstrained(sc, n, exp), 1)
            row["unconstrained"]["cvxpy"] = {
                "time": tcu, "status": cu["status"], "criterion": cu["criterion"],
                "rel_criterion_diff": _rel(cu["criterion"], ru.criterion),
                "rel_rho_diff": float(np.linalg.norm(cu["rho"] - ru.rho) / np.linalg.norm(ru.rho))}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")      # Clarabel "may be inaccurate" on the big SOCP
                rd, td = median_time(lambda: B.design(sc, n, delta_N=DELTA_N, method="direct", exp=exp), 1)
            row["constrained"]["direct"] = {
                "time": td, "status": rd.status, "criterion": rd.criterion, "n_active": rd.n_active,
                "max_violation": B.max_violation(rd), "rel_criterion_diff": _rel(rd.criterion, rc.criterion),
                "rel_rho_diff": float(np.linalg.norm(rd.rho - rc.rho) / np.linalg.norm(rc.rho)),
                "same_active_set": bool(np.array_equal(rd.active, rc.active)),
                "stabilising": B.stabilises(sc["G"], rd.controller)}
        if n == B.N_PARAMS:                       # the FIR-1500 also from the raw signals
            _, traw_u = median_time(lambda: B.design(sc, n), raw_reps)
            _, traw_c = median_time(lambda: B.design(sc, n, delta_N=DELTA_N), raw_reps)
            row["unconstrained"]["ddmrc"]["time_from_raw"] = traw_u
            row["constrained"]["ddmrc"]["time_from_raw"] = traw_c
        u, c = row["unconstrained"], row["constrained"]
        print(f"  (1) n = {n:<5} unconstrained ddmrc {u['ddmrc']['time']['median']:.3f} s"
              + (f", cvxpy {u['cvxpy']['time']['median']:.2f} s" if "cvxpy" in u else "")
              + f" | constrained ddmrc {c['ddmrc']['time']['median']:.3f} s"
              + (f", direct SOCP {c['direct']['time']['median']:.2f} s" if "direct" in c else "")
              + f"  (load {load()})", flush=True)
        rows.append(row)
    return rows


# --- (2) DFT form (3.16) against the circulant LMI (3.26) --------------------------------------------------

def delay_setup(nbits, periods):
    """T §3.6.1's delay example with Np = 2^nbits - 1 and ``periods`` periods (as in notebooks/ch03_delay)."""
    G = bm.delay_plant()
    M, Ms = bm.delay_reference(DELAY_A), bm.delay_reference(DELAY_A, c=0.95)
    P = 2 ** nbits - 1
    e = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(nbits, periods), period=P,
                                    snr=DELAY_SNR, seed=0)
    kw = dict(l1=(P - 1) // 2, Ms=Ms, delta_N=DELAY_DELTA_N)
    return e, M, structures.fir(0), kw


def _lmi_child(nbits, periods, solver, queue):
    """Child process: one LMI design, timed as a whole ``cbt`` call (reduction and formulation included)."""
    try:
        e, M, K, kw = delay_setup(nbits, periods)
        opts = SCS_OPTS if solver == "SCS" else None
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = ddmrc.cbt(e, M, K, form="lmi", solver=solver, solver_options=opts, **kw)
        queue.put({"time": time.perf_counter() - t0, "rho": float(r.rho[0]), "status": r.status})
    except Exception as err:                      # noqa: BLE001 - reported in the table, the run goes on
        queue.put({"error": f"{type(err).__name__}: {err}"})


def lmi_solve(nbits, periods, solver, timeout):
    """Run :func:`_lmi_child` in a fresh process; stop it after ``timeout`` seconds."""
    ctx = mp.get_context("spawn")                # no fork of a process with BLAS threads
    q = ctx.Queue()
    p = ctx.Process(target=_lmi_child, args=(nbits, periods, solver, q))
    t0 = time.perf_counter()
    p.start()
    out = None
    try:
        out = q.get(timeout=timeout + 30)        # + start-up of the child (imports)
    except Exception:                            # noqa: BLE001 - queue.Empty: the cap was reached
        out = None
    wall = time.perf_counter() - t0
    if p.is_alive():
        p.terminate()
    p.join(10)
    if out is None or ("time" in out and out["time"] > timeout):
        return {"timeout": timeout, "wall": wall}
    return out


def dft_vs_lmi(cases, lmi_timeout, reps, lmi_max_np):
    rows = []
    for nbits, periods in cases:
        P = 2 ** nbits - 1
        e, M, K, kw = delay_setup(nbits, periods)
        ra, ta = median_time(lambda: ddmrc.cbt(e, M, K, **kw), reps)
        rd, td = median_time(lambda: ddmrc.cbt(e, M, K, method="direct", **kw), reps)
        row = {"Np": P, "N": P * periods, "rho": float(ra.rho[0]), "n_active": ra.n_active,
               "dft_active_set": {"time": ta},
               "dft_socp": {"time": td, "abs_rho_diff": abs(float(rd.rho[0] - ra.rho[0]))},
               "lmi_clarabel_memory_bytes": lmi_memory_bytes(P)}
        for solver, key in (("CLARABEL", "lmi_clarabel"), ("SCS", "lmi_scs")):
            if solver == "CLARABEL" and lmi_memory_bytes(P) > LMI_MAX_MEMORY:
                need = lmi_memory_bytes(P) / 1e9
                row[key] = {"skipped": f"needs {need:.0f} GB" if need < 1000 else f"needs {need / 1e3:.0f} TB"}
                continue
            if P > lmi_max_np:
                row[key] = {"skipped": "not run in this mode"}
                continue
            out = lmi_solve(nbits, periods, solver, lmi_timeout)
            if "rho" in out:
                out["abs_rho_diff"] = abs(out["rho"] - row["rho"])
            row[key] = out
        row["thesis"] = {"dft": T_TIMES[P][0], "lmi": T_TIMES[P][1]}
        print(f"  (2) Np = {P:<5} DFT active set {ta['median'] * 1e3:.1f} ms, one SOCP {td['median'] * 1e3:.1f} ms, "
              f"LMI Clarabel {_cell_lmi(row['lmi_clarabel'])}, SCS {_cell_lmi(row['lmi_scs'])}  (load {load()})",
              flush=True)
        rows.append(row)
    return rows


# --- (3) the book's notebooks --------------------------------------------------------------------------------

def toc_notebooks():
    import yaml

    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    out = []

    def walk(x):
        if isinstance(x, dict):
            f = x.get("file")
            if isinstance(f, str) and f.startswith("notebooks/"):
                out.append(f.split("/", 1)[1])
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
    walk(toc)
    return out


def cache_state():
    d = ROOT / ".ddmrc_cache"
    if not d.is_dir():
        return {"exists": False}
    sizes = {}
    for sub in sorted(p for p in d.iterdir() if p.is_dir()):
        sizes[sub.name] = sum(f.stat().st_size for f in sub.rglob("*") if f.is_file())
    return {"exists": True, "bytes": sizes}


def _cell_seconds(cell):
    ex = cell.get("metadata", {}).get("execution", {})
    try:
        t0 = dt.datetime.fromisoformat(ex["iopub.execute_input"])
        t1 = dt.datetime.fromisoformat(ex["shell.execute_reply"])
    except (KeyError, ValueError):
        return None
    return (t1 - t0).total_seconds()


def run_notebooks(names, timeout=1800):
    """Execute each notebook as the book build does (nbclient, cwd notebooks/), write nothing back."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    # as the Makefile does for the book: the kernel is this environment's python, with the inline backend
    env_bin = str(Path(sys.executable).parent)
    os.environ["PATH"] = env_bin + os.pathsep + os.environ.get("PATH", "")
    os.environ["JUPYTER_PREFER_ENV_PATH"] = "1"
    os.environ.pop("MPLBACKEND", None)
    rows = []
    for name in names:
        path = ROOT / "notebooks" / f"{name}.ipynb"
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                resources={"metadata": {"path": str(path.parent)}})
        t0 = time.perf_counter()
        status = "ok"
        try:
            client.execute()
        except CellExecutionError as err:
            status = f"error: {getattr(err, 'ename', type(err).__name__)}"
        except Exception as err:                  # noqa: BLE001 - timeouts, dead kernels: reported, go on
            status = f"error: {type(err).__name__}"
        t = time.perf_counter() - t0
        cells = [(k, _cell_seconds(c)) for k, c in enumerate(nb.cells) if c.cell_type == "code"]
        timed_cells = [(k, s) for k, s in cells if s is not None]
        slow = max(timed_cells, key=lambda ks: ks[1]) if timed_cells else (None, None)
        rows.append({"notebook": name, "time": t, "status": status, "code_cells": len(cells),
                     "slowest_cell": slow[0], "slowest_cell_time": slow[1], "load_after": load()})
        print(f"  (3) {name:<28} {t:7.1f} s  {status}  (load {load()})", flush=True)
    return rows


# --- machine --------------------------------------------------------------------------------------------

def git_state():
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return {"commit": head, "modified_files": len(dirty.splitlines())}
    except (OSError, subprocess.CalledProcessError):
        return {"commit": "unknown", "modified_files": None}


def mem_total():
    try:
        with open("/proc/meminfo") as f:
            return int(next(line.split()[1] for line in f if line.startswith("MemTotal"))) * 1024
    except (OSError, StopIteration, ValueError):
        return None


# --- figures ----------------------------------------------------------------------------------------------

def _med(d):
    return d["time"]["median"]


def figures(res, fig_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ddmrc.plotting.thesis_style()
    fig_dir.mkdir(parents=True, exist_ok=True)
    made = []
    rows = res.get("fir", [])
    if rows:
        fig, ax = plt.subplots(figsize=(6.0, 3.8))
        series = [("unconstrained", "ddmrc", "ddmrc, unconstrained (closed form)", dict(color="k", ls="-", marker="o")),
                  ("unconstrained", "cvxpy", "cvxpy sum_squares, unconstrained", dict(color="k", ls="--", marker="o",
                                                                                       mfc="w")),
                  ("constrained", "ddmrc", r"ddmrc, $\delta_N = 0.9$ (active set)",
                   dict(color="0.45", ls="-", marker="s")),
                  ("constrained", "direct", r"direct SOCP, $\delta_N = 0.9$ (one cvxpy call)",
                   dict(color="0.45", ls="--", marker="s", mfc="w"))]
        for case, meth, label, style in series:
            pts = [(r["n_params"], _med(r[case][meth])) for r in rows if meth in r[case]]
            if pts:
                x, y = zip(*pts)
                ax.loglog(x, y, label=label, **style)
        ax.set_xlabel("number of parameters (FIR length)")
        ax.set_ylabel("time [s]")
        ax.set_xticks([r["n_params"] for r in rows])
        ax.set_xticklabels([str(r["n_params"]) for r in rows])
        ax.minorticks_off()
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
        ax.set_title(f"FAMMDD-scale CbT, N = {B.PERIODS} x {B.NP} ({res['mode']} run)", fontsize=9)
        fig.savefig(fig_dir / "time_vs_parameters.png", dpi=120)
        plt.close(fig)
        made.append("time_vs_parameters.png")
    rows = res.get("lmi", [])
    if rows:
        fig, ax = plt.subplots(figsize=(6.0, 3.8))
        N = [r["N"] for r in rows]
        ax.loglog(N, [_med(r["dft_active_set"]) for r in rows], "k-o", label="DFT (3.16), ddmrc active set")
        ax.loglog(N, [_med(r["dft_socp"]) for r in rows], "k--o", mfc="w", label="DFT (3.16), one SOCP (Clarabel)")
        for key, label, style in (("lmi_clarabel", "LMI (3.26), Clarabel", dict(color="0.45", ls="-", marker="s")),
                                  ("lmi_scs", "LMI (3.26), SCS", dict(color="0.45", ls="--", marker="s", mfc="w"))):
            pts = [(r["N"], r[key]["time"]) for r in rows if "time" in r[key]]
            if pts:
                ax.loglog(*zip(*pts), label=label, **style)
            capped = [(r["N"], r[key]["timeout"]) for r in rows if "timeout" in r[key]]
            if capped:
                ax.loglog(*zip(*capped), ls="none", marker="^", color=style["color"], ms=8,
                          mfc=style.get("mfc", style["color"]), label=f"{label}: stopped at the cap")
        tp = [(r["N"], r["thesis"]["dft"]) for r in rows if isinstance(r["thesis"]["dft"], (int, float))]
        tl = [(r["N"], r["thesis"]["lmi"]) for r in rows if isinstance(r["thesis"]["lmi"], (int, float))]
        ax.loglog(*zip(*tp), ls=":", marker="x", color="k", label="T: DFT (Matlab, YALMIP + SeDuMi)")
        for r in rows:                               # T's "within 10 s": an upper bound
            d = r["thesis"]["dft"]
            if isinstance(d, str) and d.startswith("<"):
                ax.loglog([r["N"]], [float(d[1:])], ls="none", marker="v", color="k", mfc="w", ms=7)
                ax.annotate(f"T: DFT {d} s", (r["N"], float(d[1:])), xytext=(-8, 0), textcoords="offset points",
                            fontsize=7, ha="right", va="center")
        ax.loglog(*zip(*tl), ls=":", marker="+", color="0.45", ms=9, label="T: LMI (Matlab, YALMIP + SeDuMi)")
        for r in rows:
            if isinstance(r["thesis"]["lmi"], str):
                ax.annotate(f"T: LMI {r['thesis']['lmi']}", (r["N"], tl[-1][1]), fontsize=7, color="0.45",
                            ha="center", va="bottom")
        ax.set_xlabel("record length N")
        ax.set_ylabel("time [s]")
        ax.set_xticks(N)
        ax.set_xticklabels([f"{r['N']}\n(Np {r['Np']})" for r in rows], fontsize=8)
        ax.minorticks_off()
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=2)
        ax.set_title(f"T §3.6.1 delay example ({res['mode']} run)", fontsize=9)
        fig.savefig(fig_dir / "dft_vs_lmi.png", dpi=120)
        plt.close(fig)
        made.append("dft_vs_lmi.png")
    rows = res.get("notebooks", [])
    if rows:
        fig, ax = plt.subplots(figsize=(6.0, 0.35 * len(rows) + 1.0))
        names = [r["notebook"] for r in rows][::-1]
        ax.barh(names, [r["time"] for r in rows][::-1], color="0.6")
        ax.set_xlabel("execution time [s]")
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(axis="y", visible=False)
        ax.set_title(f"notebook execution, {res['mode']} run, total {sum(r['time'] for r in rows):.0f} s", fontsize=9)
        fig.savefig(fig_dir / "notebooks.png", dpi=120)
        plt.close(fig)
        made.append("notebooks.png")
    return made


# --- the page fragment --------------------------------------------------------------------------------------

def _s(t, digits=3):
    return "-" if t is None else f"{t:.{digits}f}"


def _t(d, key="median"):
    return d["time"][key]


def _cell_lmi(out):
    if "time" in out:
        return f"{out['time']:.2f} s"
    if "timeout" in out:
        return f"stopped at {out['timeout']:.0f} s"
    if "skipped" in out:
        return out["skipped"]
    return out.get("error", "?").split(":")[0]


def _slope(rows, case, meth, nmin=200):
    pts = [(r["n_params"], _med(r[case][meth])) for r in rows if meth in r[case] and r["n_params"] >= nmin]
    if len(pts) < 2:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def markdown(res, figs):
    m = res["machine"]
    quick = res["mode"] == "quick"
    L = ["% Generated by benchmarks/run_all.py from benchmarks/results/performance.json; do not edit.", ""]
    if quick:
        L += [":::{warning}",
              "These numbers come from a **quick run** (`run_all.py --quick`). It used smaller sizes, a short time "
              "cap for the LMI and only some of the notebooks, on a machine that other jobs were using. They check "
              "that the page builds. They are not the benchmark. The full run is `python benchmarks/run_all.py`.",
              ":::", ""]
    la = res["load"]
    L += [f"**Run**: {res['mode']} mode, started {res['started']} (UTC), {res['duration'] / 60:.1f} min, "
          f"commit {res['git']['commit']}"
          + (f" with {res['git']['modified_files']} modified tracked files" if res["git"].get("modified_files") else "")
          + ".", "",
          f"**Machine**: {m['cpu']}, {m['cpu_count']} CPUs, "
          + (f"{m['mem_total'] / 2 ** 30:.0f} GB memory; " if m.get("mem_total") else "")
          + f"Python {m['python']}, numpy {m['numpy']} ({m['blas']}), scipy {m['scipy']}, cvxpy {m['cvxpy']}, "
          f"Clarabel {m['clarabel']}, SCS {m.get('scs', '?')}; ddmrc's dense linear algebra on "
          f"{m['ddmrc_blas_threads']} BLAS thread(s).", "",
          "**Load average** (1 min) at the start of each part: "
          + ", ".join(f"{k} {v:.2f}" for k, v in la.items())
          + ". The machine has 2 cores. A load above 1 means that other jobs shared them, which slows every "
          "method and widens the spread.", ""]

    fir = res.get("fir", [])
    head = next((r for r in fir if r["n_params"] == B.N_PARAMS), None)
    L += ["### The FIR-1500 design of T §2.5", ""]
    if head is None:
        L += ["Not run in this mode.", ""]
    else:
        u, c = head["unconstrained"], head["constrained"]
        L += ["| design | ddmrc [s] | straightforward cvxpy [s] | ratio | agreement |",
              "| --- | --- | --- | --- | --- |"]
        if "cvxpy" in u:
            agree = (f"rel. J difference {u['cvxpy']['rel_criterion_diff']:.0e}, "
                     f"rel. rho difference {u['cvxpy']['rel_rho_diff']:.0e}")
            L.append(f"| unconstrained | {_s(_med(u['ddmrc']))} | {_s(_med(u['cvxpy']), 2)} | "
                     f"{_med(u['cvxpy']) / _med(u['ddmrc']):.0f} | {agree} |")
        else:
            L.append(f"| unconstrained | {_s(_med(u['ddmrc']))} | not run | | |")
        if "direct" in c:
            d = c["direct"]
            agree = (f"{c['ddmrc']['n_active']} / {d['n_active']} active lines"
                     f"{' (the same)' if d['same_active_set'] else ' (differ)'}, rel. J difference "
                     f"{d['rel_criterion_diff']:.0e}")
            L.append(f"| delta_N = {DELTA_N}, 2048 lines | {_s(_med(c['ddmrc']))} | {_s(_med(d), 1)} | "
                     f"{_med(d) / _med(c['ddmrc']):.0f} | {agree} |")
        else:
            L.append(f"| delta_N = {DELTA_N}, 2048 lines | {_s(_med(c['ddmrc']))} | not run in this mode | | "
                     f"{c['ddmrc']['n_active']} active lines |")
        L += ["", f"ddmrc from the raw signals (building the `Experiment`, its FFTs included): "
              f"{_s(u['ddmrc']['time_from_raw']['median'])} s unconstrained, "
              f"{_s(c['ddmrc']['time_from_raw']['median'])} s constrained "
              f"({c['ddmrc']['n_active']} active lines, {c['ddmrc']['iterations']} active-set iterations, "
              f"working set of {c['ddmrc']['working_set']} lines). The unconstrained FIR-1500 has "
              f"delta-hat = {u['ddmrc']['delta_hat']:.2f} and "
              f"{'stabilises' if u['ddmrc']['stabilising'] else 'does not stabilise'} the plant. The constrained "
              f"one {'stabilises' if c['ddmrc']['stabilising'] else 'does not stabilise'} it.", ""]

    L += ["### Time against the number of parameters", ""]
    if fir:
        if "time_vs_parameters.png" in figs:
            L += ["```{figure} figures/performance/time_vs_parameters.png", ":name: fig-perf-parameters",
                  ":width: 85%", "",
                  "Time of one FIR design at the FAMMDD scale against its number of parameters. Solid lines are "
                  "ddmrc and dashed lines the straightforward cvxpy formulations. Black is unconstrained, grey has "
                  "the stability constraint at 2048 lines.", "```", ""]
        L += ["| parameters | unconstrained: ddmrc [s] | cvxpy [s] | ratio | delta_N = 0.9: ddmrc [s] "
              "| direct SOCP [s] | ratio | active lines (ddmrc / direct) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for r in fir:
            u, c = r["unconstrained"], r["constrained"]
            cu = (f"{_s(_med(u['cvxpy']), 2)} | {_med(u['cvxpy']) / _med(u['ddmrc']):.0f}" if "cvxpy" in u
                  else "- | -")
            cd = (f"{_s(_med(c['direct']), 2)} | {_med(c['direct']) / _med(c['ddmrc']):.0f}" if "direct" in c
                  else "- | -")
            act = f"{c['ddmrc']['n_active']}" + (f" / {c['direct']['n_active']}" if "direct" in c else "")
            L.append(f"| {r['n_params']} | {_s(_med(u['ddmrc']))} | {cu} | {_s(_med(c['ddmrc']))} | {cd} | {act} |")
        slopes = [(lab, _slope(fir, case, meth)) for lab, case, meth in
                  (("ddmrc unconstrained", "unconstrained", "ddmrc"), ("cvxpy unconstrained", "unconstrained", "cvxpy"),
                   ("ddmrc constrained", "constrained", "ddmrc"), ("direct SOCP", "constrained", "direct"))]
        slopes = [(lab, s) for lab, s in slopes if s is not None]
        reps = fir[0]["constrained"]["ddmrc"]["time"]["reps"]
        L += ["", f"ddmrc times are medians of {reps} repetitions. The cvxpy times come from one solve each. "
              "'-' means not run in this mode."
              + (" Fitted growth exponents (time ~ n^p, from 200 parameters up): "
                 + ", ".join(f"{lab} p = {s:.1f}" for lab, s in slopes) + "." if slopes else ""), ""]
        bad = [r["n_params"] for r in fir if "direct" in r["constrained"]
               and not r["constrained"]["direct"]["same_active_set"]]
        worst = max((abs(r["constrained"]["direct"]["rel_criterion_diff"]) for r in fir
                     if "direct" in r["constrained"]), default=None)
        if worst is not None:
            L += [f"The two constrained solutions agree. Their criteria differ by at most {worst:.0e} (relative), and "
                  + ("the active sets are the same at every size." if not bad else f"the active sets differ at {bad}."),
                  ""]
    else:
        L += ["Not run in this mode.", ""]

    lmi = res.get("lmi", [])
    L += ["### The DFT form against the circulant LMI (Theorem 3.5)", ""]
    if lmi:
        if "dft_vs_lmi.png" in figs:
            L += ["```{figure} figures/performance/dft_vs_lmi.png", ":name: fig-perf-lmi", ":width: 85%", "",
                  "Time of the constrained design of the delay example (T §3.6.1) against the record length, for "
                  "the DFT form (black) and the circulant LMI (grey). The dotted lines are T's Matlab times from "
                  "another machine and era. Triangles mark LMI solves stopped at the time cap.", "```", ""]
        L += ["| Np | N | DFT, active set [ms] | DFT, one SOCP [ms] | LMI, Clarabel | LMI, SCS "
              "| largest rho difference | T: DFT [s] | T: LMI [s] |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        worst = 0.0
        for r in lmi:
            diffs = [r["dft_socp"]["abs_rho_diff"]] + [r[k]["abs_rho_diff"] for k in ("lmi_clarabel", "lmi_scs")
                                                       if "abs_rho_diff" in r[k]]
            worst = max(worst, *diffs)
            tdft, tlmi = r["thesis"]["dft"], r["thesis"]["lmi"]
            L.append(f"| {r['Np']} | {r['N']} | {_med(r['dft_active_set']) * 1e3:.1f} | "
                     f"{_med(r['dft_socp']) * 1e3:.1f} | {_cell_lmi(r['lmi_clarabel'])} | "
                     f"{_cell_lmi(r['lmi_scs'])} | {max(diffs):.0e} | {tdft} | {'-' if tlmi is None else tlmi} |")
        cap = res["settings"]["lmi_timeout"]
        L += ["", f"'largest rho difference' is the largest |rho - rho_DFT, active set| over the other forms that "
              f"finished in that row; over the whole table it is {worst:.0e} (at Np = {lmi[0]['Np']}, "
              f"rho = {lmi[0]['rho']:.4f}). Each LMI solve ran in its own process with a cap of {cap:.0f} s. "
              "Clarabel was attempted only where its dense KKT block (8 d^2 bytes, d = Np(2 Np + 1)) fits in "
              f"{LMI_MAX_MEMORY / 1e9:.0f} GB, the library's limit. T's times (Matlab 7.4, YALMIP + SeDuMi, a 3 GHz "
              "Mac with 5 GB, before 2010) come from another machine and another era. The comparison that carries "
              "over is the ratio within each row.", ""]
    else:
        L += ["Not run in this mode.", ""]

    nbs = res.get("notebooks", [])
    L += ["### The book's execution time", ""]
    if nbs:
        total = sum(r["time"] for r in nbs)
        cache = res.get("cache_before_notebooks", {})
        cdesc = ("present (" + ", ".join(f"{k} {v / 2 ** 20:.0f} MB" for k, v in cache.get("bytes", {}).items()) + ")"
                 if cache.get("exists") else "absent (every simulation ran)")
        n_all = len(res.get("toc_notebooks", nbs))
        L += [f"{len(nbs)} of the book's {n_all} notebooks executed one after the other with nbclient, as `make book` "
              f"does: **{total:.0f} s** ({total / 60:.1f} min) in all. The simulation caches in `.ddmrc_cache/` were "
              f"{cdesc}.", ""]
        if "notebooks.png" in figs:
            L += ["```{figure} figures/performance/notebooks.png", ":name: fig-perf-notebooks", ":width: 75%", "",
                  "Execution time of each notebook in the benchmark run.", "```", ""]
        L += ["| notebook | time [s] | code cells | slowest cell [s] | status |", "| --- | --- | --- | --- | --- |"]
        for r in nbs:
            L.append(f"| {r['notebook']} | {r['time']:.1f} | {r['code_cells']} | "
                     f"{_s(r['slowest_cell_time'], 1)} (cell {r['slowest_cell']}) | {r['status']} |")
        L.append(f"| **total** | **{total:.1f}** | | | |")
        missing = [n for n in res.get("toc_notebooks", []) if n not in {r["notebook"] for r in nbs}]
        if missing:
            L += ["", "Not executed in this run: " + ", ".join(missing) + "."]
        L.append("")
    else:
        L += ["Not run in this mode.", ""]
    return "\n".join(L)


# --- main ---------------------------------------------------------------------------------------------------

def write_report(res, out_md, fig_dir):
    figs = figures(res, fig_dir)
    out_md.write_text(markdown(res, figs))
    return figs


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true",
                   help="cvxpy up to 400 parameters (ddmrc at all sizes), 3 ddmrc repetitions, LMI up to Np = 127 "
                        "with a 30 s cap, two notebooks")
    p.add_argument("--sizes", default=None,
                   help=f"FIR parameters, comma separated (default {','.join(map(str, SIZES))})")
    p.add_argument("--cvxpy-max", type=int, default=None,
                   help="largest size at which the cvxpy formulations run (default: all; --quick: 400)")
    p.add_argument("--reps", type=int, default=None, help="repetitions of the ddmrc designs (default 5; --quick: 3)")
    p.add_argument("--lmi-timeout", type=float, default=None,
                   help="cap per LMI solve in seconds (default 120; --quick: 30)")
    p.add_argument("--lmi-max-np", type=int, default=None,
                   help="largest Np at which the LMI is attempted (default: all; --quick: 127)")
    p.add_argument("--delay-cases", default=None,
                   help="Np values of the DFT/LMI comparison, comma separated (default 63,127,255,1023)")
    p.add_argument("--notebooks", default=None,
                   help="'all' (default), 'none', or comma-separated notebook stems (--quick: "
                        f"{','.join(QUICK_NOTEBOOKS)})")
    p.add_argument("--skip", default="", help="parts to skip, comma separated: fir, lmi, notebooks")
    p.add_argument("--out", default=str(OUT_JSON))
    p.add_argument("--md", default=str(OUT_MD))
    p.add_argument("--fig-dir", default=str(FIG_DIR))
    p.add_argument("--report-only", action="store_true", help="rebuild --md and the figures from --out, run nothing")
    args = p.parse_args(argv)
    out, out_md, fig_dir = Path(args.out), Path(args.md), Path(args.fig_dir)
    if args.report_only:
        res = json.loads(out.read_text())
        figs = write_report(res, out_md, fig_dir)
        print(f"wrote {out_md} and {', '.join(figs)}")
        return 0

    quick = args.quick
    sizes = [int(s) for s in (args.sizes or ",".join(map(str, SIZES))).split(",") if s.strip()]
    cvxpy_max = args.cvxpy_max if args.cvxpy_max is not None else (400 if quick else max(sizes))
    reps = args.reps or (3 if quick else 5)
    raw_reps = 1 if quick else 3
    lmi_timeout = args.lmi_timeout or (30.0 if quick else 120.0)
    lmi_max_np = args.lmi_max_np or (127 if quick else 1023)
    want_np = [int(s) for s in args.delay_cases.split(",")] if args.delay_cases else None
    cases = [c for c in DELAY_CASES if want_np is None or 2 ** c[0] - 1 in want_np]
    toc = toc_notebooks()
    nb_arg = args.notebooks or (",".join(QUICK_NOTEBOOKS) if quick else "all")
    notebooks = toc if nb_arg == "all" else [] if nb_arg == "none" else [s.strip() for s in nb_arg.split(",")]
    unknown = [n for n in notebooks if not (ROOT / "notebooks" / f"{n}.ipynb").exists()]
    if unknown:
        p.error(f"--notebooks: no notebooks/{unknown[0]}.ipynb; give stems such as {toc[0]}")
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    if skip - {"fir", "lmi", "notebooks"}:
        p.error(f"--skip: unknown part(s) {sorted(skip - {'fir', 'lmi', 'notebooks'})}; use fir, lmi, notebooks")

    ddmrc.solve.set_blas_threads(1)                   # the library's default, as in bench_cbt.py
    info = B.machine_info()
    info["ddmrc_blas_threads"] = ddmrc.solve.problem.BLAS_THREADS
    info["mem_total"] = mem_total()
    try:
        import scs
        info["scs"] = scs.__version__
    except ImportError:
        info["scs"] = "not installed"
    t_start = time.perf_counter()
    res = {"mode": "quick" if quick else "full", "started": now(), "git": git_state(), "machine": info,
           "settings": {"sizes": sizes, "cvxpy_max": cvxpy_max, "reps": reps, "raw_reps": raw_reps,
                        "lmi_timeout": lmi_timeout, "lmi_max_np": lmi_max_np,
                        "delay_cases": [[2 ** a - 1, a, b] for a, b in cases],
                        "delta_N": DELTA_N, "delay_delta_N": DELAY_DELTA_N, "scs_options": SCS_OPTS,
                        "fir_data": {"N": B.NP * B.PERIODS, "Np": B.NP, "l1": B.L1, "snr": B.SNR,
                                     "instruments": "causal",
                                     "scheme": "closed loop (bench_cbt.closed_loop_scenario)"}},
           "toc_notebooks": toc, "load": {"start": load()}}
    print(f"{info['cpu']}, {info['cpu_count']} CPUs, load {load()}; mode {res['mode']}", flush=True)

    if "fir" not in skip:
        sc = B.closed_loop_scenario()
        B.design(sc, 200, delta_N=DELTA_N)               # warm-up (imports, FFT plans, cvxpy), not timed
        cvxpy_unconstrained(sc, 100, B.experiment(sc))
        res["load"]["FIR sweep"] = load()
        res["fir"] = fir_sweep(sc, sizes, cvxpy_max, reps, raw_reps)
    if "lmi" not in skip:
        res["load"]["DFT/LMI"] = load()
        res["lmi"] = dft_vs_lmi(cases, lmi_timeout, reps, lmi_max_np)
    if "notebooks" not in skip and notebooks:
        res["load"]["notebooks"] = load()
        res["cache_before_notebooks"] = cache_state()
        res["notebooks"] = run_notebooks(notebooks)
    res["load"]["end"] = load()
    info["loadavg_end"] = list(os.getloadavg())
    res["duration"] = time.perf_counter() - t_start

    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1, default=float) + "\n")
    figs = write_report(res, out_md, fig_dir)
    print(f"wrote {out}, {out_md} and {', '.join(figs)} in {res['duration'] / 60:.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())

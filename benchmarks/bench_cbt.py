"""Benchmark of ddmrc.cbt at the FAMMDD scale of T §2.5.

N = 150 x 4095 samples (PRBS, nbits = 12, amplitude 0.24), an FIR controller of 1500 parameters,
causal instruments (2.48) with l1 = (Np - 1)/2 = 2047 and two-sided instruments (2.29) with the same
l1, the stability constraint delta_N = 0.9 at ~2048 DFT lines.  Two tuning schemes:

* open loop (T Fig 2.1): a stable, lightly damped plant with a resonance,
  ``G = g q^-1 (1 + q^-1) / ((1 - 0.95 q^-1)(1 - 2 r cos(0.2) q^-1 + r^2 q^-2))``, r = 0.995
  (damping ~0.025 at 0.2 rad/sample), unit static gain; ``M = 0.1 q^-1 / (1 - 0.9 q^-1)``.  The
  constraint uses ddmrc's default lines k = 1..2047: at DC ``Delta(1) = M(1) = 1`` for every FIR
  controller (``1 - M`` vanishes there), so a DC constraint is infeasible for any delta_N < 1.
* closed loop (T Fig 2.2), as on the robot of §2.5: a double integrator with a resonance
  (0.3 rad/sample, damping 0.02, zero-order hold) in a loop with a stabilising lead controller
  (crossover ~0.02 rad/sample); ``M = 0.01 q^-1 / (1 - 0.9 q^-1)^2``; the constraint (3.19) at all
  2048 lines k = 0..2047, DC included (``frequencies = 2 pi arange(2048)/4095``).

White output noise with SNR = 10 (variance ratio) in both.  The unconstrained FIR designs violate
the constraint (delta-hat > 1 at the lowest lines and at a few noisy lines), so the constrained
designs have active constraints.

Cases:

(a) unconstrained, timed from the raw signals: Experiment construction, period averaging, FFTs,
    forming A, least squares (and the constraint estimate that cbt reports as delta-hat);
(b) with delta_N = 0.9 (active-set method);
(c) ``method="direct"`` (the full SOCP in one cvxpy + Clarabel call) beside the active-set method on
    the closed-loop data with fewer parameters: times, ratio, agreement of the optima.

Run from the repository root::

    .venv/bin/python benchmarks/bench_cbt.py            # full run (~2-4 min; the direct SOCPs dominate)
    .venv/bin/python benchmarks/bench_cbt.py --quick    # one repetition, direct at 200 parameters only

It prints a table, writes ``benchmarks/results.json`` and ``benchmarks/RESULTS.md`` (which also
takes in ``benchmarks/results_direct.json`` from a ``--direct-only`` run, e.g. the ~10 min direct SOCP
at 1500 parameters).
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time
import warnings
from pathlib import Path

import control
import numpy as np

import ddmrc
from ddmrc import Experiment, plants, qtf, signals, structures
from ddmrc.systems import characteristic_polynomial, qcoeffs

NBITS, PERIODS, AMPLITUDE = 12, 150, 0.24
NP = 2 ** NBITS - 1
L1 = (NP - 1) // 2
N_PARAMS = 1500
DELTA_N = 0.9
SNR = 10.0
TARGET_A, TARGET_B = 2.0, 15.0
HERE = Path(__file__).resolve().parent


# --- scenarios -----------------------------------------------------------------------------------

def open_loop_scenario(seed=1):
    """Stable lightly damped plant with a resonance, open-loop data (T Fig 2.1)."""
    rr, th = 0.995, 0.2
    den = np.convolve([1, -0.95], [1, -2 * rr * np.cos(th), rr ** 2])
    num = np.array([0, 1, 1.0])
    G = qtf(num * den.sum() / num.sum(), den, 1.0)
    M = qtf([0, 0.1], [1, -0.9], 1.0)
    r = signals.prbs(NBITS, PERIODS, amplitude=AMPLITUDE)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), r, period=NP, snr=SNR, seed=seed)
    return {"name": "open loop", "G": G, "M": M, "r": exp.r, "y": exp.y, "u1": None, "frequencies": None,
            "lines": "k = 1..2047 (default; DC left out, Delta(1) = M(1) = 1 for every FIR)",
            "snr": float(exp.info["snr"])}


def closed_loop_scenario(seed=1):
    """Double integrator with a resonance in a loop with a stabilising lead controller (T Fig 2.2)."""
    wr, zr = 0.3, 0.02
    Gc = control.tf([wr ** 2], [1, 2 * zr * wr, wr ** 2]) * control.tf([1], [1, 0, 0])
    G = qtf(*qcoeffs(control.sample_system(Gc, 1.0, "zoh")), 1.0)
    wc = 0.02                                        # lead (1 + s/(wc/3)) / (1 + s/(3 wc)), |KG| = 1 at wc
    Kc = (wc ** 2 / 3) * control.tf([3 / wc, 1], [1 / (3 * wc), 1])
    Ks = qtf(*qcoeffs(control.sample_system(Kc, 1.0, "tustin")), 1.0)
    a = 0.9
    M = qtf([0, (1 - a) ** 2], np.convolve([1, -a], [1, -a]), 1.0)
    r = signals.prbs(NBITS, PERIODS, amplitude=AMPLITUDE)
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), Ks, r, period=NP, snr=SNR, seed=seed)
    return {"name": "closed loop", "G": G, "M": M, "Ks": Ks, "r": exp.r, "y": exp.y, "u1": exp.u1,
            "frequencies": 2 * np.pi * np.arange(L1 + 1) / NP,
            "lines": "k = 0..2047 (all, DC included)", "snr": float(exp.info["snr"])}


def experiment(sc):
    return Experiment(sc["r"], sc["y"], u1=sc["u1"], Ts=1.0, period=NP)


def design(sc, n_params=N_PARAMS, instruments="causal", delta_N=None, method="active-set", exp=None):
    exp = experiment(sc) if exp is None else exp
    return ddmrc.cbt(exp, sc["M"], structures.fir(n_params - 1), l1=L1, instruments=instruments,
                     delta_N=delta_N, frequencies=sc["frequencies"], method=method)


def stabilises(G, K, nfft=1 << 18):
    """Closed-loop stability by the argument principle (np.roots of a degree-1500 polynomial is slow).

    The loop is stable iff the characteristic polynomial ``P(x)`` (in ``x = q^-1``) has no zero in
    ``|x| <= 1``, i.e. iff ``P(e^{j theta})`` does not wind around 0.
    """
    p = characteristic_polynomial(G, K)
    vals = np.fft.ifft(p, nfft) * nfft              # P(e^{j 2 pi n / nfft})
    if np.min(np.abs(vals)) < 1e-12 * np.max(np.abs(vals)):
        return False
    dphi = np.angle(vals[np.r_[1:nfft, 0]] / vals)
    return bool(round(dphi.sum() / (2 * np.pi)) == 0)


# --- timing helpers --------------------------------------------------------------------------------

def timed(fn, reps):
    ts, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, ts


def summary(ts):
    return {"median": statistics.median(ts), "min": min(ts), "max": max(ts), "reps": len(ts),
            "all": [round(t, 4) for t in ts]}


def machine_info():
    info = {"python": platform.python_version(), "platform": platform.platform(),
            "cpu_count": os.cpu_count(), "numpy": np.__version__}
    try:
        with open("/proc/cpuinfo") as f:
            info["cpu"] = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        info["cpu"] = platform.processor()
    try:
        cfg = np.show_config(mode="dicts")["Build Dependencies"]
        info["blas"] = f"{cfg['blas'].get('name')} {cfg['blas'].get('version')}"
        info["lapack"] = f"{cfg['lapack'].get('name')} {cfg['lapack'].get('version')}"
    except Exception:                                  # noqa: BLE001 - informational only
        info["blas"] = "unknown"
    import clarabel
    import cvxpy
    import scipy
    info.update(scipy=scipy.__version__, cvxpy=cvxpy.__version__, clarabel=clarabel.__version__,
                ddmrc=ddmrc.__version__)
    info["threads_env"] = {k: os.environ[k] for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
                           if k in os.environ}
    try:
        from threadpoolctl import threadpool_info
        info["blas_pools"] = [f"{d['internal_api']} {d.get('version')} ({d['filepath'].rsplit('/', 1)[-1]}): "
                              f"{d['num_threads']} thread{'s' if d['num_threads'] != 1 else ''}"
                              for d in threadpool_info()]
    except ImportError:
        info["blas_pools"] = ["threadpoolctl not installed"]
    info["loadavg_start"] = list(os.getloadavg())
    return info


def active_lines(res):
    k = np.rint(res.frequencies[res.active] * NP / (2 * np.pi)).astype(int)
    return k.tolist()


def max_violation(res, delta_N=DELTA_N):
    """max_k |Delta-hat_k| - delta_N over every constraint frequency (<= 0: all constraints hold)."""
    return float(np.max(np.abs(res.Delta_hat)) - delta_N)


# --- cases ------------------------------------------------------------------------------------------

def case_a(scenarios, reps):
    rows = []
    for sc in scenarios:
        for inst in ("causal", "two-sided"):
            res, ts = timed(lambda: design(sc, instruments=inst), reps)
            t_exp, _ = timed(lambda: experiment(sc), 1)
            rows.append({"scheme": sc["name"], "instruments": inst, "n_params": N_PARAMS,
                         "A_shape": list(res.info["problem"].A.shape), "time": summary(ts),
                         "breakdown_last": {k: round(v, 4) for k, v in res.timings.items()},
                         "criterion": res.criterion, "delta_hat": res.delta_hat,
                         "stabilising": stabilises(sc["G"], res.controller)})
            print(f"  (a) {sc['name']:<11} {inst:<9} median {rows[-1]['time']['median']:.3f} s", flush=True)
    return rows


def case_b(scenarios, reps, unc):
    rows = []
    for sc in scenarios:
        for inst in ("causal", "two-sided"):
            res, ts = timed(lambda: design(sc, instruments=inst, delta_N=DELTA_N), reps)
            J0 = next(u["criterion"] for u in unc if u["scheme"] == sc["name"] and u["instruments"] == inst)
            rows.append({"scheme": sc["name"], "instruments": inst, "n_params": N_PARAMS,
                         "n_frequencies": int(res.frequencies.size), "lines": sc["lines"],
                         "time": summary(ts), "breakdown_last": {k: round(v, 4) for k, v in res.timings.items()},
                         "n_active": res.n_active, "active_lines": active_lines(res),
                         "iterations": int(res.info["iterations"]),
                         "working_set": int(len(res.info["working_set"])),
                         "delta_hat": res.delta_hat, "max_violation": max_violation(res),
                         "criterion": res.criterion, "criterion_unconstrained": J0,
                         "stabilising": stabilises(sc["G"], res.controller)})
            print(f"  (b) {sc['name']:<11} {inst:<9} median {rows[-1]['time']['median']:.3f} s, "
                  f"{res.n_active} active", flush=True)
    return rows


def case_c(sc, sizes, reps, reps_direct):
    rows = []
    exp = experiment(sc)
    exp.dft                                           # the same data reduction for both methods
    for n in sizes:
        ra, ta = timed(lambda: design(sc, n, delta_N=DELTA_N, exp=exp), reps)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")           # Clarabel "may be inaccurate" on the big SOCP
            rd, td = timed(lambda: design(sc, n, delta_N=DELTA_N, method="direct", exp=exp), reps_direct)
        sa, sd = summary(ta), summary(td)
        rows.append({
            "scheme": sc["name"], "instruments": "causal", "n_params": n, "n_frequencies": int(ra.frequencies.size),
            "active_set": {"time": sa, "solve_last": round(ra.timings["solve"], 4), "n_active": ra.n_active,
                           "iterations": int(ra.info["iterations"]), "working_set": int(len(ra.info["working_set"])),
                           "criterion": ra.criterion, "delta_hat": ra.delta_hat, "max_violation": max_violation(ra)},
            "direct": {"time": sd, "solve_last": round(rd.timings["solve"], 4), "n_active": rd.n_active,
                       "criterion": rd.criterion, "delta_hat": rd.delta_hat, "max_violation": max_violation(rd),
                       "status": rd.status},
            "ratio": sd["median"] / sa["median"],
            "rel_criterion_diff": (rd.criterion - ra.criterion) / ra.criterion,
            "rel_rho_diff": float(np.linalg.norm(rd.rho - ra.rho) / np.linalg.norm(ra.rho)),
            "same_active_set": bool(np.array_equal(ra.active, rd.active)),
        })
        print(f"  (c) n = {n:<5} active-set {sa['median']:.3f} s, direct {sd['median']:.2f} s", flush=True)
    return rows


# --- report -----------------------------------------------------------------------------------------

def fmt_time(t):
    return f"{t['median']:.3f}" + (f" ({t['min']:.3f}-{t['max']:.3f})" if t["reps"] > 1 else "")


def markdown(res, extra=None):
    m = res["machine"]
    L = ["# ddmrc CbT benchmark results (FAMMDD scale, T §2.5)", "",
         "Generated by `benchmarks/bench_cbt.py`; see `benchmarks/README.md` for the problem. "
         "Times in seconds, wall clock (`time.perf_counter`), median (min-max) of the repetitions.", "",
         f"Machine: {m['cpu']}, {m['cpu_count']} CPUs; numpy {m['numpy']} with BLAS {m['blas']}; "
         f"scipy {m['scipy']}, cvxpy {m['cvxpy']}, Clarabel {m['clarabel']}; Python {m['python']}. "
         f"BLAS pools: {'; '.join(m['blas_pools'])}; ddmrc.solve.BLAS_THREADS = {m['ddmrc_blas_threads']}. "
         f"Load average at start {m['loadavg_start'][0]:.2f}, at end {m['loadavg_end'][0]:.2f} "
         "(other jobs may share the cores: a high load widens the spread).", "",
         f"Data: N = {PERIODS} x {NP} samples, PRBS nbits = {NBITS}, amplitude {AMPLITUDE}, SNR = {SNR:g}; "
         f"FIR with {N_PARAMS} parameters, l1 = {L1}.", "",
         f"## (a) Unconstrained, from the raw signals (target < {TARGET_A:g} s)", "",
         "| scheme | instruments | A | time [s] | reduce / solve (last) | delta-hat | K stabilises G |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["a"]:
        b = r["breakdown_last"]
        L.append(f"| {r['scheme']} | {r['instruments']} | {r['A_shape'][0]} x {r['A_shape'][1]} | "
                 f"{fmt_time(r['time'])} | {b['reduce']:.3f} / {b['solve']:.3f} | {r['delta_hat']:.3f} | "
                 f"{'yes' if r['stabilising'] else 'no'} |")
    L += ["", f"## (b) Stability constraint delta_N = {DELTA_N} (target < {TARGET_B:g} s)", "",
          "| scheme | instruments | lines | time [s] | reduce / solve (last) | active | iterations | working set "
          "| max(abs(Delta-hat)) - delta_N | J / J_unconstrained | K stabilises G |",
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["b"]:
        b = r["breakdown_last"]
        L.append(f"| {r['scheme']} | {r['instruments']} | {r['n_frequencies']} | {fmt_time(r['time'])} | "
                 f"{b['reduce']:.3f} / {b['solve']:.3f} | {r['n_active']} | {r['iterations']} | {r['working_set']} | "
                 f"{r['max_violation']:.1e} | {r['criterion'] / r['criterion_unconstrained']:.4f} | "
                 f"{'yes' if r['stabilising'] else 'no'} |")
    L += ["", "Active lines k (w = 2 pi k / 4095):", ""]
    for r in res["b"]:
        L.append(f"- {r['scheme']}, {r['instruments']}: {r['active_lines']}")
    L += ["", "## (c) Direct SOCP (cvxpy + Clarabel) against the active-set method", "",
          f"Closed-loop data, causal instruments, delta_N = {DELTA_N}, 2048 constraint lines; the same data "
          "reduction for both (times are whole `cbt` calls: reduce + solve).", ""]
    L += c_table(res["c"])
    if extra:
        me = extra["machine"]
        L += ["", f"Separate run (`--direct-only --direct-sizes {','.join(str(r['n_params']) for r in extra['c'])}`), "
              f"load average {me['loadavg_start'][0]:.2f} at start, {me['loadavg_end'][0]:.2f} at end:", ""]
        L += c_table(extra["c"])
    L += ["", "rel. J difference = (J_direct - J_active-set) / J_active-set; max violation = "
          "max_k abs(Delta-hat_k) - delta_N over all constraint lines (negative: every constraint holds).", ""]
    return "\n".join(L)


def c_table(rows):
    L = ["| parameters | active-set [s] | direct [s] | ratio | active (a-s / direct) | rel. J difference "
         "| rel. rho difference | max violation a-s / direct |",
         "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        a, d = r["active_set"], r["direct"]
        L.append(f"| {r['n_params']} | {fmt_time(a['time'])} | {fmt_time(d['time'])} | {r['ratio']:.0f} | "
                 f"{a['n_active']} / {d['n_active']}{'' if r['same_active_set'] else ' (differ)'} | "
                 f"{r['rel_criterion_diff']:.1e} | {r['rel_rho_diff']:.1e} | "
                 f"{a['max_violation']:.1e} / {d['max_violation']:.1e} |")
    return L


def print_table(res):
    print()
    print(f"{'case':<5}{'scheme':<13}{'instr.':<11}{'n':>6}{'median [s]':>12}{'min [s]':>10}  notes")
    for r in res["a"]:
        print(f"{'(a)':<5}{r['scheme']:<13}{r['instruments']:<11}{r['n_params']:>6}{r['time']['median']:>12.3f}"
              f"{r['time']['min']:>10.3f}  delta-hat {r['delta_hat']:.3f}, stabilising {r['stabilising']}")
    for r in res["b"]:
        print(f"{'(b)':<5}{r['scheme']:<13}{r['instruments']:<11}{r['n_params']:>6}{r['time']['median']:>12.3f}"
              f"{r['time']['min']:>10.3f}  {r['n_active']} active of {r['n_frequencies']}, {r['iterations']} it., "
              f"max viol {r['max_violation']:.1e}, J/J0 {r['criterion'] / r['criterion_unconstrained']:.4f}, "
              f"stabilising {r['stabilising']}")
    for r in res["c"]:
        a, d = r["active_set"], r["direct"]
        print(f"{'(c)':<5}{r['scheme']:<13}{'causal':<11}{r['n_params']:>6}{a['time']['median']:>12.3f}"
              f"{a['time']['min']:>10.3f}  direct {d['time']['median']:.2f} s (x{r['ratio']:.1f}), active "
              f"{a['n_active']}/{d['n_active']}, dJ {r['rel_criterion_diff']:.1e}, drho {r['rel_rho_diff']:.1e}, "
              f"viol {a['max_violation']:.1e}/{d['max_violation']:.1e}")
    print()
    worst_a = max(r["time"]["median"] for r in res["a"])
    worst_b = max(r["time"]["median"] for r in res["b"])
    print(f"targets: (a) {worst_a:.2f} s < {TARGET_A:g} s: {worst_a < TARGET_A};  "
          f"(b) {worst_b:.2f} s < {TARGET_B:g} s: {worst_b < TARGET_B}")



def write_section(path, text):
    """Replace this script's top-level section (its first ``# `` heading) in ``path``, keeping the others."""
    head = text.splitlines()[0]
    sections, cur = [], []
    if path.exists():
        for line in path.read_text().splitlines(keepends=True):
            if line.startswith("# ") and cur:
                sections.append("".join(cur))
                cur = []
            cur.append(line)
        if cur:
            sections.append("".join(cur))
    body = text if text.endswith("\n") else text + "\n"
    out = [body if sec.splitlines()[0] == head else sec for sec in sections]
    if not any(sec.splitlines()[0] == head for sec in sections):
        out.insert(0, body)
    path.write_text("".join(s if s.endswith("\n\n") or k == len(out) - 1 else s + "\n" for k, s in enumerate(out)))

def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="one repetition, direct SOCP at 200 parameters only")
    p.add_argument("--reps", type=int, default=None, help="repetitions of (a) (default 5; (b) and (c) use 3)")
    p.add_argument("--direct-sizes", default=None,
                   help="parameters for (c), comma separated (default 200,400,800; '' skips (c))")
    p.add_argument("--blas-threads", default="1",
                   help="ddmrc.solve.set_blas_threads for the run: an integer, or 'default' for the BLAS default "
                        "(the library's default is 1)")
    p.add_argument("--direct-only", action="store_true",
                   help="run only (c) (e.g. --direct-sizes 1500, ~10 min) and write --out-direct; the main run's "
                        "RESULTS.md includes that file when it exists")
    p.add_argument("--out-direct", default=str(HERE / "results_direct.json"))
    p.add_argument("--report-only", action="store_true", help="rebuild --md from --out (and --out-direct), run nothing")
    p.add_argument("--out", default=str(HERE / "results.json"))
    p.add_argument("--md", default=str(HERE / "RESULTS.md"))
    args = p.parse_args(argv)
    reps_a = args.reps or (1 if args.quick else 5)
    reps_b = 1 if args.quick else min(reps_a, 3)
    sizes = args.direct_sizes if args.direct_sizes is not None else ("200" if args.quick else "200,400,800")
    sizes = [int(s) for s in sizes.split(",") if s.strip()]

    extra = Path(args.out_direct)
    if args.report_only:
        res = json.loads(Path(args.out).read_text())
        print_table(res)
        write_section(Path(args.md), markdown(res, json.loads(extra.read_text()) if extra.exists() else None))
        print(f"wrote {args.md}")
        return 0
    ddmrc.solve.set_blas_threads(None if args.blas_threads == "default" else int(args.blas_threads))
    info = machine_info()
    info["ddmrc_blas_threads"] = ddmrc.solve.problem.BLAS_THREADS
    print(f"{info['cpu']}, {info['cpu_count']} CPUs, BLAS {info['blas']}, load {info['loadavg_start'][0]:.2f}")
    scenarios = [open_loop_scenario(), closed_loop_scenario()]
    # warm up: imports (cvxpy), allocator, FFT plans; not timed
    design(scenarios[1], 200, delta_N=DELTA_N)
    res = {"machine": info, "setup": {"Np": NP, "periods": PERIODS, "N": NP * PERIODS, "nbits": NBITS,
                                      "amplitude": AMPLITUDE, "snr": SNR, "l1": L1, "n_params": N_PARAMS,
                                      "delta_N": DELTA_N,
                                      "scenarios": {s["name"]: {"lines": s["lines"], "snr": s["snr"]}
                                                    for s in scenarios}}}
    if args.direct_only:
        res["c"] = case_c(scenarios[1], sizes, reps_b, 1)
        info["loadavg_end"] = list(os.getloadavg())
        Path(args.out_direct).write_text(json.dumps(res, indent=1, default=float) + "\n")
        print(f"wrote {args.out_direct}")
        return 0
    res["a"] = case_a(scenarios, reps_a)
    res["b"] = case_b(scenarios, reps_b, res["a"])
    res["c"] = case_c(scenarios[1], sizes, reps_b, 1) if sizes else []
    info["loadavg_end"] = list(os.getloadavg())
    print_table(res)
    Path(args.out).write_text(json.dumps(res, indent=1, default=float) + "\n")
    write_section(Path(args.md), markdown(res, json.loads(extra.read_text()) if extra.exists() else None))
    print(f"wrote {args.out} and {args.md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

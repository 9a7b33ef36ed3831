"""Write notebooks/data/example_flexible_transmission.csv: SIMULATED open-loop data for notebooks/own_data.ipynb.

Usage: python tools/make_example_csv.py [output.csv]

The plant is the minimum-phase flexible transmission of T §3.6.2 (``ddmrc.plants.benchmarks.flexible_transmission``),
run in open loop (T Fig 2.1) as an engineer would on a machine: the logger starts with the excitation, from rest, so
the first period holds the transient.  The excitation is T's PRBS (period 255, amplitude 1), repeated 9 times
(1 transient period + 8 periods: 4 to design, 4 to test).  White noise is added at the output with T's
signal-to-noise ratio 10 (variance of the noise-free steady-state output over the noise variance).  T works in
samples; the file gives the samples a time column with Ts = 0.05 s.  Seed fixed (SEED below).

Columns: t [s], r (the excitation), u (the plant input: u = r in open loop), y (the measured output, 6 significant
digits).  The file starts with '#' comment lines that say it is simulated.
"""

import os
import sys

import numpy as np

from ddmrc import signals, systems
from ddmrc.plants import benchmarks

SEED = 9                     # fixed before looking at the data
TS = 0.05                    # s
NBITS, PERIODS = 8, 9        # PRBS period 2^8 - 1 = 255; 1 transient period + 8
SNR = 10.0

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT = os.path.join(HERE, "..", "notebooks", "data", "example_flexible_transmission.csv")


def make(path=DEFAULT):
    """Simulate the experiment and write the CSV file; returns the arrays (t, r, u, y, y0, v)."""
    G = benchmarks.flexible_transmission(TS)
    r = signals.prbs(NBITS, periods=PERIODS)
    P = r.size // PERIODS
    y0 = systems.lsim(G, r)                                  # from rest: a transient in the first period
    steady = systems.lsim_periodic(G, r[:P])                 # the periodic steady state, to set the SNR
    sigma = signals.snr_noise_std(steady, SNR)
    v = sigma * np.random.default_rng(SEED).standard_normal(r.size)
    y = y0 + v
    t = TS * np.arange(r.size)
    u = r.copy()
    header = [
        "# SIMULATED data, not a measurement. Written by tools/make_example_csv.py (ddmrc) for notebooks/own_data.",
        "# Plant: the flexible transmission of van Heusden (2010) Sec. 3.6.2, "
        "G = 0.7893 q^-3 / (1 - 1.418 q^-1 + 1.59 q^-2 - 1.316 q^-3 + 0.886 q^-4),",
        f"# open loop (u = r), from rest. r: PRBS, period {P} samples, amplitude 1, {PERIODS} periods "
        "(the first holds the transient).",
        f"# y = G u + white noise, SNR {SNR:g} (variance ratio), seed {SEED}. Ts = {TS} s.",
        "t,r,u,y",
    ]
    with open(path, "w", newline="\n") as f:
        f.write("\n".join(header) + "\n")
        for row in zip(t, r, u, y):
            f.write(f"{row[0]:.2f},{row[1]:g},{row[2]:g},{row[3]:.6g}\n")
    return t, r, u, y, y0, v


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else DEFAULT
    t, r, *_ = make(out)
    print(f"wrote {os.path.relpath(out)}: {r.size} rows, {os.path.getsize(out)} bytes")

#!/usr/bin/env python3
"""CPU cost of the exact per-blow extrema (issue 17: "cost <= 10 % of the run").

Usage: extrema_cost.py [--pairs N] [--binary PATH] [--duration S] [SCENARIO]

Runs `dthsim run SCENARIO` N times without the tracker (`--no-exact-extrema`) and N times with
it (the default), alternating the order within each pair (without first in odd pairs), and
measures each run's CPU time (user + system, from the kernel's accounting of the child). On a
shared machine one run can take a fifth longer than the next for reasons outside it, so the
script prints three estimates of the tracker's share: the median of the per-pair ratios with
its quartiles, the ratio of the two medians, and the ratio of the two fastest runs (the runs
least disturbed). Each run writes to a temporary folder that is removed at the end.

The default scenario is the main job, `scenarios/paper-l1-128m.toml` (10 s simulated); the
default binary `target/release/dthsim` (build it first: `cargo build --release`).
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile


def cpu_of(cmd):
    """CPU seconds (user + system) of one run of `cmd` (which must succeed)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"error: {' '.join(cmd)} failed (exit {done.returncode}): {done.stderr[-400:]}")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def quartiles(xs):
    s = sorted(xs)
    n = len(s)
    return s[n // 4], s[(3 * n) // 4]


def main():
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario", nargs="?", default=os.path.join(here, "scenarios/paper-l1-128m.toml"))
    ap.add_argument("--pairs", type=int, default=11, help="pairs of runs (1-1000, default 11)")
    ap.add_argument("--binary", default=os.path.join(here, "target/release/dthsim"))
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    a = ap.parse_args()
    if a.duration is not None and not 0.0 < a.duration <= 3600.0:
        ap.error(f"--duration = {a.duration}: must be a number of seconds in (0, 3600]")
    if not 1 <= a.pairs <= 1000:
        ap.error(f"--pairs = {a.pairs}: must be an integer from 1 to 1000")
    if not os.access(a.binary, os.X_OK):
        ap.error(f"--binary = {a.binary}: not an executable file (run `cargo build --release`)")
    with tempfile.TemporaryDirectory(prefix="dthsim-cost-") as tmp:
        out = os.path.join(tmp, "o.mcap")

        def run(extra):
            if os.path.exists(out):
                os.remove(out)
            cmd = [a.binary, "run", a.scenario, "-o", out] + extra
            if a.duration is not None:
                cmd += ["--duration", repr(a.duration)]
            return cpu_of(cmd)

        without, with_ = [], []
        for i in range(a.pairs):
            if i % 2 == 0:
                w0 = run(["--no-exact-extrema"])
                w1 = run([])
            else:
                w1 = run([])
                w0 = run(["--no-exact-extrema"])
            without.append(w0)
            with_.append(w1)
            print(f"pair {i + 1}: without {w0:.3f} s, with {w1:.3f} s, ratio {w1 / w0:.4f}", flush=True)
    ratios = [b / a_ for a_, b in zip(without, with_)]
    q1, q3 = quartiles(ratios)
    m0, m1 = statistics.median(without), statistics.median(with_)
    print(
        f"{a.pairs} pairs: without median {m0:.3f} s (fastest {min(without):.3f}), "
        f"with median {m1:.3f} s (fastest {min(with_):.3f})"
    )
    print(
        f"tracker's share: per-pair ratio median {statistics.median(ratios):.4f} "
        f"[quartiles {q1:.4f}-{q3:.4f}], ratio of medians {m1 / m0:.4f}, "
        f"ratio of the fastest runs {min(with_) / min(without):.4f}"
    )


if __name__ == "__main__":
    main()

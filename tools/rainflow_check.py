#!/usr/bin/env python3
"""Cross-check dthsim's rainflow counting (src/fatigue/rainflow.rs, ASTM E1049-85 §5.4.4) against
the PyPI `rainflow` package on recorded probe signals.

1. `dthsim run SCENARIO --duration D -o out/rainflow-check/run.mcap` (a short run);
2. every probe's stress history is read from the MCAP's `/probes` messages (python `mcap`);
3. each signal is written to out/rainflow-check/probe_K.txt (round-trip floats) and counted by
   `cargo run --release --example rainflow_cycles` and by `rainflow.extract_cycles`;
4. the two cycle lists (range, mean, count, in counting order) must be identical; the reversal
   indices are compared too (the package reports a plateau at its last sample, dthsim at its
   first, so indices are compared only for signals without repeated neighbours).

Exit status 0 when every probe's lists agree, 1 otherwise. Prints the counts and the largest
difference. Requires: pip install rainflow mcap

Usage: tools/rainflow_check.py [--scenario scenarios/paper-l1-128m.toml] [--duration 0.3]
"""

import argparse
import json
import os
import subprocess
import sys

import rainflow
from mcap.reader import make_reader


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="scenarios/paper-l1-128m.toml")
    ap.add_argument("--duration", default="0.3")
    ap.add_argument("--out", default="out/rainflow-check")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    mcap_path = os.path.join(args.out, "run.mcap")
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--bin", "dthsim", "--example", "rainflow_cycles"],
        check=True,
    )
    subprocess.run(
        ["target/release/dthsim", "run", args.scenario, "--duration", args.duration, "-o", mcap_path],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    signals = None
    with open(mcap_path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=["/probes"]):
            m = json.loads(message.data)
            if signals is None:
                signals = [[] for _ in m["stress_pa"]]
            for k, v in enumerate(m["stress_pa"]):
                signals[k].append(float(v))
    if not signals:
        print(f"{mcap_path}: no /probes messages")
        return 1
    failures = 0
    for k, sig in enumerate(signals):
        path = os.path.join(args.out, f"probe_{k}.txt")
        with open(path, "w") as f:
            f.write("\n".join(repr(v) for v in sig) + "\n")
        out = subprocess.run(
            ["target/release/examples/rainflow_cycles", path], check=True, capture_output=True, text=True
        ).stdout
        ours = []
        for line in out.splitlines():
            r, m, c, i0, i1 = line.split(",")
            ours.append((float(r), float(m), float(c), int(i0), int(i1)))
        theirs = list(rainflow.extract_cycles(sig))
        plateau = any(a == b for a, b in zip(sig, sig[1:]))
        same_len = len(ours) == len(theirs)
        worst = 0.0
        ok = same_len
        if same_len:
            for a, b in zip(ours, theirs):
                if a[:3] != tuple(b[:3]):
                    ok = False
                    worst = max(worst, abs(a[0] - b[0]), abs(a[1] - b[1]))
                if not plateau and a[3:] != tuple(b[3:]):
                    ok = False
        full = sum(1 for c in ours if c[2] == 1.0)
        print(
            f"probe {k}: {len(sig)} samples, dthsim {len(ours)} cycles ({full} full), "
            f"rainflow package {len(theirs)} cycles; identical: {ok}"
            + ("" if ok else f" (largest range/mean difference {worst:.3e} Pa)")
        )
        failures += not ok
    print("rainflow cross-check:", "PASS" if failures == 0 else f"FAIL ({failures} probes)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

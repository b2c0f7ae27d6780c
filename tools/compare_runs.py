#!/usr/bin/env python3
"""Compare the messages of two dthsim MCAP files (e.g. a run before and after a refactor).

    python3 tools/compare_runs.py A.mcap B.mcap [--rtol 0]

Messages are matched in order per topic. JSON payloads are compared value by value: with
`--rtol 0` (default) they must be identical; otherwise numbers may differ by `rtol` relative to
the largest |value| of their field over the file (rounding-level changes of a new engine).
Protobuf payloads (`/scene`, `/log`) are compared byte for byte unless `--ignore-log` (the log
holds wall-clock-free text, but its wording may change). Metadata and attachments are not
compared (run_statistics holds wall times). Prints a summary per topic; exit 1 on a difference.
"""

import argparse
import json
import sys

from mcap.reader import make_reader


def messages(path):
    out = {}
    with open(path, "rb") as f:
        for _s, c, m in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(c.topic, []).append((c.message_encoding, m.log_time, m.data))
    return out


def flat(v, prefix=""):
    if isinstance(v, dict):
        for k, x in v.items():
            yield from flat(x, f"{prefix}.{k}")
    elif isinstance(v, list):
        for i, x in enumerate(v):
            yield from flat(x, f"{prefix}[*]")
    else:
        yield prefix, v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--rtol", type=float, default=0.0)
    ap.add_argument("--ignore-log", action="store_true")
    a = ap.parse_args()
    ma, mb = messages(a.a), messages(a.b)
    bad = False
    for topic in sorted(set(ma) | set(mb)):
        xa, xb = ma.get(topic, []), mb.get(topic, [])
        if len(xa) != len(xb):
            print(f"{topic}: {len(xa)} vs {len(xb)} messages")
            bad = True
            continue
        if topic == "/log" and a.ignore_log:
            print(f"{topic}: {len(xa)} messages (payloads not compared)")
            continue
        scale, worst, diffs = {}, 0.0, 0
        pairs = []
        for (ea, ta, da), (eb, tb, db) in zip(xa, xb):
            if ta != tb:
                print(f"{topic}: log time {ta} vs {tb}")
                bad = True
                break
            if ea == "json":
                va, vb = list(flat(json.loads(da))), list(flat(json.loads(db)))
                pairs.append((va, vb))
                for k, x in va:
                    if isinstance(x, (int, float)):
                        scale[k] = max(scale.get(k, 0.0), abs(x))
            elif da != db:
                diffs += 1
        for va, vb in pairs:
            for (ka, x), (kb, y) in zip(va, vb):
                if ka != kb or type(x) != type(y) and not all(isinstance(z, (int, float)) for z in (x, y)):
                    diffs += 1
                elif isinstance(x, (int, float)):
                    d = abs(x - y) / scale[ka] if scale[ka] > 0 else abs(x - y)
                    worst = max(worst, d)
                    if d > a.rtol:
                        diffs += 1
                elif x != y:
                    diffs += 1
        print(f"{topic}: {len(xa)} messages, {diffs} differing, largest relative difference {worst:.3e}")
        bad |= diffs > 0
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Check that every panel of a Foxglove layout shows data from a dthsim MCAP file.

    python3 tools/foxglove/check_layout.py LAYOUT.json RUN.mcap

Every message path of the layout (`/topic.field`, `/topic.field[i]`, `/topic.field[:]`, the x
axis paths of "path (current)" plots, the 3D panel's topics and the log panel's topic) must
resolve, in the file, to data a panel can draw: a topic with messages; a field that every
message of the topic has; an index inside the array; numbers that are finite; for a `[:]` series
plotted against an `[:]` x path, arrays of the same length. Prints one line per path and exits 1
on the first path that would show nothing (the reason named), 0 when every panel has data.
Needs the official reader: `pip install mcap`.
"""

import json
import math
import re
import sys

from mcap.reader import make_reader

PATH = re.compile(r"^(/[A-Za-z0-9_/]+)(?:\.([A-Za-z0-9_]+)(?:\[(\d+|:)\])?)?$")


def layout_paths(layout):
    """(panel, path, x_path) for every message path of every panel."""
    out = []
    for panel, cfg in layout["configById"].items():
        if panel.startswith("3D!"):
            for topic in cfg.get("topics", {}):
                out.append((panel, topic, None))
        elif panel.startswith("RosOut!"):
            out.append((panel, cfg["topicToRender"], None))
        elif panel.startswith("Plot!"):
            x = cfg.get("xAxisPath", {}).get("value") if cfg.get("xAxisVal") == "currentCustom" else None
            for series in cfg.get("paths", []):
                if series.get("enabled", True):
                    out.append((panel, series["value"], x))
        else:
            raise SystemExit(f"unknown panel type {panel}: extend check_layout.py")
    return out


def read(path):
    """topic -> list of decoded JSON payloads (None for non-JSON encodings)."""
    topics = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            payload = json.loads(message.data) if channel.message_encoding == "json" else None
            topics.setdefault(channel.topic, []).append(payload)
    return topics


def resolve(path, topics):
    """The values the path gives in each message, or raise ValueError naming what is missing."""
    m = PATH.match(path)
    if not m:
        raise ValueError(f"not a message path this checker understands: {path}")
    topic, field, index = m.groups()
    msgs = topics.get(topic)
    if not msgs:
        raise ValueError(f"topic {topic} has no messages in the file")
    if field is None:
        return [None] * len(msgs)
    values = []
    for k, p in enumerate(msgs):
        if p is None or field not in p:
            raise ValueError(f"message {k} of {topic} has no field {field}")
        v = p[field]
        if index is None:
            if not isinstance(v, (int, float)):
                raise ValueError(f"{topic}.{field} is not a number (plot it with an index or [:])")
            values.append(v)
        elif index == ":":
            if not isinstance(v, list) or not v:
                raise ValueError(f"{topic}.{field} is not a non-empty array in message {k}")
            values.append(v)
        else:
            i = int(index)
            if not isinstance(v, list) or i >= len(v):
                raise ValueError(f"{topic}.{field}[{i}] is outside the array (length {len(v) if isinstance(v, list) else 'n/a'}) in message {k}")
            values.append(v[i])
    flat = [x for v in values for x in (v if isinstance(v, list) else [v])]
    if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in flat):
        raise ValueError(f"{path} has non-numeric or non-finite values")
    return values


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    layout = json.load(open(sys.argv[1]))
    topics = read(sys.argv[2])
    paths = layout_paths(layout)
    for panel, path, x in paths:
        try:
            ys = resolve(path, topics)
            if x is not None:
                xs = resolve(x, topics)
                if any(not isinstance(a, list) or not isinstance(b, list) or len(a) != len(b) for a, b in zip(xs, ys)):
                    raise ValueError(f"x path {x} and {path} are not arrays of equal length")
        except ValueError as e:
            print(f"FAIL {panel}: {path}: {e}")
            sys.exit(1)
        print(f"ok   {panel}: {path}" + (f" against {x}" if x else "") + f" ({len(ys)} messages)")
    print(f"{len(paths)} panel paths of {sys.argv[1]} show data from {sys.argv[2]}")


if __name__ == "__main__":
    main()

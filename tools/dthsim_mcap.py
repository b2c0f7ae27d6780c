#!/usr/bin/env python3
"""Read dthsim MCAP files with the official `mcap` package, into numpy (and pandas).

    from dthsim_mcap import load, JsonDecoderFactory
    run = load("out/paper-l4-60m.mcap")        # {topic: {field: numpy array}}
    run["/probes"]["stress_pa"][:, 1]          # stress at probe 1 (0.3 l by default), Pa

    # or the reader's own decoded-message iterator, which needs a decoder for JSON channels:
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        for schema, channel, message, decoded in make_reader(
                f, decoder_factories=[JsonDecoderFactory()]).iter_decoded_messages(topics=["/probes"]):
            ...

    python3 tools/dthsim_mcap.py FILE.mcap [--topic /probes] [--csv OUT.csv]

prints each JSON channel's fields and shapes, or writes one channel as CSV (array fields become
one column per element, named `field[i]`; the header carries the units of the field names).
Needs `pip install mcap numpy`. The Python bindings (`python/`) offer the same as
`dthsim.load_mcap`.
"""

import argparse
import csv
import json
import signal
import sys

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.reader import make_reader


class JsonDecoderFactory(DecoderFactory):
    """Decodes dthsim's JSON channels (`message_encoding = "json"`) into dicts."""

    def decoder_for(self, message_encoding, schema):
        if message_encoding != "json":
            return None
        return lambda data: json.loads(data)


def load(path, topics=None):
    """Every JSON channel (or those in `topics`) as {topic: {field: numpy array}}, one row per
    message; non-numeric fields stay lists."""
    raw = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        # the JSON channels only: /scene and /log are protobuf (decode them with
        # mcap-protobuf-support's DecoderFactory if needed)
        json_topics = sorted(
            c.topic for c in reader.get_summary().channels.values() if c.message_encoding == "json"
        )
        wanted = [t for t in json_topics if topics is None or t in topics]
        decoder = JsonDecoderFactory().decoder_for("json", None)
        for _schema, channel, message in reader.iter_messages(topics=wanted):
            t = raw.setdefault(channel.topic, {})
            for k, v in decoder(message.data).items():
                t.setdefault(k, []).append(v)
    out = {}
    for topic, fields in raw.items():
        out[topic] = {}
        for k, v in fields.items():
            try:
                out[topic][k] = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                out[topic][k] = v
    return out


def write_csv(channel, out):
    names, cols = [], []
    for k, v in channel.items():
        if isinstance(v, np.ndarray) and v.ndim == 1:
            names.append(k)
            cols.append(v)
        elif isinstance(v, np.ndarray) and v.ndim == 2:
            for i in range(v.shape[1]):
                names.append(f"{k}[{i}]")
                cols.append(v[:, i])
    w = csv.writer(out)
    w.writerow(names)
    for row in zip(*cols):
        w.writerow([repr(float(x)) for x in row])


def main():
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # `... --csv - | head` ends quietly
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--topic")
    ap.add_argument("--csv", help="write the --topic channel as CSV to this file (- = stdout)")
    a = ap.parse_args()
    run = load(a.file, topics=[a.topic] if a.topic else None)
    if a.csv:
        if not a.topic or a.topic not in run:
            sys.exit(f"--csv needs --topic, one of: {', '.join(run)}")
        if a.csv == "-":
            write_csv(run[a.topic], sys.stdout)
        else:
            with open(a.csv, "w", newline="") as f:
                write_csv(run[a.topic], f)
        return
    for topic, fields in run.items():
        shapes = ", ".join(f"{k} {getattr(v, 'shape', len(v))}" for k, v in fields.items())
        print(f"{topic}: {shapes}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Check a dthsim MCAP file: structure, summary, indexes, CRCs, and every message.

Usage: check_mcap.py FILE.mcap [--expect-counts JSON_OR_PATH] [--quiet]

Checks (any failure -> exit status 1, each problem printed on one line):
  * magic, header, footer; the summary section exists and its CRC matches;
  * the data section CRC and every chunk CRC (mcap StreamReader, validate_crcs=True);
  * every attachment CRC; every chunk / message / metadata / attachment index and summary
    offset points at a record of the right kind; every message index entry points at a
    message of that channel with that log time;
  * the Statistics record agrees with what the linear pass counted;
  * every channel has a schema Foxglove decodes: protobuf (decoded with the schema's own
    FileDescriptorSet, mcap-protobuf-support, and re-encoded to the same bytes, so no unknown
    fields) or a strict JSON schema (root object, one type per property, no null, no $ref),
    and every JSON message parses (NaN/Infinity rejected) and validates against it;
  * log times never decrease in file order; for JSON messages with `t_s`,
    round(t_s * 1e9) equals the log time;
  * the `run_status` metadata record (if present) reports the same counts as the file;
  * --expect-counts: per-topic counts equal the given JSON object (e.g. what the run printed).

Requires: pip install mcap mcap-protobuf-support
"""

import argparse
import json
import mmap
import struct
import sys
import zlib
from collections import OrderedDict

try:
    import zstandard
except ImportError:  # pragma: no cover - mcap depends on it
    zstandard = None
try:
    import lz4.frame as lz4frame
except ImportError:  # pragma: no cover
    lz4frame = None

from mcap.reader import make_reader
from mcap.records import (
    Attachment,
    Channel,
    DataEnd,
    Footer,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

MAGIC = b"\x89MCAP0\r\n"
OP = {
    "header": 0x01,
    "footer": 0x02,
    "schema": 0x03,
    "channel": 0x04,
    "message": 0x05,
    "chunk": 0x06,
    "message_index": 0x07,
    "chunk_index": 0x08,
    "attachment": 0x09,
    "attachment_index": 0x0A,
    "statistics": 0x0B,
    "metadata": 0x0C,
    "metadata_index": 0x0D,
    "summary_offset": 0x0E,
    "data_end": 0x0F,
}

# Keywords a strict schema may use. Anything else (in particular $ref, oneOf, anyOf, null
# types, type lists) is rejected, because Foxglove derives one datatype per property.
SCHEMA_KEYWORDS = {
    "type",
    "title",
    "description",
    "properties",
    "required",
    "additionalProperties",
    "items",
}
SCALAR_TYPES = {"number", "integer", "string", "boolean"}


class Problems:
    def __init__(self, limit=50):
        self.items = []
        self.limit = limit
        self.suppressed = 0

    def add(self, text):
        if len(self.items) < self.limit:
            self.items.append(text)
        else:
            self.suppressed += 1

    def __bool__(self):
        return bool(self.items)


def check_strict_schema(schema, where, problems):
    """Check that a JSON schema is strict; returns True if usable for validation."""
    ok = True
    if not isinstance(schema, dict):
        problems.add(f"{where}: schema is not an object")
        return False
    for key in schema:
        if key not in SCHEMA_KEYWORDS:
            problems.add(f"{where}: keyword {key!r} not allowed in a strict schema")
            ok = False
    t = schema.get("type")
    if not isinstance(t, str):
        problems.add(f"{where}: 'type' must be one string, got {t!r}")
        return False
    if t == "null":
        problems.add(f"{where}: type null not allowed")
        return False
    if t == "object":
        props = schema.get("properties")
        if not isinstance(props, dict) or not props:
            problems.add(f"{where}: object without properties")
            return False
        for name, sub in props.items():
            ok &= check_strict_schema(sub, f"{where}.{name}", problems)
        req = schema.get("required", [])
        if not isinstance(req, list) or any(r not in props for r in req):
            problems.add(f"{where}: 'required' names unknown properties: {req!r}")
            ok = False
        if schema.get("additionalProperties", False) not in (False, True):
            problems.add(f"{where}: additionalProperties must be a boolean")
            ok = False
    elif t == "array":
        if "items" not in schema:
            problems.add(f"{where}: array without items")
            return False
        ok &= check_strict_schema(schema["items"], f"{where}[]", problems)
    elif t not in SCALAR_TYPES:
        problems.add(f"{where}: unknown type {t!r}")
        ok = False
    return ok


def validate(value, schema, where):
    """Validate value against a strict schema; returns an error string or None."""
    t = schema["type"]
    if t == "object":
        if not isinstance(value, dict):
            return f"{where}: expected object, got {type(value).__name__}"
        props = schema["properties"]
        for name in schema.get("required", []):
            if name not in value:
                return f"{where}: missing required property {name!r}"
        for name, v in value.items():
            if name not in props:
                if schema.get("additionalProperties", True) is False:
                    return f"{where}: unexpected property {name!r}"
                continue
            err = validate(v, props[name], f"{where}.{name}")
            if err:
                return err
        return None
    if t == "array":
        if not isinstance(value, list):
            return f"{where}: expected array, got {type(value).__name__}"
        for i, v in enumerate(value):
            err = validate(v, schema["items"], f"{where}[{i}]")
            if err:
                return err
        return None
    if t == "number":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif t == "integer":
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif t == "string":
        ok = isinstance(value, str)
    else:  # boolean
        ok = isinstance(value, bool)
    return None if ok else f"{where}: expected {t}, got {value!r}"


def reject_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def record_at(buf, offset):
    """(opcode, body_start, body_length) of the record at offset."""
    if offset + 9 > len(buf):
        return None, 0, 0
    opcode = buf[offset]
    (length,) = struct.unpack_from("<Q", buf, offset + 1)
    return opcode, offset + 9, length


def prefixed_string(s):
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def decompress(compression, data, size):
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if compression == "lz4":
        return lz4frame.decompress(bytes(data))
    raise ValueError(f"unknown compression {compression!r}")


def check_file(path, problems, quiet):
    schemas = {}
    channels = OrderedDict()
    json_schemas = {}
    proto_decoders = {}
    counts = {}
    decode_failures = {}
    metadata = {}
    attachments = []
    last_log_time = None
    first_log_time = None
    chunk_count_seen = 0
    message_total = 0
    factory = DecoderFactory()

    # Linear pass: data section CRC, chunk CRCs, decode every message in file order.
    with open(path, "rb") as f:
        reader = StreamReader(f, validate_crcs=True)
        saw_data_end = False
        saw_footer = False
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    if rec.id in schemas:
                        # Repeated in the summary section: must be identical.
                        old = schemas[rec.id]
                        if (old.name, old.encoding, bytes(old.data)) != (rec.name, rec.encoding, bytes(rec.data)):
                            problems.add(f"schema {rec.id} redefined differently")
                        continue
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    if rec.id in channels:
                        old = channels[rec.id]
                        if (old.topic, old.schema_id, old.message_encoding) != (rec.topic, rec.schema_id, rec.message_encoding):
                            problems.add(f"channel {rec.id} redefined differently")
                        continue
                    channels[rec.id] = rec
                    counts.setdefault(rec.id, 0)
                    schema = schemas.get(rec.schema_id)
                    where = f"channel {rec.topic}"
                    if schema is None:
                        problems.add(f"{where}: no schema (id {rec.schema_id})")
                    elif rec.message_encoding == "json":
                        if schema.encoding != "jsonschema":
                            problems.add(f"{where}: json messages with {schema.encoding!r} schema")
                        else:
                            try:
                                js = json.loads(schema.data, parse_constant=reject_constant)
                            except ValueError as e:
                                problems.add(f"{where}: schema is not valid JSON: {e}")
                                js = None
                            if js is not None and check_strict_schema(js, where, problems):
                                if js.get("type") != "object":
                                    problems.add(f"{where}: schema root is not an object")
                                else:
                                    json_schemas[rec.id] = js
                    elif rec.message_encoding == "protobuf":
                        if schema.encoding != "protobuf":
                            problems.add(f"{where}: protobuf messages with {schema.encoding!r} schema")
                        else:
                            try:
                                proto_decoders[rec.id] = factory.decoder_for("protobuf", schema)
                            except Exception as e:  # noqa: BLE001 - report any decoder failure
                                problems.add(f"{where}: protobuf schema {schema.name} unusable: {e}")
                    else:
                        problems.add(f"{where}: message encoding {rec.message_encoding!r} not checked")
                elif isinstance(rec, Message):
                    message_total += 1
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        problems.add(f"message on unknown channel {rec.channel_id}")
                        continue
                    counts[rec.channel_id] += 1
                    if last_log_time is not None and rec.log_time < last_log_time:
                        problems.add(
                            f"{ch.topic}: log time {rec.log_time} ns is before the previous {last_log_time} ns (decreasing)"
                        )
                    last_log_time = rec.log_time if last_log_time is None else max(last_log_time, rec.log_time)
                    if first_log_time is None or rec.log_time < first_log_time:
                        first_log_time = rec.log_time
                    err = decode_message(rec, ch, json_schemas, proto_decoders)
                    if err:
                        decode_failures[ch.topic] = decode_failures.get(ch.topic, 0) + 1
                        if decode_failures[ch.topic] <= 3:
                            problems.add(f"{ch.topic} message seq {rec.sequence} at {rec.log_time} ns: {err}")
                elif isinstance(rec, Metadata):
                    if rec.name in metadata:
                        problems.add(f"metadata record {rec.name!r} appears twice")
                    metadata[rec.name] = rec.metadata
                elif isinstance(rec, Attachment):
                    attachments.append(rec)
                elif isinstance(rec, DataEnd):
                    saw_data_end = True
                elif isinstance(rec, Footer):
                    saw_footer = True
        except Exception as e:  # noqa: BLE001 - CRC errors, truncation, bad records
            problems.add(f"linear read failed: {type(e).__name__}: {e}")
        if not saw_data_end:
            problems.add("no DataEnd record (file not finished?)")
        if not saw_footer:
            problems.add("no Footer record (file not finished?)")

    for topic, n in decode_failures.items():
        if n > 3:
            problems.add(f"{topic}: {n} messages failed in total")

    # Raw-byte checks: summary CRC, attachment CRCs, index targets.
    with open(path, "rb") as f:
        buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            check_raw(buf, problems, attachments)
            summary_checks(path, buf, problems, channels, counts, message_total, first_log_time, last_log_time, metadata, attachments)
        finally:
            buf.close()

    by_topic = OrderedDict((channels[cid].topic, counts[cid]) for cid in channels)
    return by_topic, channels, schemas, metadata


def decode_message(rec, ch, json_schemas, proto_decoders):
    if ch.message_encoding == "json":
        js = json_schemas.get(ch.id)
        if js is None:
            return "channel has no usable schema"
        try:
            value = json.loads(rec.data, parse_constant=reject_constant)
        except ValueError as e:
            return f"invalid JSON: {e}"
        err = validate(value, js, ch.topic)
        if err:
            return err
        t_s = value.get("t_s") if isinstance(value, dict) else None
        if isinstance(t_s, (int, float)) and round(t_s * 1e9) != rec.log_time:
            # Rust rounds half away from zero, Python half to even: allow a 1 ns tie.
            if abs(round(t_s * 1e9) - rec.log_time) > 1:
                return f"t_s = {t_s} s does not match log time {rec.log_time} ns"
        return None
    if ch.message_encoding == "protobuf":
        decoder = proto_decoders.get(ch.id)
        if decoder is None:
            return "channel has no usable schema"
        try:
            msg = decoder(rec.data)
        except Exception as e:  # noqa: BLE001
            return f"protobuf decode failed: {e}"
        if msg.SerializeToString() != bytes(rec.data):
            return "protobuf message does not re-encode to the same bytes (unknown fields?)"
        return None
    return f"unchecked encoding {ch.message_encoding!r}"


def check_raw(buf, problems, attachments):
    n = len(buf)
    if n < 2 * len(MAGIC) + 29 or buf[: len(MAGIC)] != MAGIC or buf[n - len(MAGIC):] != MAGIC:
        problems.add("missing leading or trailing magic")
        return
    footer_at = n - len(MAGIC) - 29
    opcode, body, length = record_at(buf, footer_at)
    if opcode != OP["footer"] or length != 20:
        problems.add("footer record not found before the trailing magic")
        return
    summary_start, summary_offset_start, summary_crc = struct.unpack_from("<QQI", buf, body)
    if summary_start == 0:
        problems.add("footer has no summary section (summary_start = 0)")
    elif summary_crc != 0:
        crc = zlib.crc32(buf[summary_start : footer_at + 9 + 16])
        if crc != summary_crc:
            problems.add(f"summary CRC mismatch: footer {summary_crc:#010x}, computed {crc:#010x}")
    else:
        problems.add("summary CRC is 0 (not computed)")
    for a in attachments:
        # Attachment CRC covers every field before it (MCAP spec, Attachment op 0x09).
        data = (
            struct.pack("<QQ", a.log_time, a.create_time)
            + prefixed_string(a.name)
            + prefixed_string(a.media_type)
            + struct.pack("<Q", len(a.data))
            + bytes(a.data)
        )
        crc_expected = getattr(a, "crc", None)
        crc = zlib.crc32(data)
        if crc_expected is None:
            # Older mcap versions drop the CRC when parsing; find it in the raw bytes.
            idx = buf.find(data)
            if idx < 0:
                problems.add(f"attachment {a.name!r}: record bytes not found")
                continue
            (crc_expected,) = struct.unpack_from("<I", buf, idx + len(data))
        if crc_expected != 0 and crc_expected != crc:
            problems.add(f"attachment {a.name!r}: CRC mismatch")


def summary_checks(path, buf, problems, channels, counts, message_total, t_first, t_last, metadata, attachments):
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception as e:  # noqa: BLE001
            problems.add(f"summary unreadable: {type(e).__name__}: {e}")
            return
    if summary is None:
        problems.add("no summary section")
        return
    st = summary.statistics
    if st is None:
        problems.add("summary has no Statistics record")
    else:
        if st.message_count != message_total:
            problems.add(f"statistics message_count {st.message_count} != {message_total} counted")
        for cid, n in counts.items():
            if st.channel_message_counts.get(cid, 0) != n:
                problems.add(
                    f"statistics count for {channels[cid].topic}: {st.channel_message_counts.get(cid, 0)} != {n} counted"
                )
        if st.channel_count != len(channels):
            problems.add(f"statistics channel_count {st.channel_count} != {len(channels)}")
        if st.chunk_count != len(summary.chunk_indexes):
            problems.add(f"statistics chunk_count {st.chunk_count} != {len(summary.chunk_indexes)} chunk indexes")
        if st.metadata_count != len(metadata):
            problems.add(f"statistics metadata_count {st.metadata_count} != {len(metadata)}")
        if st.attachment_count != len(attachments):
            problems.add(f"statistics attachment_count {st.attachment_count} != {len(attachments)}")
        if message_total and (st.message_start_time != t_first or st.message_end_time != t_last):
            problems.add(
                f"statistics time range [{st.message_start_time}, {st.message_end_time}] != [{t_first}, {t_last}]"
            )
    if set(summary.channels) != set(channels):
        problems.add("summary channels differ from the data section's")

    indexed = 0
    for ci in summary.chunk_indexes:
        opcode, body, length = record_at(buf, ci.chunk_start_offset)
        if opcode != OP["chunk"] or 9 + length != ci.chunk_length:
            problems.add(f"chunk index -> offset {ci.chunk_start_offset}: not a chunk of length {ci.chunk_length}")
            continue
        start, end, usize, _crc = struct.unpack_from("<QQQI", buf, body)
        clen = struct.unpack_from("<I", buf, body + 28)[0]
        compression = bytes(buf[body + 32 : body + 32 + clen]).decode()
        (dlen,) = struct.unpack_from("<Q", buf, body + 32 + clen)
        data_at = body + 40 + clen
        if (start, end) != (ci.message_start_time, ci.message_end_time):
            problems.add(f"chunk at {ci.chunk_start_offset}: time range differs from its index")
        try:
            data = decompress(compression, buf[data_at : data_at + dlen], usize)
        except Exception as e:  # noqa: BLE001
            problems.add(f"chunk at {ci.chunk_start_offset}: cannot decompress: {e}")
            continue
        for cid, off in ci.message_index_offsets.items():
            opcode, mbody, mlen = record_at(buf, off)
            if opcode != OP["message_index"]:
                problems.add(f"message index offset {off} for channel {cid}: not a MessageIndex record")
                continue
            (mcid, alen) = struct.unpack_from("<HI", buf, mbody)
            if mcid != cid:
                problems.add(f"message index at {off}: channel {mcid}, index says {cid}")
            for k in range(alen // 16):
                ts, moff = struct.unpack_from("<QQ", buf, mbody + 6 + 16 * k)
                if moff + 9 + 14 > len(data) or data[moff] != OP["message"]:
                    problems.add(f"message index entry ({ts}, {moff}) of channel {cid}: no message there")
                    break
                mch, _seq, lt = struct.unpack_from("<HIQ", data, moff + 9)
                if mch != cid or lt != ts:
                    problems.add(f"message index entry ({ts}, {moff}) of channel {cid}: message is ({mch}, {lt})")
                    break
                indexed += 1
    if summary.chunk_indexes and indexed != message_total:
        problems.add(f"message indexes cover {indexed} messages, the file has {message_total}")

    for mi in summary.metadata_indexes:
        opcode, body, length = record_at(buf, mi.offset)
        if opcode != OP["metadata"] or 9 + length != mi.length:
            problems.add(f"metadata index {mi.name!r} -> offset {mi.offset}: not a metadata record")
    for ai in summary.attachment_indexes:
        opcode, body, length = record_at(buf, ai.offset)
        if opcode != OP["attachment"] or 9 + length != ai.length:
            problems.add(f"attachment index {ai.name!r} -> offset {ai.offset}: not an attachment record")
    if len(summary.metadata_indexes) != len(metadata):
        problems.add(f"{len(summary.metadata_indexes)} metadata indexes for {len(metadata)} records")
    if len(summary.attachment_indexes) != len(attachments):
        problems.add(f"{len(summary.attachment_indexes)} attachment indexes for {len(attachments)} attachments")
    check_summary_offsets(buf, problems)


def check_summary_offsets(buf, problems):
    n = len(buf)
    footer_body = n - len(MAGIC) - 29 + 9
    summary_start, summary_offset_start, _ = struct.unpack_from("<QQI", buf, footer_body)
    if summary_offset_start == 0:
        return
    pos = summary_offset_start
    end = footer_body - 9
    while pos < end:
        opcode, body, length = record_at(buf, pos)
        if opcode != OP["summary_offset"]:
            problems.add(f"summary offset section: record {opcode:#x} at {pos}")
            return
        group_opcode, group_start, group_length = struct.unpack_from("<BQQ", buf, body)
        p = group_start
        while p < group_start + group_length:
            op2, b2, l2 = record_at(buf, p)
            if op2 != group_opcode:
                problems.add(f"summary offset group {group_opcode:#x}: found record {op2:#x} at {p}")
                break
            p = b2 + l2
        pos = body + length


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--expect-counts", help="JSON object topic -> count, or a path to such a file")
    ap.add_argument("--quiet", action="store_true", help="print problems and the verdict only")
    args = ap.parse_args()

    problems = Problems()
    try:
        by_topic, channels, schemas, metadata = check_file(args.file, problems, args.quiet)
    except OSError as e:
        print(f"{args.file}: cannot read: {e}", file=sys.stderr)
        return 2

    status = metadata.get("run_status")
    if status is None:
        problems.add("no run_status metadata record")
    else:
        for topic, n in by_topic.items():
            reported = status.get(f"count:{topic}")
            if reported is not None and int(reported) != n:
                problems.add(f"run_status says {topic} has {reported} messages, file has {n}")
    for name in ("scenario", "dthsim", "discretisation", "layout", "run_statistics"):
        if name not in metadata:
            problems.add(f"metadata record {name!r} missing")

    if args.expect_counts:
        text = args.expect_counts
        if not text.lstrip().startswith("{"):
            with open(text, encoding="utf-8") as f:
                text = f.read()
        expected = json.loads(text)
        for topic in sorted(set(expected) | set(by_topic)):
            if int(expected.get(topic, 0)) != by_topic.get(topic, 0):
                problems.add(f"count for {topic}: file {by_topic.get(topic, 0)}, expected {expected.get(topic, 0)}")

    if not args.quiet:
        print(f"{args.file}")
        print(f"  {'topic':<10} {'schema':<22} {'encoding':<9} {'messages':>9}")
        for cid, ch in channels.items():
            sch = schemas.get(ch.schema_id)
            print(f"  {ch.topic:<10} {sch.name if sch else '-':<22} {ch.message_encoding:<9} {by_topic[ch.topic]:>9}")
        if status is not None:
            extra = ", ".join(f"{k}={v}" for k, v in sorted(status.items()) if not k.startswith("count:"))
            print(f"  run_status: {extra}")
        print("  counts: " + json.dumps(by_topic, sort_keys=True))
    for p in problems.items:
        print(f"PROBLEM: {p}")
    if problems.suppressed:
        print(f"PROBLEM: ... and {problems.suppressed} more")
    print("FAIL" if problems else "OK")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

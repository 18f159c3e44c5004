#!/usr/bin/env python3
"""Independent validation of ridesim MCAP files (issue 5).

For each file given:
- opens it with the Python `mcap` reader as indexed (SeekingReader, validate_crcs=True) and also
  streams it linearly (StreamReader, validate_crcs=True: chunk and data-section CRCs);
- checks the summary CRC and every attachment CRC with zlib;
- checks header (library set, empty profile), summary (statistics, chunk indexes, channels and
  schemas), schema names and encodings, log times (> 0, non-decreasing, publish = log time);
- validates every message: Foxglove topics against the official JSON Schemas exported from npm
  `@foxglove/schemas` (--foxglove-schemas DIR, one NAME.json per schema), our own JSON topics
  against the schema embedded in the file; our CDR topics (ros2msg schemas) decoded by PyPI
  `mcap-ros2-support` from the schema text in the file, then validated against the JSON Schema of
  the same topic (--ridesim-schemas DIR: the same field names, types and required fields in
  both encodings); timestamps equal log times; no null / non-finite number;
- checks the /tf frame tree is connected from `world` and every /scene frame is in it, and each
  transform exists at or before the entity timestamp.

Usage: validate.py --foxglove-schemas DIR --ridesim-schemas DIR FILE.mcap...
"""

import argparse
import json
import math
import re
import struct
import sys
import zlib

import jsonschema
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap.stream_reader import StreamReader
from mcap.records import Attachment, DataEnd, Footer

EXPECTED = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/body": "ridesim.Body",
    "/wheel/fl": "ridesim.Wheel",
    "/wheel/fr": "ridesim.Wheel",
    "/wheel/rl": "ridesim.Wheel",
    "/wheel/rr": "ridesim.Wheel",
}
# The CDR schemas a signal topic may have instead, by its JSON Schema's name.
CDR_SCHEMAS = {
    "ridesim.Body": {"ridesim_msgs/msg/Body"},
    "ridesim.Wheel": {"ridesim_msgs/msg/Wheel", "ridesim_msgs/msg/WheelWithElements"},
}


def ros_to_dict(v):
    """A message decoded by mcap-ros2-support as plain dicts; builtin_interfaces/Time as the
    JSON encoding's {sec, nsec}."""
    if hasattr(v, "__slots__"):
        d = {k: ros_to_dict(getattr(v, k)) for k in v.__slots__}
        if set(d) == {"sec", "nanosec"}:
            return {"sec": d["sec"], "nsec": d["nanosec"]}
        return d
    return v


def fail(msg):
    raise AssertionError(msg)


def walk_numbers(v, path="$"):
    if v is None:
        fail(f"null at {path}")
    if isinstance(v, float) and not math.isfinite(v):
        fail(f"non-finite {v} at {path}")
    if isinstance(v, dict):
        for k, x in v.items():
            walk_numbers(x, f"{path}.{k}")
    elif isinstance(v, list):
        for i, x in enumerate(v):
            walk_numbers(x, f"{path}[{i}]")


PATH_SAFE = re.compile(r"^[A-Za-z0-9_-]+$")


def foxglove_compatible(schema, where="$"):
    """What Foxglove's JSON-schema parser accepts: no $ref, no type unions or null, path-safe
    property names, oneOf only with numeric consts."""
    if isinstance(schema, dict):
        assert "$ref" not in schema, f"{where}: $ref"
        t = schema.get("type")
        assert not isinstance(t, list) and t != "null", f"{where}: type {t!r}"
        for alt in schema.get("oneOf", []):
            assert isinstance(alt.get("const"), (int, float)), f"{where}: oneOf without numeric const"
        for k, v in schema.get("properties", {}).items():
            assert PATH_SAFE.match(k), f"{where}: property name {k!r} not path-safe"
            foxglove_compatible(v, f"{where}.{k}")
        if "items" in schema:
            assert schema["items"].get("type") != "array", f"{where}: array of arrays"
            foxglove_compatible(schema["items"], f"{where}[]")


def ts_ns(t):
    assert 0 <= t["nsec"] < 1_000_000_000, t
    return t["sec"] * 1_000_000_000 + t["nsec"]


def check_crcs(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89MCAP0\r\n" and data[-8:] == b"\x89MCAP0\r\n", "magic"
    # Footer: opcode 0x02, len 20, summary_start u64, summary_offset_start u64, summary_crc u32.
    footer = data[-8 - 29 : -8]
    assert footer[0] == 0x02, "footer opcode"
    summary_start, _sos, summary_crc = struct.unpack("<QQI", footer[9:])
    assert summary_start != 0, "no summary section"
    assert summary_crc != 0, "summary CRC not written"
    computed = zlib.crc32(data[summary_start : len(data) - 8 - 4])
    assert computed == summary_crc, f"summary CRC {computed:08x} != {summary_crc:08x}"
    # Attachment CRCs and the DataEnd CRC, from a linear pass with CRC validation.
    n_att = 0
    data_end = None
    with open(path, "rb") as f:
        for rec in StreamReader(f, validate_crcs=True).records:
            if isinstance(rec, Attachment):
                n_att += 1
            if isinstance(rec, DataEnd):
                data_end = rec
    assert data_end is not None and data_end.data_section_crc != 0, "data section CRC missing"
    # Attachment CRCs: walk the data section records.
    off = 8
    checked = 0
    while off < summary_start:
        op = data[off]
        (length,) = struct.unpack("<Q", data[off + 1 : off + 9])
        body = data[off + 9 : off + 9 + length]
        if op == 0x09:
            (crc,) = struct.unpack("<I", body[-4:])
            assert crc == zlib.crc32(body[:-4]), "attachment CRC mismatch"
            checked += 1
        if op == 0x0F:
            assert zlib.crc32(data[:off]) == struct.unpack("<I", body[:4])[0], "data section CRC"
        off += 9 + length
    assert checked == n_att, (checked, n_att)
    return n_att


def validate(path, fox_schemas, ridesim_schemas):
    n_att = check_crcs(path)
    with open(path, "rb") as f:
        r = make_reader(f, validate_crcs=True)
        h = r.get_header()
        assert h.profile == "", f"profile {h.profile!r}"
        assert h.library, "empty library"
        s = r.get_summary()
        assert s is not None and s.statistics is not None, "no summary/statistics"
        assert len(s.chunk_indexes) > 0, "no chunk indexes (unindexed)"
        assert all(ci.message_index_offsets for ci in s.chunk_indexes if ci.message_end_time), "chunk without message indexes"
        assert all(ci.compression == "zstd" for ci in s.chunk_indexes), "chunks not zstd"
        topics = {c.topic: c for c in s.channels.values()}
        assert set(topics) == set(EXPECTED), f"topics {sorted(topics)}"
        validators = {}
        cdr = {}
        ros2 = DecoderFactory()
        for topic, ch in topics.items():
            sch = s.schemas[ch.schema_id]
            if ch.message_encoding == "cdr":
                assert sch.encoding == "ros2msg", topic
                assert sch.name in CDR_SCHEMAS.get(EXPECTED[topic], ()), f"{topic}: schema {sch.name}"
                cdr[ch.id] = ros2.decoder_for("cdr", sch)
                validators[ch.id] = jsonschema.Draft7Validator(ridesim_schemas[EXPECTED[topic]])
                continue
            assert ch.message_encoding == "json", topic
            assert sch.encoding == "jsonschema", topic
            assert sch.name == EXPECTED[topic], f"{topic}: schema {sch.name}"
            embedded = json.loads(sch.data)
            assert embedded.get("type") == "object", f"{sch.name}: root must be an object"
            foxglove_compatible(embedded, sch.name)
            assert all(PATH_SAFE.match(seg) for seg in topic.split("/")[1:]), f"topic {topic}"
            if sch.name.startswith("foxglove."):
                official = fox_schemas[sch.name]
                assert embedded == official, f"{sch.name}: embedded schema differs from @foxglove/schemas"
                validators[ch.id] = jsonschema.Draft7Validator(official)
            else:
                jsonschema.Draft7Validator.check_schema(embedded)
                validators[ch.id] = jsonschema.Draft7Validator(embedded)
        counts = {}
        last = 0
        tf_times = {}  # child frame -> first transform time
        parents = {}
        scene_checks = []
        for schema, channel, msg in r.iter_messages(log_time_order=False):
            assert msg.log_time > 0, "log time 0"
            assert msg.log_time >= last, f"log time decreases at {msg.log_time}"
            assert msg.publish_time == msg.log_time, "publish time != log time"
            last = msg.log_time
            counts[channel.id] = counts.get(channel.id, 0) + 1
            if channel.id in cdr:
                obj = ros_to_dict(cdr[channel.id](msg.data))
                if schema.name.endswith("WithElements"):
                    assert "damper_force_n" in obj, f"{channel.topic}: no element forces"
            else:
                obj = json.loads(msg.data, parse_constant=lambda c: fail(f"non-JSON constant {c}"))
            walk_numbers(obj)
            errors = sorted(validators[channel.id].iter_errors(obj), key=str)
            if errors:
                fail(f"{channel.topic} at {msg.log_time}: {errors[0].message}")
            if channel.topic == "/tf":
                for tr in obj["transforms"]:
                    assert ts_ns(tr["timestamp"]) == msg.log_time, "tf timestamp"
                    parents[tr["child_frame_id"]] = tr["parent_frame_id"]
                    tf_times.setdefault(tr["child_frame_id"], msg.log_time)
            elif channel.topic == "/scene":
                for e in obj["entities"]:
                    assert ts_ns(e["timestamp"]) == msg.log_time, "scene timestamp"
                    scene_checks.append((e["frame_id"], msg.log_time))
            else:
                assert ts_ns(obj["timestamp"]) == msg.log_time, f"{channel.topic} timestamp"
        stats = s.statistics
        assert stats.message_count == sum(counts.values()), "statistics message count"
        for cid, n in counts.items():
            assert stats.channel_message_counts[cid] == n, f"count of channel {cid}"
        assert stats.message_start_time > 0
        # Frame tree connected from world.
        for frame in parents:
            seen, f2 = set(), frame
            while f2 != "world":
                assert f2 in parents and f2 not in seen, f"frame {frame} not connected to world"
                seen.add(f2)
                f2 = parents[f2]
        for frame, t in scene_checks:
            if frame != "world":
                assert frame in tf_times and tf_times[frame] <= t, f"/scene frame {frame} has no transform by {t}"
        assert set(parents) == {"body", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}, parents
        md = {m.name: m.metadata for m in r.iter_metadata()}
        assert "settings" in md and "summary" in md, f"metadata {list(md)}"
        atts = {a.name for a in r.iter_attachments()}
        assert {"vehicle.json", "road.json"} <= atts, atts
    by_topic = {s.channels[c].topic: n for c, n in counts.items()}
    encodings = sorted({ch.message_encoding for ch in s.channels.values()})
    print(f"python mcap: {path}: OK, {sum(counts.values())} messages {by_topic}, "
          f"encodings {encodings}, {len(s.chunk_indexes)} chunks, {n_att} attachments, "
          f"all CRCs and schemas valid")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--foxglove-schemas", required=True)
    ap.add_argument("--ridesim-schemas", required=True)
    ap.add_argument("files", nargs="+")
    a = ap.parse_args()
    fox = {}
    for name in ("FrameTransforms", "SceneUpdate"):
        fox["foxglove." + name] = json.load(open(f"{a.foxglove_schemas}/{name}.json"))
    own = {}
    for name in ("ridesim.Body", "ridesim.Wheel"):
        own[name] = json.load(open(f"{a.ridesim_schemas}/{name}.json"))
    bad = 0
    for p in a.files:
        try:
            validate(p, fox, own)
        except Exception as e:  # noqa: BLE001 - report any reader error as a failure
            print(f"python mcap: {p}: FAILED: {e}", file=sys.stderr)
            bad += 1
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

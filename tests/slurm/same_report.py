#!/usr/bin/env python3
"""Checks that two ridesim report folders are the same report: the same files, byte for byte,
except what a sharded run cannot share with a single process (docs/cluster.md):

- the wall time: `elapsed_s` and `threads` in JSON files, and the sentence
  "Wall time X s on T thread(s)[, summed over the N shards it was merged from]." in report.md
  and report.html;
- the command line under "Version and command line" (a merged report names the sweep's
  command; the single run its own argv, with its own --out).

Anything else that differs fails, with the first differing line. Usage:
    same_report.py SINGLE_DIR MERGED_DIR
"""

import json
import os
import re
import sys

WALL = re.compile(rb"Wall time [0-9.]+ s on [0-9]+ thread\(s\)(, summed over the [0-9]+ shards it was merged from)?\.")
# The fenced command line of report.md and its <pre><code> rendering in report.html.
CMD_MD = re.compile(rb"(## Version and command line\n\nridesim [^\n]*\n\n```\n)[^\n]*(\n```)")
CMD_HTML = re.compile(rb"(Version and command line</h2>.*?<pre><code>)[^<]*(</code></pre>)", re.S)
WALL_KEYS = {"elapsed_s", "threads"}


def strip_keys(v):
    if isinstance(v, dict):
        return {k: strip_keys(x) for k, x in v.items() if k not in WALL_KEYS}
    if isinstance(v, list):
        return [strip_keys(x) for x in v]
    return v


def files(root):
    out = set()
    for d, _, fs in os.walk(root):
        for f in fs:
            out.add(os.path.relpath(os.path.join(d, f), root))
    return out


def main(single, merged):
    a, b = files(single), files(merged)
    if a != b:
        sys.exit(f"different files: only single {sorted(a - b)}, only merged {sorted(b - a)}")
    masked = []
    for rel in sorted(a):
        x = open(os.path.join(single, rel), "rb").read()
        y = open(os.path.join(merged, rel), "rb").read()
        if x == y:
            continue
        if rel.endswith(".json"):
            jx, jy = json.loads(x), json.loads(y)
            if strip_keys(jx) != strip_keys(jy):
                sys.exit(f"{rel}: differs beyond {sorted(WALL_KEYS)}")
            masked.append(f"{rel} (elapsed_s/threads)")
            continue
        mx, my = x, y
        for pat, rep in ((WALL, b"Wall time - s on - thread(s)."),):
            mx, my = pat.sub(rep, mx), pat.sub(rep, my)
        for pat in (CMD_MD, CMD_HTML):
            mx = pat.sub(rb"\1-\2", mx)
            my = pat.sub(rb"\1-\2", my)
        if mx != my:
            lx, ly = mx.split(b"\n"), my.split(b"\n")
            for i, (p, q) in enumerate(zip(lx, ly)):
                if p != q:
                    sys.exit(f"{rel}: line {i + 1} differs:\n  single: {p[:300]!r}\n  merged: {q[:300]!r}")
            sys.exit(f"{rel}: differs in length ({len(lx)} vs {len(ly)} lines)")
        masked.append(f"{rel} (wall time, command line)")
    print(f"same report: {len(a)} files; identical bytes except {masked or 'nothing'}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])

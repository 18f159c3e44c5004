# Regenerates the MCAP conformance files from their JSON descriptions, a port of
# tests/conformance/scripts/generate-inputs.ts (foxglove/mcap); verified against the LFS pointers' sha256.
import json, struct, sys, zlib, hashlib, subprocess, os
GIT = sys.argv[1]; OUT = sys.argv[2]
def git(*a): return subprocess.run(["git", "--git-dir", GIT, *a], capture_output=True, check=True).stdout
MAGIC = b"\x89MCAP0\r\n"
def s(x): b = x.encode(); return struct.pack("<I", len(b)) + b
def u8(v): return struct.pack("<B", int(v))
def u16(v): return struct.pack("<H", int(v))
def u32(v): return struct.pack("<I", int(v))
def u64(v): return struct.pack("<Q", int(v))
def tarr(items, kf, vf):
    body = b"".join(kf(k) + vf(v) for k, v in items); return u32(len(body)) + body
PAD = b"\x01\xff\xff"
class B:
    def __init__(self, pad): self.buf = bytearray(); self.pad = pad
    def rec(self, op, body, padable=True):
        if self.pad and padable: body += PAD
        self.buf += bytes([op]) + u64(len(body)) + body; return 9 + len(body)
def F(r): return dict(r["fields"])
def data(v): return bytes(int(x) for x in v)
def schema(f): return u16(f["id"]) + s(f["name"]) + s(f["encoding"]) + u32(len(data(f["data"]))) + data(f["data"])
def channel(f): return u16(f["id"]) + u16(f["schema_id"]) + s(f["topic"]) + s(f["message_encoding"]) + tarr(f["metadata"].items(), s, s)
def message(f): return u16(f["channel_id"]) + u32(f["sequence"]) + u64(f["log_time"]) + u64(f["publish_time"]) + data(f["data"])
def gen(records, feats):
    b = B("pad" in feats); b.buf += MAGIC; b.rec(1, s("") + s(""))
    chunk = B(False) if "ch" in feats else None
    mindex = {} if chunk is not None and "mx" in feats else None
    cstart = cend = None; nmsg = 0
    mc = 0; chc = 0; sc = 0; ac = 0; mdc = 0; mst = met = None; cmc = {}
    mdx = []; atx = []; chx = []
    inputs = []
    for r in records:
        if r["type"] == "DataEnd": break
        if r["type"] != "Header": inputs.append(r)
    for r in inputs:
        t = r["type"]; f = F(r)
        if t == "Schema":
            sc += 1; (chunk or b).rec(3, schema(f))
        elif t == "Channel":
            chc += 1
            if mindex is not None and int(f["id"]) not in mindex: mindex[int(f["id"])] = []
            (chunk or b).rec(4, channel(f))
        elif t == "Message":
            mc += 1; cid = int(f["channel_id"]); lt = int(f["log_time"]); cmc[cid] = cmc.get(cid, 0) + 1
            if chunk is not None:
                if nmsg == 0 or lt < cstart: cstart = lt
                if nmsg == 0 or lt > cend: cend = lt
                if mindex is not None: mindex.setdefault(cid, []).append((lt, len(chunk.buf)))
                nmsg += 1; chunk.rec(5, message(f), False)
            else: b.rec(5, message(f), False)
            if mst is None or lt < mst: mst = lt
            if met is None or lt > met: met = lt
        elif t == "Attachment":
            ac += 1; off = len(b.buf); d = data(f["data"])
            fields = u64(f["log_time"]) + u64(f["create_time"]) + s(f["name"]) + s(f["media_type"]) + u64(len(d)) + d
            ln = b.rec(9, fields + u32(zlib.crc32(fields)))
            if "ax" in feats: atx.append((off, ln, f, len(d)))
        elif t == "Metadata":
            mdc += 1; off = len(b.buf); ln = b.rec(12, s(f["name"]) + tarr(f["metadata"].items(), s, s))
            if "mdx" in feats: mdx.append((off, ln, f["name"]))
    if chunk is not None:
        cso = len(b.buf); cb = bytes(chunk.buf)
        cl = b.rec(6, u64(cstart or 0) + u64(cend or 0) + u64(len(cb)) + u32(zlib.crc32(cb)) + s("") + u64(len(cb)) + cb, False)
        mio = {}; mil = 0
        for cid, recs in (mindex or {}).items():
            mio[cid] = len(b.buf); mil += b.rec(7, u16(cid) + u32(16 * len(recs)) + b"".join(u64(a) + u64(o) for a, o in recs))
        if "chx" in feats: chx.append((cstart or 0, cend or 0, cso, cl, mio, mil, len(cb)))
    b.rec(15, u32(zlib.crc32(bytes(b.buf))), False)
    ss = len(b.buf)
    def group(fn):
        st = len(b.buf); fn(); return st, len(b.buf) - st
    rs = group(lambda: [b.rec(3, schema(F(r))) for r in inputs if r["type"] == "Schema"] if "rsh" in feats else None)
    rc = group(lambda: [b.rec(4, channel(F(r))) for r in inputs if r["type"] == "Channel"] if "rch" in feats else None)
    stt = group(lambda: b.rec(11, u64(mc) + u16(sc) + u32(chc) + u32(ac) + u32(mdc) + u32(1 if chunk is not None else 0) + u64(mst or 0) + u64(met or 0) + tarr(cmc.items(), u16, u64)) if "st" in feats else None)
    mdg = group(lambda: [b.rec(13, u64(o) + u64(l) + s(n)) for o, l, n in mdx])
    atg = group(lambda: [b.rec(10, u64(o) + u64(l) + u64(f["log_time"]) + u64(f["create_time"]) + u64(ds) + s(f["name"]) + s(f["media_type"])) for o, l, f, ds in atx])
    chg = group(lambda: [b.rec(8, u64(a) + u64(e) + u64(o) + u64(l) + u32(10 * len(mio)) + b"".join(u16(k) + u64(v) for k, v in mio.items()) + u64(mil) + s("") + u64(sz) + u64(sz)) for a, e, o, l, mio, mil, sz in chx])
    has_summary = len(b.buf) != ss
    sos = 0
    if "sum" in feats:
        sos = len(b.buf)
        for opc, (st, ln) in [(3, rs), (4, rc), (11, stt), (13, mdg), (10, atg), (8, chg)]:
            if ln: b.rec(14, u8(opc) + u64(st) + u64(ln))
    tail = bytes([2]) + u64(20) + u64(ss if has_summary else 0) + u64(sos)
    crc = zlib.crc32(tail, zlib.crc32(bytes(b.buf[ss:])))
    b.buf += tail + u32(crc) + MAGIC
    return bytes(b.buf)
names = git("ls-tree", "-r", "HEAD", "--name-only").decode().split()
ok = bad = 0
os.makedirs(OUT, exist_ok=True)
for p in names:
    if not (p.startswith("tests/conformance/data/") and p.endswith(".json")): continue
    j = json.loads(git("show", "HEAD:" + p))
    out = gen(j["records"], set(j["meta"]["variant"]["features"]))
    ptr = git("show", "HEAD:" + p[:-5] + ".mcap").decode()
    oid = [l.split(":")[1] for l in ptr.splitlines() if l.startswith("oid")][0]
    if hashlib.sha256(out).hexdigest() == oid: ok += 1
    else: bad += 1; print("MISMATCH", p, len(out), ptr.split()[-1])
    open(os.path.join(OUT, os.path.basename(p)[:-5] + ".mcap"), "wb").write(out)
print(f"{ok} identical to the LFS objects, {bad} differ")

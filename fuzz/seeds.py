#!/usr/bin/env python3
"""Writes the first seeds of fuzz/corpus/ (scripts/fuzz.sh grows and merges
them): wire messages encoded by hand after proto/posewatch.proto, a sample
log, Wii Remote input reports from the hidlog fixtures, a small BVH, the
skeleton mappings and a credentials file. Run from the repository root."""
import glob, os, re, struct

def varint(n):
    n &= (1 << 64) - 1
    out = b""
    while True:
        b = n & 0x7F
        n >>= 7
        out += bytes([b | (0x80 if n else 0)])
        if not n:
            return out

def key(field, wire):
    return varint(field << 3 | wire)

def vi(field, n): return key(field, 0) + varint(n)
def f32(field, x): return key(field, 5) + struct.pack("<f", x)
def f64(field, x): return key(field, 1) + struct.pack("<d", x)
def ld(field, b): return key(field, 2) + varint(len(b)) + b
def vec(x, y, z): return f32(1, x) + f32(2, y) + f32(3, z)

def sample(site, seq, t, ax=0.0, ay=9.81, az=0.0):
    return (vi(1, site) + vi(2, seq) + vi(3, t) + vi(4, t) + ld(5, vec(ax, ay, az)) +
            ld(6, vec(0.1, 0, -0.2)) + ld(7, f32(1, 1.0)) + vi(9, 1) + vi(10, 200))

def batch(first, frames, t0=1_000_000, end=False):
    body = b"".join(ld(1, sample(site, first + f, t0 + (first + f) * 10_000))
                    for f in range(frames) for site in (0, 1, 2, 3, 4))
    return body + vi(2, t0) + (vi(3, 1) if end else b"")

def frame(payload): return struct.pack(">I", len(payload)) + payload

hello = ld(1, vi(1, 1) + vi(2, 1) + ld(3, b"ward-3") + ld(4, b"0123456789abcdef." + b"0" * 64) +
           ld(5, b"fuzz") + vi(6, 7))
samples = ld(3, batch(1, 3))
ending = ld(3, batch(4, 1, end=True))
joint = lambda name, parent, ch, end=False: ld(1, ld(1, name) + vi(2, parent) + ld(3, vec(0, 10, 0)) +
                                               ld(4, ch) + (vi(5, 1) if end else b""))
skeleton = ld(5, joint(b"Hips", -1, b"Xposition Yposition Zposition Zrotation Xrotation Yrotation") +
              joint(b"Head", 0, b"Zrotation Xrotation Yrotation") + joint(b"End", 1, b"", True) +
              f64(2, 0.01) + f64(3, 30.0) + ld(4, b"walking"))
pose = ld(6, vi(1, 1) + f64(2, 0.5) + ld(3, vec(0, 1, 0)) +
          ld(4, struct.pack("<12f", 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0)))
ack = ld(11, vi(1, 1) + ld(2, b"nurse") + vi(3, 1))
replay = ld(14, vi(1, 1) + f64(2, 0.0) + f64(3, 1.0))

def put(name, file, data):
    d = os.path.join("fuzz/corpus", name)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, file), "wb") as f:
        f.write(data)

for n, payload in [("hello", hello), ("samples", samples), ("end", ending), ("skeleton", skeleton),
                   ("pose", pose), ("ack", ack), ("replay", replay)]:
    put("envelope", n, payload)
put("frame_decoder", "session", b"\x07" + frame(hello) + frame(samples) + frame(ending))
put("frame_decoder", "viewer", b"\x00" + frame(hello) + frame(ack) + frame(replay))
header = b"PWSAMPLE" + struct.pack(">I", 1)
put("sample_log", "log", header + frame(batch(1, 4)) + frame(batch(5, 2, end=True)))
put("sample_log", "torn", header + frame(batch(1, 2))[:-3])

for path in sorted(glob.glob("tests/fixtures/hidlog/*.hidlog")):
    base = os.path.basename(path)[:-len(".hidlog")]
    put("hidlog", base, open(path, "rb").read())
    reports = b""
    for line in open(path):
        m = re.match(r"\s*\d+\s+in\s+([0-9a-fA-F ]+)$", line)
        if m:
            r = bytes.fromhex(m.group(1))
            reports += bytes([len(r)]) + r
    put("wiimote_reports", base, reports)

put("bvh_reader", "two_joints.bvh", b"""HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Head
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 10 5 0 3 2 1
""")
for path in sorted(glob.glob("skeletons/*.toml")):
    put("skeleton_mapping", os.path.basename(path), open(path, "rb").read())
put("credentials", "two.toml", b'''format = 1

[[credential]]
id = "0123456789abcdef"
name = "Nurse Jo"
role = "clinic"
sessions = ["*"]
hash = "blake2b:''' + b"ab" * 16 + b":" + b"cd" * 32 + b'''"
created = "2026-12-15T19:00:00Z"
revoked = false

[[credential]]
id = "fedcba9876543210"
name = "ward-3 laptop"
role = "capture"
sessions = ["ward-3"]
hash = "blake2b:''' + b"01" * 16 + b":" + b"23" * 32 + b'''"
created = "2026-12-15T19:00:00Z"
revoked = true
''')

# SisFall: two good lines in the dataset's format (CRLF, ';'), a blank line,
# and one cut short.
good = b"  -9,-257, -25,  84, 247,  27,-120,-987,  63;\r\n"
put("sisfall", "two_lines.txt", good + b"  -3,-263, -23,  99, 258,  35,-110,-1016,  68;\r\n \r\n")
put("sisfall", "cut.txt", good * 3 + b"  -1,-270, -2")

#!/usr/bin/env python3
"""Cross-check ridesim's OpenCRG output with the ASAM OpenCRG C-API (through the `pycrg`
bindings from PyPI) and scipy's Welch PSD against `ridesim road analyze --psd-out`.

Not part of `cargo test` (it needs Python packages); run it by hand after changing the writer:

    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install pycrg numpy scipy
    cargo build && /tmp/venv/bin/python crates/road/tools/check_opencrg_capi.py target/debug/ridesim

It generates a class-D road as CSV, LRFI and KRBI, loads both .crg files with the C-API
(crgLoaderReadFile + crgCheck), evaluates z at every node on both wheel paths and midway, and
requires agreement with the CSV heights within the format's rounding. It then compares the
Welch PSD of the CSV from scipy.signal.welch with ridesim's.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import pycrg
from scipy.signal import welch

ridesim = sys.argv[1] if len(sys.argv) > 1 else "target/debug/ridesim"
tmp = tempfile.mkdtemp()
track = 1.5
common = ["--class", "D", "--length-m", "300", "--seed", "5", "--track-m", str(track)]


def run(*args):
    subprocess.run([ridesim, *args], check=True, stdout=subprocess.DEVNULL)


csv = os.path.join(tmp, "d.csv")
run("road", "generate", *common, "--out", csv)
data = np.loadtxt(csv, delimiter=",", skiprows=1)
s, left, right = data[:, 0], data[:, 1], data[:, 2]

print(pycrg.get_release_info())
for name, fmt, tol in [("d.crg", "crg", 1e-7), ("d_bin.crg", "crg-binary", 5e-8)]:
    path = os.path.join(tmp, name)
    run("road", "generate", *common, "--format", fmt, "--out", path)
    with pycrg.DataSet.open(path) as ds:
        ds.check()
        cp = ds.create_contact_point()
        zl = np.array([cp.uv_to_z(u, track / 2) for u in s])
        zr = np.array([cp.uv_to_z(u, -track / 2) for u in s])
        zc = np.array([cp.uv_to_z(u, 0.0) for u in s])
        u_range, v_range = ds.u_range(), ds.v_range()
    err = max(abs(zl - left).max(), abs(zr - right).max())
    errc = abs(zc - 0.5 * (left + right)).max()
    print(f"{fmt}: u {u_range}, v {v_range}, max |z - csv| = {err:.2e} m, midway {errc:.2e} m")
    assert err < tol and errc < 2 * tol, (fmt, err, errc)

psd_csv = os.path.join(tmp, "psd.csv")
subprocess.run([ridesim, "road", "analyze", csv, "--psd-out", psd_csv], check=True,
               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
ours = np.loadtxt(psd_csv, delimiter=",", skiprows=1)
dx = s[1] - s[0]
for col, z in [(1, left), (2, right)]:
    n, p = welch(z, fs=1 / dx, window="hann", nperseg=4096, noverlap=2048, detrend="constant")
    assert np.allclose(n, ours[:, 0], rtol=1e-12, atol=1e-15)
    band = (n >= 0.011) & (n <= 2.83)  # outside, the PSD is rounding noise (1e-24 m3)
    rel = np.max(np.abs(p[band] - ours[band, col]) / p[band])
    print(f"Welch column {col}: max relative difference to scipy in the band {rel:.2e}")
    assert rel < 1e-9
print("ok")

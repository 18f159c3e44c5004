"""Hostile input from Python (issue 27 item 9; docs/reliability.md, "Python").

Wrong types, NaN, negative and huge values, repeated list items, existing outputs and missing
topics each raise one exception with a one-line message naming the field, the value and the
unit; two threads may drive at once; Ctrl-C interrupts a long drive or sweep promptly and leaves
no file behind; the in-memory time history is bounded and costs its size once. Fast: a few
seconds in all.
"""

import math
import os
import resource
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import ridesim

SHORT = dict(length_m=100, series=False, spectral=False)


def one_line(e):
    text = str(e.value)
    assert "\n" not in text and len(text) < 400, text
    return text


# ---- wrong types: TypeError naming the field, the value and the unit ----------------------

@pytest.mark.parametrize("call, kwargs, needles", [
    (ridesim.drive, dict(speed_kmh="fast"), ["speed_kmh", "'fast'", "km/h"]),
    (ridesim.drive, dict(speed_kmh=None), ["speed_kmh", "None", "km/h"]),
    (ridesim.drive, dict(speed_kmh=True), ["speed_kmh", "True", "km/h"]),
    (ridesim.drive, dict(length_m=[100]), ["length_m", "[100]", " m"]),
    (ridesim.drive, dict(dt_s="1ms"), ["dt_s", "'1ms'", " s"]),
    (ridesim.drive, dict(record_rate_hz=b"100"), ["record_rate_hz", "Hz"]),
    (ridesim.drive, dict(seed=1.5), ["seed", "1.5"]),
    (ridesim.drive, dict(seed="7"), ["seed", "'7'"]),
    (ridesim.drive, dict(scenario="1"), ["scenario", "'1'"]),
    (ridesim.drive, dict(road_class=3), ["road_class", "3"]),
    (ridesim.drive, dict(series="yes"), ["series", "'yes'"]),
    (ridesim.drive, dict(mcap=42), ["mcap", "42", "PathLike"]),
    (ridesim.drive, dict(vehicle=3.5), ["vehicle", "3.5"]),
    (ridesim.compare, dict(seeds="12"), ["seeds", "'12'"]),
    (ridesim.compare, dict(speeds_kmh=[50, "80"]), ["speeds_kmh", "'80'", "km/h"]),
    (ridesim.compare, dict(classes="C"), ["classes", "'C'"]),
    (ridesim.road, dict(length_m="long"), ["length_m", "'long'", " m"]),
    (ridesim.frf, dict(points=4.5), ["points", "4.5"]),
    (ridesim.read_mcap, dict(path="x.mcap", topics="/body"), ["topics", "'/body'"]),
])
def test_a_wrong_type_is_a_one_line_type_error(call, kwargs, needles):
    with pytest.raises(TypeError) as e:
        call(**kwargs)
    text = one_line(e)
    for n in needles:
        assert n in text, (n, text)


def test_numpy_numbers_are_numbers():
    a = ridesim.drive(speed_kmh=np.float64(60), length_m=np.int64(100), seed=np.uint64(3),
                      series=False, spectral=False)
    b = ridesim.drive(speed_kmh=60.0, length_m=100, seed=3, series=False, spectral=False)
    assert a["wheels"] == b["wheels"]


# ---- NaN, infinity, negative, huge: RidesimError (a ValueError) with field, value, unit ---

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize("kwargs, needle", [
    (dict(speed_kmh=NAN), "speed_kmh must be > 0 km/h, got NaN km/h"),
    (dict(speed_kmh=INF), "speed_kmh must be > 0 km/h, got inf km/h"),
    (dict(speed_kmh=-80), "speed_kmh must be > 0 km/h, got -80 km/h"),
    (dict(speed_kmh=1e308), "speed_kmh must be <= 1000 km/h, got 1e308 km/h"),
    (dict(speed_kmh=-1e308), "got -1e308 km/h"),
    (dict(length_m=NAN), "length_m must be > 0 m, got NaN m"),
    (dict(length_m=-5), "length_m must be > 0 m, got -5 m"),
    (dict(length_m=1e308), "steps"),
    (dict(duration_s=INF, length_m=None), "duration_s must be > 0 s, got inf s"),
    (dict(dt_s=NAN), "dt_s must be > 0 s, got NaN s"),
    (dict(dt_s=-0.001), "dt_s must be > 0 s, got -0.001 s"),
    (dict(settle_s=NAN), "settle_s must be >= 0 s, got NaN s"),
    (dict(settle_s=-1e300), "settle_s must be >= 0 s, got -1e300 s"),
    (dict(record_rate_hz=NAN), "record_rate_hz"),
    (dict(record_rate_hz=1e308), "1e308 Hz"),
    (dict(psd=True, psd_segment_s=NAN), "psd_segment_s must be > 0 s, got NaN s"),
    (dict(seed=-1), "seed must be an integer 0..=18446744073709551615, got -1"),
    (dict(seed=2**64),
     "seed must be an integer 0..=18446744073709551615, got 18446744073709551616"),
    (dict(seed=10**30), "got 1.000000e+30"),
    (dict(scenario=-1), "-1"),
])
def test_bad_numbers_raise_one_line_errors(kwargs, needle):
    args = {**SHORT, **kwargs}
    t = time.monotonic()
    with pytest.raises(ridesim.RidesimError) as e:
        ridesim.drive(**args)
    assert time.monotonic() - t < 2.0, "refused before any work"
    text = one_line(e)
    assert needle in text, text
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("call, kwargs, needle", [
    (ridesim.road, dict(length_m=NAN), "NaN m"),
    (ridesim.road, dict(length_m=1e308), "length_m"),
    (ridesim.road, dict(track_m=-1e308), "track_m must be > 0 m, got -1e308 m"),
    (ridesim.road, dict(dx_m=0.0), "dx_m"),
    (ridesim.compare, dict(speeds_kmh=[NAN]), "speeds_kmh must be > 0 km/h, got NaN km/h"),
    (ridesim.compare, dict(speeds_kmh=[-1e308]), "got -1e308 km/h"),
    (ridesim.compare, dict(seeds=[-1]), "seeds must be an integer"),
    (ridesim.compare, dict(length_m=INF), "length_m must be > 0 m, got inf m"),
    (ridesim.compare, dict(scenarios=[99]), "99"),
    (ridesim.modes, dict(scenarios=[0]), "0"),
])
def test_bad_numbers_elsewhere_raise_one_line_errors(call, kwargs, needle):
    with pytest.raises(ridesim.RidesimError) as e:
        call(**kwargs)
    text = one_line(e)
    assert needle in text, text
    assert len(text) < 300, text


# Relies on the library's bound on the frequency grid (issue 27, another item: the size of
# `spectra::log_grid`): a huge grid must be refused with a ValueError, not allocated. Run in a
# subprocess, so that an unbounded allocation (an abort) fails this test, not the whole suite.
FRF = textwrap.dedent("""
    import ridesim
    try:
        ridesim.frf(scenarios=[1], points=10**12)
    except ValueError as e:
        print("ValueError:", e)
""")


def test_a_huge_frequency_grid_is_refused():
    run = subprocess.run([sys.executable, "-c", FRF], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr[:300]  # e.g. "memory allocation of ... failed"
    lines = run.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ValueError: "), run.stdout
    assert "points" in lines[0], lines[0]


# ---- repeated list items: refused by the library (Study::check), as on the command line ---

@pytest.mark.parametrize("kwargs, needle", [
    (dict(seeds=[1, 1]), "seeds lists seed 1 twice"),
    (dict(seeds=[1, 2, 3, 2]), "seed 2 twice"),
    (dict(speeds_kmh=[50, 50.0]), "speeds_kmh lists 50 km/h twice"),
    (dict(models=["paper", "paper"]), "paper"),
    (dict(scenarios=[1, 1]), "S1"),
    (dict(classes=["C", "c"]), "class C"),
])
def test_repeated_items_are_refused_before_any_work(kwargs, needle):
    base = dict(models=["paper"], scenarios=[1], classes=["C"], speeds_kmh=[80], seeds=[1],
                length_m=200)
    t = time.monotonic()
    with pytest.raises(ridesim.RidesimError) as e:
        ridesim.compare(**{**base, **kwargs})
    assert time.monotonic() - t < 1.0
    text = one_line(e)
    assert needle in text and ("twice" in text or "share" in text), text


# ---- outputs and files ---------------------------------------------------------------------

def test_an_existing_output_says_overwrite_true(tmp_path):
    keep = tmp_path / "mine.mcap"
    keep.write_bytes(b"my data")
    with pytest.raises(ridesim.RidesimError) as e:
        ridesim.drive(mcap=keep, **SHORT)
    text = one_line(e)
    assert "already exists" in text and "overwrite=True" in text, text
    assert "--force" not in text, text
    assert keep.read_bytes() == b"my data"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.mcap"]


def test_a_missing_topic_lists_the_files_topics(tmp_path):
    path = tmp_path / "d.mcap"
    ridesim.drive(mcap=path, **SHORT)
    topics = set(ridesim.read_mcap(path)) | {"/scene"}
    with pytest.raises(ridesim.RidesimError) as e:
        ridesim.read_mcap(path, topics=["/nope"])
    text = one_line(e)
    listed = text.split("(topics: ")[1].rstrip(")").split(", ")
    assert set(listed) >= topics and len(listed) >= 6, text


# ---- the in-memory time history: bounded, and costs its size once -------------------------

def test_a_series_beyond_the_bound_is_refused_up_front():
    # 200 km at 72 km/h every step: 10^7 samples x 44 columns = 3.5 GB, over the 2 GB bound.
    t = time.monotonic()
    with pytest.raises(ridesim.RidesimError) as e:
        ridesim.drive(length_m=200_000, spectral=False)
    assert time.monotonic() - t < 1.0, "before any work"
    text = one_line(e)
    assert "10000001 samples" in text and "2000000000 bytes" in text, text
    assert "record_rate_hz <= 568" in text, text
    # The same drive decimated to 10 Hz (or without series) is accepted: not run here.


def test_series_arrays_are_writable_views_without_a_copy():
    d = ridesim.drive(length_m=200, spectral=False)
    a = d["series"]["tire_load_n_fl"]
    assert a.dtype == np.float64 and a.flags.writeable and a.flags.c_contiguous
    if sys.byteorder == "little":
        # A view of the extension's bytearray (through a memoryview), not a copy.
        base = a.base.obj if isinstance(a.base, memoryview) else a.base
        assert isinstance(base, bytearray), type(a.base)
    a[0] = 1.0  # writable


PEAK = textwrap.dedent("""
    import resource, sys, numpy, ridesim
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    d = ridesim.drive(length_m=5760, spectral=False)  # 288 001 rows x 44 columns: 101 MB
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    n = sum(a.nbytes for a in d["series"].values())
    print(before * 1024, after * 1024, n)
""")


def test_the_series_memory_peak_is_its_size_not_twice_it():
    run = subprocess.run([sys.executable, "-c", PEAK], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr
    before, after, n = map(int, run.stdout.split())
    assert n > 100e6
    # The road (0.1 MB) and the solver are small: what grows is the series, once (plus one
    # column in flight), where growing vectors and a bytes copy took over twice as much.
    assert after - before < 1.5 * n, (after - before, n)


# ---- two threads driving at once -----------------------------------------------------------

def test_two_threads_drive_at_once_as_they_would_in_turn():
    kwargs = [dict(road_class="C", speed_kmh=80, length_m=1500, seed=s, model="realistic")
              for s in (1, 2)]
    want = [ridesim.drive(**k) for k in kwargs]
    got = [None, None]
    errors = []

    def work(i):
        try:
            got[i] = ridesim.drive(**kwargs[i])
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors, errors
    for g, w in zip(got, want):
        assert g["wheels"] == w["wheels"] and g["body"] == w["body"]
        for k, col in w["series"].items():
            assert np.array_equal(g["series"][k], col), k
    assert got[0]["wheels"] != got[1]["wheels"]


def test_a_drive_releases_the_gil():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        start = time.monotonic()
        ridesim.drive(length_m=40000, series=False, spectral=False)  # 2 M steps
        end = time.monotonic()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    # The other thread kept running during the drive (no gap of the drive's length).
    assert end - start > 0.05 and len(during) >= 5, (end - start, len(during))


# ---- Ctrl-C ---------------------------------------------------------------------------------

CHILD = textwrap.dedent("""
    import sys, time, ridesim
    out = sys.argv[1]
    what = sys.argv[2]
    print("started", flush=True)
    try:
        if what == "drive":
            # 10 simulated hours at 1 km/h (a 10 km road, made in milliseconds): minutes of
            # work, recorded to MCAP.
            ridesim.drive(speed_kmh=1, duration_s=36000, series=False, spectral=False,
                          mcap=out + "/drive.mcap")
        elif what == "road":
            # A 400 km road and its analysis (about a second): work that cannot stop, given
            # its grace and then left to finish in the background.
            ridesim.road(length_m=400_000)
        else:
            # A 72-run sweep of 20 km drives.
            ridesim.compare(models=["paper"], scenarios=[1, 2, 3, 4, 5, 6], classes=["C", "D"],
                            speeds_kmh=[50, 80, 110], seeds=[1, 2], length_m=20000)
    except KeyboardInterrupt:
        print("interrupted", time.monotonic(), flush=True)
        sys.exit(130)
    print("finished", flush=True)
""")


@pytest.mark.parametrize("what", ["drive", "compare", "road"])
def test_ctrl_c_interrupts_a_long_call_promptly_and_leaves_nothing(tmp_path, what):
    out = tmp_path / "out"
    out.mkdir()
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(out), what],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "started"
        if what == "drive":
            # Into the drive: the recording's temporary file exists while it runs.
            deadline = time.monotonic() + 10
            while not any(p.name.startswith(".drive.mcap") for p in out.iterdir()):
                assert time.monotonic() < deadline and child.poll() is None
                time.sleep(0.01)
        time.sleep(0.1 if what == "road" else 0.3)
        assert child.poll() is None, "still running"
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        stdout, stderr = child.communicate(timeout=5)
        exited = time.monotonic()
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 130, (child.returncode, stdout, stderr)
    line = stdout.strip().splitlines()[-1].split()
    assert line[0] == "interrupted", stdout
    latency = float(line[1]) - sent
    print(f"{what}: KeyboardInterrupt {latency * 1000:.0f} ms after SIGINT, "
          f"exit after {(exited - sent) * 1000:.0f} ms")
    assert latency < 0.5, latency
    assert exited - sent < 2.0
    assert list(out.iterdir()) == [], "no file left behind"

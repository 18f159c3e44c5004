"""pytest suite of the ridesim Python package (run by tests/python/run.sh from .ci/run).

The checks are independent answers: the command line's own output for the same inputs (bit for
bit), the statistics recomputed from the returned time history, the frequency-domain solution,
closed forms of the quarter car, and the library's one-line errors.
"""

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ridesim

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("RIDESIM_BIN", str(ROOT / "target" / "release" / "ridesim"))
WHEELS = ["fl", "fr", "rl", "rr"]


def cli(*args):
    run = subprocess.run([BIN, *args], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return run


def test_drive_equals_the_command_line_bit_for_bit(tmp_path):
    summary = tmp_path / "s.json"
    cli("drive", "--class", "C", "--speed-kmh", "80", "--length-m", "400", "--seed", "7",
        "--spectral", "--summary-json", str(summary))
    want = json.loads(summary.read_text())
    got = ridesim.drive(road_class="C", speed_kmh=80, length_m=400, seed=7, series=False)
    for w in WHEELS:
        for key in ["dlc", "dynamic_load_rms_n", "lift_off_fraction", "min_load_n",
                    "suspension_travel_rms_m"]:
            assert got["wheels"][w][key] == want["wheels"][w][key], (w, key)
    assert got["body"] == want["body"]
    assert got["spectral"] == want["spectral"]
    assert got["steps_done"] == want["steps_done"]
    assert "series" not in got


def test_the_time_history_rebuilds_the_summary():
    # With a tire footprint the road rate is continuous (no load jumps at road nodes), so the
    # summary's load RMS is exactly the RMS of the evaluated samples.
    d = ridesim.drive(road_class="C", speed_kmh=80, length_m=500, model="realistic")
    s = d["series"]
    assert isinstance(s["t_s"], np.ndarray) and s["t_s"].dtype == np.float64
    assert len(s["t_s"]) == d["steps_done"] + 1
    assert np.allclose(np.diff(s["t_s"]), d["dt_s"], rtol=0, atol=1e-12)
    evaluated = s["t_s"] >= d["settling_s"] - 0.5 * d["dt_s"]
    for w in WHEELS:
        assert np.all(s[f"load_jump_n_{w}"] == 0.0)
        f = s[f"tire_load_n_{w}"][evaluated] - d["wheels"][w]["static_load_n"]
        rms = math.sqrt(np.mean(f * f))
        assert rms == pytest.approx(d["wheels"][w]["dynamic_load_rms_n"], rel=1e-9)
        # Hop = road - tire deflection, sample by sample.
        hop = s[f"road_m_{w}"] - s[f"tire_deflection_m_{w}"]
        assert np.allclose(hop, s[f"hop_m_{w}"], rtol=0, atol=1e-12)
    wk = s["heave_acc_wk_m_s2"][evaluated]
    assert math.sqrt(np.mean(wk * wk)) == pytest.approx(d["body"]["heave_acc_wk_rms_m_s2"],
                                                        rel=1e-9)


def test_a_long_linear_drive_agrees_with_the_spectral_solution():
    d = ridesim.drive(road_class="C", speed_kmh=80, length_m=6000, contact="linear",
                      model="realistic", series=False)
    for w in WHEELS:
        sim, spec = d["wheels"][w]["dlc"], d["spectral"]["wheels"][w]["dlc"]
        # One 270 s realisation: the load RMS scatters by about 1/(2 sqrt(B T)) ~ 1.4 %.
        assert sim == pytest.approx(spec, rel=0.05), w


def test_modes_equal_the_command_line_and_the_quarter_car():
    got = ridesim.modes(scenarios=[1, 4])
    run = cli("modes", "--scenario", "1", "--scenario", "4", "--format", "json")
    want = json.loads(run.stdout)
    want_cases = want if isinstance(want, list) else want["cases"]
    for g, w in zip(got, want_cases):
        assert [m["undamped_hz"] for m in g["modes"]] == [m["undamped_hz"] for m in w["modes"]]
    # Wheel hop of the front axle: close to the corner's sqrt((k_s + k_t) / m_u) / 2pi.
    veh = json.loads((ROOT / "crates/model/presets/paper-vehicle.json").read_text())
    k_t = 215521.0  # scenario 1's tire, crates/model/presets/paper-tires.json
    hop = math.sqrt((veh["front_spring_n_per_m"] + k_t) / veh["front_unsprung_mass_kg"])
    hop_hz = hop / (2 * math.pi)
    front = [m["undamped_hz"] for m in got[0]["modes"] if m["label"].startswith("front_hop")]
    assert front and all(abs(f / hop_hz - 1) < 0.05 for f in front), (front, hop_hz)
    # A stiffer tire (run-flat, 0.25 MPa: scenario 4) raises every hop frequency.
    hops = lambda case: [m["undamped_hz"] for m in case["modes"] if "hop" in m["label"]]
    assert all(b > a for a, b in zip(sorted(hops(got[0])), sorted(hops(got[1]))))


def test_a_generated_road_has_its_class_and_spacing():
    r = ridesim.road(road_class="B", length_m=2000, seed=3)
    assert r["analysis"]["class"] == "B"
    assert np.allclose(np.diff(r["x_m"]), r["dx_m"])
    assert len(r["left_m"]) == len(r["right_m"]) == len(r["x_m"])
    gd_b = 64e-6  # ISO 8608 class B geometric mean Gd(n0), m^3 (A 16, B 64, C 256 x 1e-6)
    assert r["analysis"]["gd_n0_m3"] == pytest.approx(gd_b, rel=0.3)
    assert len(r["psd"]["n_cycles_per_m"]) == len(r["psd"]["left_m3"]) > 100
    # The same seed gives the same road, another seed another one.
    again = ridesim.road(road_class="B", length_m=2000, seed=3, analyze=False)
    assert np.array_equal(again["left_m"], r["left_m"]) and "analysis" not in again
    other = ridesim.road(road_class="B", length_m=2000, seed=4, analyze=False)
    assert not np.array_equal(other["left_m"], r["left_m"])


def test_compare_rows_go_into_pandas_with_common_random_numbers():
    rows = ridesim.compare(models=["paper", "realistic"], scenarios=[1, 4], classes=["C"],
                           speeds_kmh=[80], seeds=[1, 2], length_m=300)
    df = pd.DataFrame(rows)
    assert len(df) == 2 * 2 * 2
    assert {"model", "tire_set", "road", "speed_kmh", "seed", "dlc_fl",
            "spectral_dlc_fl", "flags"} <= set(df.columns)
    assert df["dlc_fl"].dtype == np.float64
    # Every tire set of a (model, seed) drives the same road realisation.
    assert (df.groupby(["model", "seed"])["road_digest"].nunique() == 1).all()
    # The stiffer front tire (S4) has the larger front DLC with a realistic tire.
    real = df[df.model == "realistic"].set_index(["tire_set", "seed"])
    for seed in [1, 2]:
        assert real.loc[("S4", seed), "dlc_fl"] > real.loc[("S1", seed), "dlc_fl"]
    agg = pd.DataFrame(ridesim.compare(models=["paper"], scenarios=[1], classes=["C"],
                                       speeds_kmh=[80], seeds=[1, 2], length_m=300,
                                       aggregate=True))
    assert len(agg) == 1 and agg.loc[0, "seeds"] == 2
    paper = df[(df.model == "paper") & (df.tire_set == "S1")]
    assert agg.loc[0, "dlc_fl"] == pytest.approx(paper["dlc_fl"].mean(), rel=1e-12)
    assert agg.loc[0, "dlc_fl_ci95"] > 0


def test_read_mcap_gives_the_recorded_signals(tmp_path):
    path = tmp_path / "d.mcap"
    d = ridesim.drive(road_class="C", speed_kmh=72, length_m=200, record_rate_hz=100,
                      mcap=path)
    signals = ridesim.read_mcap(path)
    assert {"/body", "/wheel/fl", "/wheel/rr"} <= set(signals)
    fl = signals["/wheel/fl"]
    # The recording and the in-memory series share the 100 Hz decimation (the recorder
    # forms the total load as static + dynamic: equal to the last bits).
    assert len(fl["tire_load_n"]) == len(d["series"]["t_s"]) == 1001
    assert np.allclose(fl["tire_load_n"], d["series"]["tire_load_n_fl"], rtol=1e-12, atol=0)
    assert np.allclose(fl["log_time_s"], d["series"]["t_s"], rtol=0, atol=1e-9)
    assert set(np.unique(fl["in_contact"])) <= {0.0, 1.0}
    # The default MCAP rate (200 Hz: 10 s -> 10 * 200 + 1 messages) is a plain subsample of the
    # simulation: every 5th step of the every-step series.
    default = tmp_path / "default.mcap"
    full = ridesim.drive(road_class="C", speed_kmh=72, length_m=200, mcap=default)
    fl_default = ridesim.read_mcap(default)["/wheel/fl"]
    assert len(fl_default["tire_load_n"]) == 10 * 200 + 1
    assert len(full["series"]["t_s"]) == 10 * 1000 + 1
    assert np.allclose(fl_default["tire_load_n"], full["series"]["tire_load_n_fl"][::5],
                       rtol=1e-12, atol=0)
    assert np.allclose(fl_default["log_time_s"], full["series"]["t_s"][::5], rtol=0, atol=1e-9)
    only = ridesim.read_mcap(path, topics=["/wheel/fl"])
    assert list(only) == ["/wheel/fl"]
    with pytest.raises(ridesim.RidesimError, match="/nope"):
        ridesim.read_mcap(path, topics=["/nope"])


def test_read_mcap_reads_cdr_and_json_recordings_alike(tmp_path):
    # The signals in CDR (the default) and in JSON: the same fields, bit for bit.
    runs = {}
    for enc in ("cdr", "json"):
        path = tmp_path / f"{enc}.mcap"
        ridesim.drive(road_class="D", speed_kmh=60, length_m=150, mcap=path, series=False,
                      spectral=False, mcap_encoding=enc)
        runs[enc] = ridesim.read_mcap(path)
    cdr, json_ = runs["cdr"], runs["json"]
    assert set(cdr) == set(json_) and "/wheel/rr" in cdr
    for topic in ("/body", "/wheel/fl", "/wheel/rr"):
        assert set(cdr[topic]) == set(json_[topic]), topic
        for field, values in cdr[topic].items():
            assert np.array_equal(values, json_[topic][field]), (topic, field)


@pytest.mark.parametrize("kwargs, needle", [
    (dict(road_class="Q"), "unknown ISO 8608 road class `Q`"),
    (dict(speed_kmh=-3), "speed_kmh must be > 0 km/h, got -3 km/h"),
    (dict(dt_s=0.5), "dx_m = 0.05 m"),
    (dict(integrator="euler"), "integrator must be newmark or rk4, got `euler`"),
    (dict(model="nope"), "nope"),
    (dict(scenario=13), "13"),
    (dict(record_rate_hz=-1.0), "record_rate_hz"),
    (dict(mcap_encoding="xml"), 'mcap_encoding "xml" is not one of "cdr", "json"'),
])
def test_bad_input_raises_the_one_line_error(kwargs, needle):
    with pytest.raises(ridesim.RidesimError) as e:
        ridesim.drive(length_m=100, **kwargs)
    assert needle in str(e.value)
    assert "\n" not in str(e.value)
    assert isinstance(e.value, ValueError)


def test_outputs_are_never_replaced_unasked(tmp_path):
    keep = tmp_path / "mine.mcap"
    keep.write_bytes(b"my data")
    with pytest.raises(ridesim.RidesimError, match="exists"):
        ridesim.drive(length_m=100, mcap=keep)
    assert keep.read_bytes() == b"my data"
    ridesim.drive(length_m=100, mcap=keep, overwrite=True, series=False)
    assert keep.read_bytes()[:8] == b"\x89MCAP0\r\n"
    with pytest.raises(ridesim.RidesimError):
        ridesim.drive(length_m=100, mcap=tmp_path / "no" / "such" / "dir.mcap")
    with pytest.raises(ridesim.RidesimError):
        ridesim.read_mcap(tmp_path / "missing.mcap")


def test_psd_of_a_drive_integrates_to_its_variance_beside_the_spectral_psd(tmp_path):
    d = ridesim.drive(road_class="C", speed_kmh=80, length_m=3000, model="realistic",
                      contact="linear", series=False, psd=True)
    p = d["psd"]
    f = p["f_hz"]
    df = f[1] - f[0]
    for w in WHEELS:
        var = np.sum(p[f"tire_load_{w}_n2_per_hz"]) * df
        assert math.sqrt(var) == pytest.approx(d["wheels"][w]["dynamic_load_rms_n"], rel=0.02)
        spec = np.sum(p[f"spectral_tire_load_{w}_n2_per_hz"]) * df
        assert math.sqrt(spec) == pytest.approx(d["spectral"]["wheels"][w]["dynamic_load_rms_n"],
                                                rel=0.02)
    # The command line writes the same table.
    path = tmp_path / "p.csv"
    cli("drive", "--class", "C", "--speed-kmh", "80", "--length-m", "3000", "--model",
        "realistic", "--contact", "linear", "--psd", str(path))
    table = pd.read_csv(path, float_precision="round_trip")
    assert np.array_equal(table["f_hz"].to_numpy(), f)
    assert np.allclose(table["tire_load_fl_n2_per_hz"].to_numpy(), p["tire_load_fl_n2_per_hz"],
                       rtol=0, atol=0)


def test_frf_has_the_quasi_static_and_wheel_hop_behaviour():
    cases = ridesim.frf(scenarios=[1, 4], model="paper-no-tire-damping", f_min_hz=0.05,
                        f_max_hz=40, points=600)
    assert [c["scenario"] for c in cases] == [1, 4]
    hop = []
    for c in cases:
        col = c["columns"]
        own = col["tire_load_fl_n_per_road_fl"]
        # Tire load per metre of road under the same wheel: small at low frequency (the car
        # follows the road), peaking near wheel hop.
        assert own[0] < 0.05 * own.max()
        hop.append(col["f_hz"][np.argmax(own)])
    # The stiffer run-flat 0.25 MPa tire (scenario 4) moves the peak up.
    assert 8 < hop[0] < hop[1] < 20, hop

"""Reads a `ridesim drive --timeseries` CSV with pandas and checks it against the drive's
summary JSON: the documented columns in order, one row per step, finite values, and the tire
load's RMS about the static load, with the load jumps at road nodes, equal to the summary's
dynamic load RMS (0.1 %)."""
import json
import sys

import numpy as np
import pandas as pd

csv_path, summary_path = sys.argv[1], sys.argv[2]
df = pd.read_csv(csv_path)
summary = json.load(open(summary_path))
body = ["t_s", "distance_m", "heave_m", "roll_rad", "pitch_rad", "heave_rate_m_s",
        "roll_rate_rad_s", "pitch_rate_rad_s", "heave_acc_m_s2", "roll_acc_rad_s2",
        "pitch_acc_rad_s2", "heave_acc_wk_m_s2"]
wheel = ["road_m", "hop_m", "suspension_travel_m", "tire_deflection_m", "tire_load_n",
         "in_contact", "load_jump_n", "load_jump_at"]
expected = body + [f"{q}_{w}" for w in ["fl", "fr", "rl", "rr"] for q in wheel]
assert list(df.columns) == expected, list(df.columns)
assert len(df) == summary["steps_done"] + 1, (len(df), summary["steps_done"])
assert all(dt.kind == "f" for dt in df.dtypes), df.dtypes
assert np.isfinite(df.to_numpy()).all()
ev = df[df.t_s >= summary["settling_s"] - 0.5 * summary["dt_s"]]
for w in ["fl", "fr", "rl", "rr"]:
    s = summary["wheels"][w]
    f = (ev[f"tire_load_n_{w}"] - s["static_load_n"]).to_numpy()
    j = ev[f"load_jump_n_{w}"].to_numpy()[1:]
    th = ev[f"load_jump_at_{w}"].to_numpy()[1:]
    f0, f1 = f[:-1], f[1:]
    # A step whose load jumped at a road node: the load linear on each side of the jump,
    # integral (a^2 + ab + b^2)/3 per unit length, in place of the samples' trapezoid.
    before = f0 + th * (f1 - j - f0)
    seg = lambda a, b, length: length * (a * a + a * b + b * b) / 3.0
    exact = seg(f0, before, th) + seg(before + j, f1, 1.0 - th)
    excess = np.where(j != 0.0, exact - 0.5 * (f0 * f0 + f1 * f1), 0.0)
    assert (j != 0.0).sum() > 100, (w, "too few road-node jumps", (j != 0.0).sum())
    rms = np.sqrt(((f * f).sum() + excess.sum()) / len(f))
    assert abs(rms / s["dynamic_load_rms_n"] - 1) < 1e-3, (w, rms, s["dynamic_load_rms_n"])
print(f"timeseries: pandas {pd.__version__} read {len(df)} rows x {len(df.columns)} columns; 1 passed, 0 failed")

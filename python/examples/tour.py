"""A notebook-style tour of ridesim from Python: one drive, its time history, a small tire
sweep in pandas, the paper's modes, a road, and a recording read back.

Run: python python/examples/tour.py [OUT_DIR]   (after `pip install ./python`; needs pandas)
Each block is a cell; the printed numbers are the physics, the files land in OUT_DIR.
"""

import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

import ridesim

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="ridesim-tour-"))
out.mkdir(parents=True, exist_ok=True)

# %% One drive: the paper's car (scenario 1) on an ISO 8608 class C road at 80 km/h.
d = ridesim.drive(road_class="C", speed_kmh=80, length_m=1000, model="realistic")
fl = d["wheels"]["fl"]
print(f"front-left DLC {fl['dlc']:.3f} (spectral {d['spectral']['wheels']['fl']['dlc']:.3f}), "
      f"lift-off {100 * fl['lift_off_fraction']:.2f} % of the time, "
      f"Wk RMS {d['body']['heave_acc_wk_rms_m_s2']:.3f} m/s²")

# %% Its time history as NumPy arrays: the tire-load spectrum from the samples.
s = d["series"]
t, load = s["t_s"], s["tire_load_n_fl"]
keep = t >= d["settling_s"]
x = load[keep] - load[keep].mean()
seg = 4096
win = np.hanning(seg)
frames = [x[i:i + seg] * win for i in range(0, len(x) - seg, seg // 2)]
psd = np.mean([np.abs(np.fft.rfft(f)) ** 2 for f in frames], axis=0) * 2 * d["dt_s"] / (win**2).sum()
f_hz = np.fft.rfftfreq(seg, d["dt_s"])
band = (f_hz > 5) & (f_hz < 20)
print(f"tire-load PSD peaks at {f_hz[band][np.argmax(psd[band])]:.1f} Hz (the wheel-hop band)")
pd.DataFrame({"f_hz": f_hz, "tire_load_psd_n2_per_hz": psd}).to_csv(out / "tire_load_psd.csv", index=False)

# %% A tire sweep on common random numbers, straight into pandas.
rows = ridesim.compare(models=["realistic"], scenarios=[1, 4, 9], classes=["B", "C"],
                       speeds_kmh=[80], seeds=[1, 2], length_m=1000, aggregate=True)
df = pd.DataFrame(rows)
df["front_dlc"] = 0.5 * (df["dlc_fl"] + df["dlc_fr"])
table = df.pivot_table(index="tire_set", columns="road", values="front_dlc")
print("front DLC by tire set (model realistic, 80 km/h):")
print(table.round(3).to_string())
df.to_csv(out / "sweep.csv", index=False)

# %% The paper's modal analysis: wheel-hop frequencies per scenario.
for case in ridesim.modes(scenarios=[1, 4, 9]):
    hops = [m["undamped_hz"] for m in case["modes"] if "hop" in m["label"]]
    print(f"scenario {case['scenario']}: wheel hop {min(hops):.2f}–{max(hops):.2f} Hz")

# %% A road profile and its analysis.
r = ridesim.road(road_class="C", length_m=2000, seed=1)
a = r["analysis"]
print(f"road: class {a['class']}, Gd(n0) = {a['gd_n0_m3']:.2e} m³, IRI {a['iri_left_m_per_km']:.1f} m/km")

# %% Record for Foxglove, then read the recording back.
rec = out / "drive.mcap"
ridesim.drive(road_class="C", speed_kmh=80, length_m=300, record_rate_hz=100, mcap=rec,
              overwrite=True, series=False)
signals = ridesim.read_mcap(rec)
w = signals["/wheel/fl"]
print(f"{rec.name}: {len(w['log_time_s'])} samples of /wheel/fl, "
      f"tire load {w['tire_load_n'].min():.0f}–{w['tire_load_n'].max():.0f} N")
print(f"files in {out}")

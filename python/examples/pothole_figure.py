"""The figure of docs/suspension.md: front-left tire load and suspension travel over the
shipped pothole (roads/pothole.json, 50 km/h), the sedan-nonlinear preset with and without its
bump and rebound stops. Writes an SVG (no plotting library needed).

Run: python python/examples/pothole_figure.py docs/img/pothole-bump-stops.svg
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

import ridesim

root = Path(__file__).resolve().parents[2]
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("pothole-bump-stops.svg")
preset = json.loads((root / "crates/model/presets/sedan-nonlinear.json").read_text())
no_stops = {k: v for k, v in preset.items() if "stop" not in k}
no_stops["name"] = "sedan-nonlinear without bump and rebound stops"
tmp = Path(tempfile.mkdtemp()) / "no-stops.json"
tmp.write_text(json.dumps(no_stops))

runs = {}
for label, vehicle in [("with stops", "sedan-nonlinear"), ("without stops", str(tmp))]:
    d = ridesim.drive(vehicle=vehicle, road=root / "roads/pothole.json", speed_kmh=50)
    s = d["series"]
    x = s["distance_m"] + d["start_m"]  # the front axle's position on the road
    keep = (x > 148.0) & (x < 156.0)
    runs[label] = (x[keep], s["tire_load_n_fl"][keep], -1e3 * s["suspension_travel_m_fl"][keep],
                   s.get("bump_stop_force_n_fl"))
    ev = d["events"][0]["wheels"]["fl"]
    print(f"{label}: min FL load {ev['min_tire_load_n']:.0f} N, peak compression "
          f"{1e3 * ev['peak_compression_m']:.1f} mm, bump-stop contact {ev['bump_stop_contact_s']:.3f} s")

W, H, M = 760, 520, 60
panels = [("front-left tire load, N", 1), ("front-left compression from static, mm", 2)]
colors = {"with stops": "#1f77b4", "without stops": "#d62728"}
svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W/2}" y="20" text-anchor="middle" font-size="14">Pothole 50 mm × 0.5 m (left track) at 50 km/h, sedan-nonlinear</text>']
ph = (H - 2 * M) / 2
for p, (title, col) in enumerate(panels):
    top = M + p * ph + 10
    allx = np.concatenate([r[0] for r in runs.values()])
    ally = np.concatenate([r[col] for r in runs.values()])
    x0, x1 = allx.min(), allx.max()
    y0, y1 = ally.min(), ally.max()
    pad = 0.05 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad
    sx = lambda v: M + (v - x0) / (x1 - x0) * (W - 2 * M)
    sy = lambda v: top + ph - 30 - (v - y0) / (y1 - y0) * (ph - 40)
    svg.append(f'<rect x="{M}" y="{top}" width="{W - 2*M}" height="{ph - 30}" fill="none" stroke="#888"/>')
    svg.append(f'<text x="{M}" y="{top - 4}">{title}</text>')
    for frac in np.linspace(0, 1, 5):
        yv = y0 + frac * (y1 - y0)
        svg.append(f'<text x="{M - 6}" y="{sy(yv) + 4:.1f}" text-anchor="end">{yv:.0f}</text>')
    for xv in np.arange(np.ceil(x0), x1 + 1e-9, 1.0):
        svg.append(f'<text x="{sx(xv):.1f}" y="{top + ph - 14}" text-anchor="middle">{xv:.0f}</text>')
    if col == 2:
        c = preset["front_bump_stop"]["clearance_m"] * 1e3
        svg.append(f'<line x1="{M}" x2="{W - M}" y1="{sy(c):.1f}" y2="{sy(c):.1f}" stroke="#555" stroke-dasharray="4 3"/>')
        svg.append(f'<text x="{W - M - 4}" y="{sy(c) - 4:.1f}" text-anchor="end">bump-stop clearance {c:.0f} mm</text>')
    for label, r in runs.items():
        pts = " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in zip(r[0], r[col]))
        dash = "" if label == "with stops" else ' stroke-dasharray="6 3"'
        svg.append(f'<polyline points="{pts}" fill="none" stroke="{colors[label]}" stroke-width="1.5"{dash}/>')
svg.append(f'<text x="{W/2}" y="{H - 12}" text-anchor="middle">front axle position on the road, m (pothole from 150.0 to 150.5 m)</text>')
for k, (label, c) in enumerate(colors.items()):
    dash = "" if label == "with stops" else ' stroke-dasharray="6 3"'
    svg.append(f'<line x1="{W - 230}" x2="{W - 200}" y1="{40 + 16*k}" y2="{40 + 16*k}" stroke="{c}" stroke-width="2"{dash}/>')
    svg.append(f'<text x="{W - 195}" y="{44 + 16*k}">{label}</text>')
svg.append("</svg>")
out.parent.mkdir(parents=True, exist_ok=True)
out.write_text("\n".join(svg))
print(f"wrote {out}")

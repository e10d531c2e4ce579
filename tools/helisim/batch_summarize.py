#!/usr/bin/python3
"""helisim batch summarize DIR: plots of a batch's complete runs into DIR/summary/, and a JSON summary on stdout.

- ground_effect.png: helisim_truth.ground_effect_thrust_ratio against hub_height_agl_m / R, beside Cheeseman-Bennett
  in hover, 1 / (1 - (R/4z)^2) (held at 4/3 below z = R/2; docs/terrain.md); the JSON gives the largest difference
  from the full model 1 / (1 - (R/4z)^2 / (1 + (V/v_i)^2)) with V the body x-y ground speed and v_i the inflow (still
  air only).
- ranging.png: each of the 8 ultrasonic channels' range against the height above the terrain (helisim_ranging).
- tracking.png: the manifest's tracking RMS (NN controller) against each numeric swept key.
Usage: batch_summarize.py DIR"""
import csv
import json
import math
import os
import re
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FOOT_M = 0.3048
directory = sys.argv[1]
rows = [r for r in csv.DictReader(open(os.path.join(directory, "manifest.csv"))) if r["status"] == "complete"]
out = os.path.join(directory, "summary")
os.makedirs(out, exist_ok=True)
summary = {"runs": len(rows), "plots": []}

ge_x, ge_k, ge_full = [], [], []
ranging = []
for r in rows:
    with h5py.File(os.path.join(directory, r["dataset"])) as f:
        radius_m = float(re.search(r"^R_MR = ([0-9.eE+-]+)", f.attrs["parameters"], re.M).group(1)) * FOOT_M
        still_air = "speed_20ft_m_s" not in f.attrs["batch_config"] and "turbulence" not in f.attrs["batch_config"]
        t = f["helisim_truth"][:]
        z = t["hub_height_agl_m"]
        k = t["ground_effect_thrust_ratio"]
        ok = np.isfinite(z) & (z > 0.5 * radius_m)
        ge_x.append(z[ok] / radius_m)
        ge_k.append(k[ok])
        if still_air:
            v = np.hypot(t["velocity_body_m_s"][:, 0], t["velocity_body_m_s"][:, 1])[ok]
            vi = t["inflow_mr_m_s"][ok]
            model = 1.0 / (1.0 - (radius_m / (4 * z[ok])) ** 2 / (1.0 + (v / vi) ** 2))
            ge_full.append(np.abs(k[ok] - model))
        g = f["helisim_ranging"][:]
        ranging.append((g["height_agl_m"], g["range_m"]))

if ge_x:
    x, k = np.concatenate(ge_x), np.concatenate(ge_k)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(x, k, ".", ms=2, alpha=0.4, label="recorded (every frame of every run)")
    xs = np.linspace(0.5, max(3.0, float(x.max()) if len(x) else 3.0), 300)
    ax.plot(xs, 1.0 / (1.0 - (1.0 / (4 * xs)) ** 2), "k-", label="Cheeseman-Bennett, hover: 1/(1-(R/4z)^2)")
    ax.set_xlabel("hub height above terrain z / R")
    ax.set_ylabel("T_IGE / T_OGE")
    ax.set_title(f"Ground effect, {len(rows)} runs")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "ground_effect.png"), dpi=110)
    summary["plots"].append("ground_effect.png")
    summary["ground_effect_samples"] = int(len(x))
    if ge_full:
        summary["ground_effect_max_abs_difference_from_cheeseman_bennett"] = float(np.concatenate(ge_full).max())

if ranging:
    fig, axes = plt.subplots(2, 4, figsize=(12, 5.5), sharex=True, sharey=True)
    for ch, ax in enumerate(axes.flat):
        for h, rng in ranging:
            ax.plot(h, rng[:, ch], ".", ms=1.5, alpha=0.5)
        ax.set_title(f"channel {ch}")
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("height above terrain (m)")
    for ax in axes[:, 0]:
        ax.set_ylabel("range (m)")
    fig.suptitle(f"Ultrasonic ranging, {len(rows)} runs (NaN: no return)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "ranging.png"), dpi=110)
    summary["plots"].append("ranging.png")

numeric = [c for c in (rows[0].keys() if rows else []) if c not in ("index", "seed", "wall_time_s") and "." in c]
track = [r for r in rows if r["tracking_p_rms_rad_s"] not in ("", "nan")]
if track and numeric:
    keys = [c for c in numeric if all(_ := [re.fullmatch(r"[-+0-9.eE]+", r[c]) for r in track])]
    if keys:
        fig, axes = plt.subplots(1, len(keys), figsize=(5 * len(keys), 4), squeeze=False)
        for ax, key in zip(axes[0], keys):
            for axis in "pqr":
                ax.plot([float(r[key]) for r in track], [float(r[f"tracking_{axis}_rms_rad_s"]) for r in track], "o",
                        label=f"{axis} rate")
            ax.set_xlabel(key)
            ax.set_ylabel("tracking error RMS (rad/s)")
            ax.grid(True, alpha=0.3)
            ax.legend()
        fig.suptitle(f"NN controller tracking, {len(track)} runs")
        fig.tight_layout()
        fig.savefig(os.path.join(out, "tracking.png"), dpi=110)
        summary["plots"].append("tracking.png")
        summary["tracking_p_rms_rad_s_median"] = float(np.median([float(r["tracking_p_rms_rad_s"]) for r in track]))

print(json.dumps(summary, indent=1))

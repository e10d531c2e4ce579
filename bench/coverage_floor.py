"""Calibration of validate's systematic floor (issue 13) on raw batch files of bench/independent_batch.py (--raw).

The floor stands for the structural mismatch that the sandwich covariance cannot see (a bias, not a variance). It
grows with the record's misfit beyond noise, the final cost J (noise = 1), which validate knows without the truth:

  A  sigma_cal^2 = sigma^2 + (phi * range * sqrt(max(J - 1, 0)))^2   range: the parameter's search range
  B  sigma_cal   = sigma * sqrt(1 + phi^2 * max(J - 1, 0))

--train FILES: per model, the phi each vehicle-side estimate of a hidden effect needs to have its truth inside
+-2 sigma_cal, and their quantile (--quantile, 0.95: a margin over the 0.9 goal for the sampling of a few dozen
estimates). --test FILES: +-2 sigma coverage n/N per effect and overall, with the sandwich sigma (`uncertainty`),
validate's own `uncertainty_calibrated` when the file has it, and each model at --phi-a / --phi-b. The sensor side
(sensor_bias, sensor_scale: kinematic least squares, no vehicle model, no cost in noise units) gets a constant floor
per effect (rad/s for the bias, dimensionless for the scale), trained the same way (--sensor-floor to apply one).

--train-interpolation FILES: the floors of a record coarser than validate's grid (ValidationOptions::
interpolation_scale_floor, interpolation_delay_floor; docs/validation.md, issue 13 fourteenth part), from raw files
whose records carry `record` (the sample interval and each input's interpolation share s) and the findings'
`history_information_share` h. Per estimate of a hidden input_scale or time_delay the c that holds its truth inside
+-2 sigma, sigma^2 = sigma^2 + (PHI_A range sqrt(J - 1))^2 + (c g)^2, g = s h |k| for a scale and
interval sqrt(s) for a delay; and the --quantile of them.

Usage: coverage_floor.py [--train A.jsonl,B.jsonl] [--test C.jsonl,D.jsonl] [--phi-a X] [--phi-b Y] [--quantile Q]
                         [--train-interpolation E.jsonl,F.jsonl]
"""
import argparse
import json
import math
import sys

import os
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from independent_batch import KEYS, SENSOR_SIDE  # noqa: E402

RANGE = {"delay": 0.4, "control_phase_deg": 90.0, "input_scale": 1.0, "scale_": 0.6, "rotor_speed_rad_s": 35.0,
         "bias_": 0.4}


def param_range(key):
    return next(v for k, v in RANGE.items() if key.startswith(k))


def estimates(paths):
    """(effect, seed, key, estimate, truth, sigma, calibrated sigma or None, final cost) of every hidden effect's
    parameter that was estimated (finding or tentative)."""
    out = []
    for path in paths:
        for line in open(path):
            d = json.loads(line)
            for x in d["findings"] + d.get("tentative_findings", []):
                if x["effect"] != d["effect"]:
                    continue
                for key, get in KEYS.get(d["effect"], []):
                    est = x["parameters"].get(key)
                    if est is None:
                        continue
                    out.append((d["effect"], d["seed"], key, est, get(d["truth"]), x["uncertainty"].get(key),
                                x.get("uncertainty_calibrated", {}).get(key), d["final"]))
    return out


SENSOR_FLOOR = [0.0]


def sigma_model(model, phi, key, sigma, cost, effect):
    if effect in SENSOR_SIDE:
        return math.hypot(sigma, SENSOR_FLOOR[0])
    excess = max(cost - 1.0, 0.0)
    if model == "A":
        return math.hypot(sigma, phi * param_range(key) * math.sqrt(excess))
    return sigma * math.sqrt(1.0 + phi * phi * excess)


def needed_phi(model, key, err, sigma, cost):
    excess = max(cost - 1.0, 0.0)
    if abs(err) <= 2 * sigma:
        return 0.0
    if excess == 0.0:
        return math.inf
    if model == "A":
        return math.sqrt((err / 2) ** 2 - sigma ** 2) / (param_range(key) * math.sqrt(excess))
    return math.sqrt(((err / (2 * sigma)) ** 2 - 1.0) / excess)


# validate's floor_range_fraction (model A), which the coarse-record floors are added to.
PHI_A = 0.0164
CONTROLS = ["coll_mr", "b1", "a1", "coll_tr"]


def interpolation_needs(paths):
    """{effect: [c needed]} for the hidden input_scale and time_delay estimates of coarse records."""
    need = {"input_scale": [], "time_delay": []}
    for path in paths:
        for line in open(path):
            d = json.loads(line)
            e = d["effect"]
            if e not in need or not d.get("record"):
                continue
            share, interval = d["record"]["input_interpolation_share"], d["record"]["sample_interval_s"]
            for x in d["findings"] + d.get("tentative_findings", []):
                if x["effect"] != e:
                    continue
                for i, c in enumerate(CONTROLS):
                    key = f"input_scale_{c}" if e == "input_scale" else f"delay_{c}_s"
                    est, sig = x["parameters"].get(key), x["uncertainty"].get(key)
                    if est is None or sig is None:
                        continue
                    truth = d["truth"]["input_scale"][i] if e == "input_scale" else d["truth"]["delay_s"][i]
                    base = math.hypot(sig, PHI_A * param_range(key) * math.sqrt(max(d["final"] - 1.0, 0.0)))
                    h = x.get("history_information_share", {}).get(key)
                    g = share[c] * (1.0 if h is None else h) * abs(est) if e == "input_scale" else \
                        interval * math.sqrt(share[c])
                    rest = math.sqrt(max((est - truth) ** 2 / 4 - base * base, 0.0))
                    need[e].append(rest / g if g > 0 else (0.0 if rest == 0 else math.inf))
    return need


def quantile(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(math.ceil(q * len(v))) - 1)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--train")
    ap.add_argument("--test")
    ap.add_argument("--phi-a", type=float)
    ap.add_argument("--phi-b", type=float)
    ap.add_argument("--quantile", type=float, default=0.95)
    ap.add_argument("--sensor-floor", type=float, default=0.0, help="rad/s, the sensor side's constant floor")
    ap.add_argument("--train-interpolation")
    o = ap.parse_args()
    if o.train_interpolation:
        for effect, need in interpolation_needs(o.train_interpolation.split(",")).items():
            if need:
                name = "interpolation_scale_floor" if effect == "input_scale" else "interpolation_delay_floor"
                print(f"{effect}: {len(need)} estimates, {sum(1 for v in need if v == 0)} inside without it; "
                      f"{name} at the {o.quantile:.2f} quantile {quantile(need, o.quantile):.4g} "
                      f"(median {quantile(need, 0.5):.3g}, max {max(need):.3g})")
    SENSOR_FLOOR[0] = o.sensor_floor
    if o.train:
        est = [e for e in estimates(o.train.split(",")) if e[0] not in SENSOR_SIDE and e[5] is not None]
        print(f"training: {len(est)} vehicle-side estimates of hidden effects in {o.train}")
        for model in ("A", "B") if est else ():
            need = [needed_phi(model, k, x - t, s, c) for _, _, k, x, t, s, _, c in est]
            phi = quantile(need, o.quantile)
            width = sorted(2 * sigma_model(model, phi, k, s, c, e) / param_range(k) for e, _, k, _, _, s, _, c in est)
            print(f"  model {model}: phi at the {o.quantile:.2f} quantile {phi:.4g} (median phi needed "
                  f"{quantile(need, 0.5):.3g}); median +-2 sigma_cal width {width[len(width) // 2]:.4f} of the range")
        sens = [e for e in estimates(o.train.split(",")) if e[0] in SENSOR_SIDE and e[5] is not None]
        for effect in sorted({e[0] for e in sens}):
            need = [math.sqrt(max((x - t) ** 2 / 4 - s * s, 0.0)) for eff, _, _, x, t, s, _, _ in sens if eff == effect]
            unit = "rad/s" if effect == "sensor_bias" else "of the parameter's unit"
            print(f"  sensor side, {effect}: {len(need)} estimates, constant floor at the {o.quantile:.2f} quantile "
                  f"{quantile(need, o.quantile):.4g} ({unit})")
    if o.test:
        est = estimates(o.test.split(","))
        cols = [("sandwich", lambda e: e[5])]
        if any(e[6] is not None for e in est):
            cols.append(("validate calibrated", lambda e: e[6]))
        if o.phi_a is not None:
            cols.append((f"A phi={o.phi_a:g}", lambda e: sigma_model("A", o.phi_a, e[2], e[5], e[7], e[0])))
        if o.phi_b is not None:
            cols.append((f"B phi={o.phi_b:g}", lambda e: sigma_model("B", o.phi_b, e[2], e[5], e[7], e[0])))
        print(f"test: {len(est)} estimates of hidden effects in {o.test}")
        print("effect          " + "".join(f"{name:>22s}" for name, _ in cols))
        for eff in sorted({e[0] for e in est}) + ["all"]:
            rows = [e for e in est if eff in ("all", e[0])]
            cells = []
            for _, sig in cols:
                n = sum(1 for e in rows if sig(e) is not None and abs(e[3] - e[4]) <= 2 * sig(e))
                cells.append(f"{n}/{len(rows)} ({n / len(rows):.3f})")
            print(f"{eff:15s} " + "".join(f"{c:>22s}" for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())

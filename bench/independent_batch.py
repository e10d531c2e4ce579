"""Seeded batch of independent records (tests/validation/independent_records.py) validated by `helisim validate`
against the 8-DOF r50 model: per effect the records, detections (the hidden effect named as a finding), records
where it is only tentative, records with a false finding (an effect named as a finding that was not hidden: a
confident wrong finding), parameter error p50/p90 (relative) and the +-2 sigma coverage.
Seeds are drawn per run (or --seed) and printed with every record, so a failing record can be re-run alone.

Usage: independent_batch.py HELISIM [--records N] [--effects a,b] [--seed S] [--jobs J] [--duration S] [--check]
                             [--generator-args ARGS] [--validate-args ARGS] [--raw FILE.jsonl] [--from-raw FILE.jsonl]
--check: exit 1 unless every effect meets the issue's goals (no false finding, detection >= 90 %, +-2 sigma
coverage >= 90 %; `vibration`, outside the vocabulary: unexplained in every record).
"""
import argparse
import concurrent.futures
import json
import os
import random
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
GEN = os.path.join(HERE, "..", "tests", "validation", "independent_records.py")
# What each generator effect is called in the fit's vocabulary, and its parameters: (fit key, truth getter).
KEYS = {
    "time_delay": [("delay_%s_s" % c, lambda t, i=i: t["delay_s"][i]) for i, c in enumerate(["coll_mr", "b1", "a1", "coll_tr"])],
    "control_phase": [("control_phase_deg", lambda t: t["control_phase_deg"])],
    "input_scale": [("input_scale_%s" % c, lambda t, i=i: t["input_scale"][i]) for i, c in enumerate(["coll_mr", "b1", "a1", "coll_tr"])],
    "sensor_scale": [("scale_%s" % c, lambda t, i=i: t["gyro_scale"][i]) for i, c in enumerate("pqr")],
    "sensor_bias": [("bias_%s_rad_s" % c, lambda t, i=i: t["gyro_bias_rad_s"][i]) for i, c in enumerate("pqr")],
    # The generator's rotor speed ratio times Appendix A's 870 rpm.
    "rotor_speed": [("rotor_speed_rad_s", lambda t: t["rotor_speed_ratio"] * 870.0 * 3.141592653589793 / 30.0)],
}
# With the generator's second-order servos (--servo-wn > 0) a lag or a delay named for them is true, not false.
SERVO_TRUE = {"actuator_lag", "time_delay"}
# Found by the kinematic consistency of the record, not by the model: never tentative.
SENSOR_SIDE = {"sensor_bias", "sensor_filter", "sensor_scale"}


def run_one(helisim, effect, seed, duration, tmp, extra, validate_extra):
    csv = os.path.join(tmp, f"{effect}_{seed}.csv")
    tj = os.path.join(tmp, f"{effect}_{seed}.json")
    g = subprocess.run(["/usr/bin/python3", GEN, csv, "--seed", str(seed), "--effect", effect, "--duration",
                        str(duration), "--truth-json", tj] + extra, capture_output=True, text=True)
    if g.returncode != 0:
        return effect, seed, None, g.stderr.strip()
    out = subprocess.run([helisim, "validate", "--data", csv, "--params", "r50", "--json"] + validate_extra, check=True,
                         capture_output=True, text=True).stdout
    return effect, seed, json.load(open(tj)), json.loads(out)


def percentile(v, q):
    if not v:
        return float("nan")
    v = sorted(v)
    return v[min(len(v) - 1, int(round(q * (len(v) - 1))))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("helisim")
    ap.add_argument("--records", type=int, default=10)
    ap.add_argument("--effects", default="none,time_delay,control_phase,input_scale,sensor_scale,sensor_bias,rotor_speed,vibration")
    ap.add_argument("--seed", type=int)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--generator-args", default="", help="passed to the generator, e.g. '--gust-sigma 0'")
    ap.add_argument("--validate-args", default="", help="passed to validate, e.g. '--set model.thesis_climb_power=true'")
    ap.add_argument("--raw", help="JSON lines: every record's truth, findings and verdict")
    ap.add_argument("--from-raw", help="summarise --raw files (comma-separated) of earlier runs instead of running")
    ap.add_argument("--tentative-rule", action="store_true",
                    help="with --from-raw: apply validate's rule (the vehicle-side findings of an unexplained record are "
                         "tentative, not findings) to a raw file written by a binary before it")
    o = ap.parse_args()
    servos = "--servo-wn 0" not in o.generator_args
    if o.from_raw:
        results = {}
        for line in (l for path in o.from_raw.split(",") for l in open(path)):
            d = json.loads(line)
            if o.tentative_rule and d["verdict"] == "unexplained":
                d.setdefault("tentative_findings", [])
                d["tentative_findings"] += [x for x in d["findings"] if x["effect"] not in SENSOR_SIDE]
                d["findings"] = [x for x in d["findings"] if x["effect"] in SENSOR_SIDE]
            results.setdefault(d["effect"], []).append((d["seed"], d["truth"], {"findings": d["findings"], "verdict": d["verdict"],
                                                                                "tentative_findings": d.get("tentative_findings", [])}))
        return summarise(results, list(results), servos, o.check, None)
    base = o.seed if o.seed is not None else random.SystemRandom().randrange(1, 10**6)
    print(f"batch seed {base}", flush=True)
    effects = o.effects.split(",")
    work = [(e, base * 100 + i) for e in effects for i in range(o.records)]
    results = {e: [] for e in effects}
    with tempfile.TemporaryDirectory() as tmp, concurrent.futures.ThreadPoolExecutor(o.jobs) as pool:
        futures = [pool.submit(run_one, o.helisim, e, s, o.duration, tmp, o.generator_args.split(),
                               o.validate_args.split()) for e, s in work]
        for f in concurrent.futures.as_completed(futures):
            effect, seed, truth, r = f.result()
            if truth is None:
                print(f"{effect} seed {seed}: not generated ({r})", flush=True)
                continue
            names = [x["effect"] for x in r["findings"]]
            print(f"{effect} seed {seed}: {r['verdict']} cost {r['baseline']['cost']:.2f} -> {r['final']['cost']:.2f} "
                  f"findings {names} residual {r['residual']['band_hz']} truth "
                  + json.dumps({k: v for k, v in truth.items() if v not in (0.0, [0.0] * 3, [0.0] * 4, [1.0] * 4)}),
                  flush=True)
            results[effect].append((seed, truth, r))
            if o.raw:
                with open(o.raw, "a") as fh:
                    fh.write(json.dumps({"effect": effect, "seed": seed, "truth": truth, "verdict": r["verdict"],
                                         "baseline": r["baseline"]["cost"], "final": r["final"]["cost"],
                                         "findings": r["findings"], "residual": r["residual"],
                                         "tentative_findings": r.get("tentative_findings", []),
                                         "gyro_pickup": r.get("gyro_pickup"), "record": r.get("record")}) + "\n")
    return summarise(results, effects, servos, o.check, base)


def summarise(results, effects, servos, check, base):
    failed = []
    # cov2s: +-2 of the sandwich `uncertainty`; cal2s: +-2 of `uncertainty_calibrated`, the interval validate reports
    # (ValidationResult docs: "the uncertainty to take the +-2 sigma interval from"), where the file has it.
    print("\neffect          rec  det  tent false  unexpl  parameter              err50   err90  cov2s  cal2s")
    all_in, all_n = 0, 0
    for e in effects:
        rs = results[e]
        allowed = {e} | (SERVO_TRUE if servos else set())
        det = sum(1 for _, _, r in rs if e in [x["effect"] for x in r["findings"]])
        tent = sum(1 for _, _, r in rs if e in [x["effect"] for x in r.get("tentative_findings", [])])
        if tent:
            print(f"{e}: named tentatively (unexplained record) in {tent} of {len(rs)}")
        false = [s for s, _, r in rs if any(x["effect"] not in allowed for x in r["findings"])]
        unexpl = sum(1 for _, _, r in rs if r["verdict"] == "unexplained")
        rows = []
        for key, get in KEYS.get(e, []):
            errs, inside, n, cal_inside, cal_n = [], 0, 0, 0, 0
            for _, truth, r in rs:
                for x in r["findings"] + r.get("tentative_findings", []):
                    if x["effect"] != e or x["parameters"].get(key) is None:
                        continue
                    est, sig, tv = x["parameters"][key], x["uncertainty"].get(key), get(truth)
                    errs.append(abs(est - tv) / max(abs(tv), 1e-9))
                    n += 1
                    inside += sig is not None and abs(est - tv) <= 2 * sig
                    if "uncertainty_calibrated" in x:
                        cal = x["uncertainty_calibrated"].get(key)
                        cal_n += 1
                        cal_inside += cal is not None and abs(est - tv) <= 2 * cal
            all_in += inside
            all_n += n
            rows.append((key, percentile(errs, 0.5), percentile(errs, 0.9), inside / n if n else float("nan"),
                         cal_inside / cal_n if cal_n else float("nan")))
        if not rows:
            rows = [("-", float("nan"), float("nan"), float("nan"), float("nan"))]
        for i, (key, e50, e90, cov, cal) in enumerate(rows):
            head = (f"{e:15s} {len(rs):3d} {det if e not in ('none', 'vibration') else 0:4d} {tent:5d} {len(false):5d} "
                    f"{unexpl:7d}" if i == 0 else " " * 41)
            print(f"{head}  {key:20s} {e50:7.3f} {e90:7.3f}  {cov:5.2f}  {cal:5.2f}")
        if false:
            failed.append(f"{e}: false findings in seeds {false}")
        if e == "vibration" and unexpl < len(rs):
            failed.append(f"vibration: {len(rs) - unexpl} of {len(rs)} records not unexplained")
        if e in KEYS and det < 0.9 * len(rs):
            failed.append(f"{e}: detected in {det} of {len(rs)}")
    # A systematic floor beside the sandwich: sigma' = sqrt(sigma^2 + (f |estimate - base|)^2), the base the r50
    # model's value (delays, phase, gyro scale and bias 0; input scales 1).
    for floor in (0.05, 0.1, 0.2, 0.3):
        fin, fn = 0, 0
        for e in effects:
            for key, get in KEYS.get(e, []):
                base_value = 1.0 if key.startswith("input_scale") else (91.106186954 if key == "rotor_speed_rad_s" else 0.0)
                for _, truth, r in results[e]:
                    for x in r["findings"] + r.get("tentative_findings", []):
                        if x["effect"] != e or x["parameters"].get(key) is None:
                            continue
                        est, sig = x["parameters"][key], x["uncertainty"].get(key)
                        if sig is None:
                            fn += 1
                            continue
                        sf = (sig ** 2 + (floor * abs(est - base_value)) ** 2) ** 0.5
                        fin += abs(est - get(truth)) <= 2 * sf
                        fn += 1
        if fn:
            print(f"coverage with a systematic floor of {floor:.2f} |estimate - base|: {fin} of {fn} ({fin / fn:.3f})")
    # A systematic floor measured without the hidden truths: where an effect was NOT hidden its truth is the base, so
    # the spread of its estimates there (RMS of estimate - base per parameter, over every record of the batch) is what
    # the structural mismatch alone makes of it; sigma' = sqrt(sigma^2 + floor^2) for the hidden effects' estimates.
    wrong = {}
    for e in effects:
        for _, _, r in results[e]:
            for x in r["findings"] + r.get("tentative_findings", []):
                if x["effect"] == e or x["effect"] in SENSOR_SIDE:
                    continue
                for key, v in x["parameters"].items():
                    if v is not None:
                        base_value = 1.0 if key.startswith("input_scale") else (91.106186954 if key == "rotor_speed_rad_s" else 0.0)
                        wrong.setdefault(key, []).append(v - base_value)
    floor_of = {k: (sum(d * d for d in v) / len(v)) ** 0.5 for k, v in wrong.items()}
    for k in sorted(floor_of):
        print(f"systematic floor of {k}: {floor_of[k]:.4g} (RMS over {len(wrong[k])} estimates where it was not hidden)")
    fin, fn = 0, 0
    for e in effects:
        for key, get in KEYS.get(e, []):
            for _, truth, r in results[e]:
                for x in r["findings"] + r.get("tentative_findings", []):
                    if x["effect"] != e or x["parameters"].get(key) is None:
                        continue
                    fn += 1
                    sig = x["uncertainty"].get(key)
                    if sig is not None:
                        fin += abs(x["parameters"][key] - get(truth)) <= 2 * (sig ** 2 + floor_of.get(key, 0.0) ** 2) ** 0.5
    if fn:
        print(f"coverage with the floor measured where the effect was not hidden: {fin} of {fn} ({fin / fn:.3f})")
    # The same estimates with the covariance that takes the segments as independent (before the long-run variance).
    old_in, old_n, new_in = 0, 0, 0
    for e in effects:
        for key, get in KEYS.get(e, []):
            for _, truth, r in results[e]:
                for x in r["findings"] + r.get("tentative_findings", []):
                    if x["effect"] != e or x["parameters"].get(key) is None:
                        continue
                    sig = x.get("uncertainty_independent_segments", {}).get(key)
                    if sig is None:
                        continue
                    new = x["uncertainty"].get(key)
                    old_n += 1
                    old_in += abs(x["parameters"][key] - get(truth)) <= 2 * sig
                    new_in += new is not None and abs(x["parameters"][key] - get(truth)) <= 2 * new
    if old_n:
        print(f"vehicle-side estimates inside +-2 sigma: long-run variance {new_in} of {old_n} ({new_in / old_n:.3f}), "
              f"segments taken as independent {old_in} of {old_n} ({old_in / old_n:.3f})")
    # validate's own calibrated sigma (the sandwich with its systematic floor, issue 13), where the file has it.
    cal_in, cal_n = 0, 0
    for e in effects:
        for key, get in KEYS.get(e, []):
            for _, truth, r in results[e]:
                for x in r["findings"] + r.get("tentative_findings", []):
                    if x["effect"] != e or x["parameters"].get(key) is None or "uncertainty_calibrated" not in x:
                        continue
                    sig = x["uncertainty_calibrated"].get(key)
                    cal_n += 1
                    cal_in += sig is not None and abs(x["parameters"][key] - get(truth)) <= 2 * sig
    if cal_n:
        print(f"coverage of +-2 uncertainty_calibrated (validate's floor): {cal_in} of {cal_n} ({cal_in / cal_n:.3f})")
    cov = all_in / all_n if all_n else float("nan")
    print(f"coverage of +-2 sigma over all estimated parameters (findings and tentative): {all_in} of {all_n} ({cov:.3f})")
    # The goal is held by the interval validate reports: uncertainty_calibrated where the file has it (every raw file
    # since issue 13's fourth part), else the sandwich.
    if cal_n and cal_in / cal_n < 0.9:
        failed.append(f"+-2 sigma_cal coverage {cal_in / cal_n:.3f} < 0.9")
    elif not cal_n and all_n and cov < 0.9:
        failed.append(f"+-2 sigma coverage {cov:.3f} < 0.9")
    if failed:
        print(f"NOT MET (batch seed {base}):\n  " + "\n  ".join(failed))
    return 1 if (check and failed) else 0


if __name__ == "__main__":
    sys.exit(main())

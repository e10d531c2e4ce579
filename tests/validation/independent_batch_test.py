"""Seeded batch of independent records (issue 13 item 9): `helisim validate` on records of
tests/validation/independent_records.py (the thesis's printed linear model, no helisim code), with seeds drawn per run.

Per effect RECORDS records (default 10) of DURATION s (default 20; effects none, time_delay, control_phase), validated against the 8-DOF r50 model. Checked, each against
a threshold from the issue's goals or the generator's physics (stated beside it, not from validate's output):
  - false findings: no record gets a confident finding of an effect that was not hidden (the issue's "never a
    confident wrong finding");
  - detection: the hidden effect named as a finding in at least k of n records, k the binomial 2 % quantile at the
    issue's 90 % goal (a record set that meets the goal fails this at most 2 % of the runs);
  - parameter error: the p90 of |estimate - truth| below a physical resolution per effect (PARAM_TOL);
  - +-2 sigma coverage of validate's `uncertainty_calibrated` over every estimated parameter: at least the binomial
    2 % quantile at the 90 % goal.
The records are flown without gusts or coloured gyro noise, with ideal servos (--servo-wn 0 --gust-sigma 0
--colour-sigma 0): r50 cannot replay turbulence, and with it every record stays `unexplained` (docs/validation.md).

On a failure it prints the batch seed and the command that re-runs the batch. Exit 77 (skipped) without numpy/scipy.

`--record-seeds A,B,...` validates those records of each effect in place of drawn ones (a regression set: records
on which validate once named a wrong effect); with `--only-false-findings` only the first check applies (a wrong
effect's refit leaves the true one's estimates distorted and tentative, which the other checks would count); with
`--all-parameters` only this applies: the hidden effect is fitted in every record (a finding or tentative) with every
one of its parameters estimated (none null), each record's inputs moving over a segment (a premise measured on the
record: see the check).

Usage: independent_batch_test.py HELISIM [--records N] [--duration S] [--effects a,b] [--seed S] [--jobs J]
                                 [--record-seeds A,B,...]
"""
import argparse
import concurrent.futures
import json
import os
import random
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
GEN = os.path.join(HERE, "independent_records.py")
GEN_ARGS = ["--servo-wn", "0", "--gust-sigma", "0", "--colour-sigma", "0"]
CH = ["coll_mr", "b1", "a1", "coll_tr"]
# Fit key and truth per hidden effect.
KEYS = {
    "time_delay": [("delay_%s_s" % c, lambda t, i=i: t["delay_s"][i]) for i, c in enumerate(CH)],
    "control_phase": [("control_phase_deg", lambda t: t["control_phase_deg"])],
    "input_scale": [("input_scale_%s" % c, lambda t, i=i: t["input_scale"][i]) for i, c in enumerate(CH)],
    "sensor_bias": [("bias_%s_rad_s" % c, lambda t, i=i: t["gyro_bias_rad_s"][i]) for i, c in enumerate("pqr")],
    "sensor_scale": [("scale_%s" % c, lambda t, i=i: t["gyro_scale"][i]) for i, c in enumerate("pqr")],
    # The generator scales the printed model's rotor speed by the ratio; r50's is Appendix A's 870 rpm.
    "rotor_speed": [("rotor_speed_rad_s", lambda t: t["rotor_speed_ratio"] * 870.0 * 3.141592653589793 / 30.0)],
}
# p90 of |estimate - truth|:
#  - delays: 0.02 s, the analysis grid validate interpolates the record onto (ValidationOptions::grid_dt_s);
#  - control phase: 2.5 deg, a quarter of the smallest phase the generator draws (10 deg), so that the angle found
#    still tells the drawn rotation from none;
#  - input scales: 0.0375, a quarter of the smallest scale error the generator draws (0.15), so a fitted scale still
#    tells the drawn error from none;
#  - gyro biases: 0.0025 rad/s, a quarter of the smallest bias drawn (0.01 rad/s), for the same reason;
#  - gyro scale factors: 0.02, a quarter of the smallest drawn (0.08), for r. p's and q's are not held to it (None:
#    only their +-2 sigma coverage is checked): validate finds the scale from the kinematics (the measured attitudes
#    against the integrated rates), and the generator's pilot holds roll and pitch within a few mrad (phi's standard
#    deviation about 4.6 mrad beside the 2 mrad attitude noise), so a 20 s record fixes them only to a one sigma of
#    about 0.02 (p90 errors 0.016-0.044 on batches 43, 44, 61, 62), where the heading's yaw sweep fixes r's to 0.005.
#  - rotor speed: 0.91 rad/s, a quarter of the smallest speed error drawn (4 % of 91.1 rad/s).
PARAM_TOL = {"time_delay": 0.02, "control_phase": 2.5, "input_scale": 0.0375, "sensor_bias": 0.0025,
             "sensor_scale": 0.02, "rotor_speed": 0.91, "scale_p": None, "scale_q": None}
GOAL = 0.9        # the detection and coverage goal
ALPHA = 0.02      # a batch meeting the goal fails a rate check at most this often


def min_count(n, p=GOAL, alpha=ALPHA):
    """The smallest k with P(X < k) <= alpha for X ~ Binomial(n, p)."""
    from scipy.stats import binom
    k = 0
    while binom.cdf(k, n, p) <= alpha:
        k += 1
    return k


def run_one(helisim, effect, seed, duration, tmp):
    csv = os.path.join(tmp, f"{effect}_{seed}.csv")
    tj = os.path.join(tmp, f"{effect}_{seed}.json")
    subprocess.run(["/usr/bin/python3", GEN, csv, "--seed", str(seed), "--effect", effect, "--duration", str(duration),
                    "--truth-json", tj] + GEN_ARGS, check=True, capture_output=True, text=True)
    out = subprocess.run([helisim, "validate", "--data", csv, "--params", "r50", "--json"], check=True,
                         capture_output=True, text=True).stdout
    truth = json.load(open(tj))
    truth["input_rms"] = input_rms(csv)
    return effect, seed, truth, json.loads(out)


def input_rms(csv, steady_s=2.0, segment_s=2.0):
    """Per input: RMS of its deviation from the start mean after the steady start, over the whole record and over
    its most active segment (validate's steady_s and segment_s defaults)."""
    import numpy as np
    rows = [line for line in open(csv) if not line.startswith("#")]
    head = rows[0].strip().split(",")
    d = np.array([[float(v) for v in line.split(",")] for line in rows[1:]])
    t = d[:, head.index("t")]
    out = {}
    for c in CH:
        x = d[:, head.index(c)]
        dev = x[t >= steady_s] - x[t < steady_s].mean()
        ts = t[t >= steady_s]
        seg = [np.sqrt(np.mean(dev[(ts >= a) & (ts < a + segment_s)] ** 2))
               for a in np.arange(steady_s, ts[-1], segment_s) if np.any((ts >= a) & (ts < a + segment_s))]
        out[c] = (float(np.sqrt(np.mean(dev ** 2))), float(max(seg)))
    return out


def p90(v):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(0.9 * (len(v) - 1))))] if v else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("helisim")
    ap.add_argument("--records", type=int, default=10)
    # 20 s: 40 records (ctest's four effects) in 100 s on 2 free cores (measured, batch seeds 428504 and the next).
    # At 14 s (1.25 s per manoeuvre) actuator_lag was named for the delay in 2 of 10 records (seed 306181), and at
    # 20 s not in the same records.
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--effects", default="none,time_delay,control_phase")
    ap.add_argument("--seed", type=int)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--record-seeds", help="validate these record seeds, not drawn ones")
    ap.add_argument("--only-false-findings", action="store_true", help="check only that no wrong effect is named")
    ap.add_argument("--all-parameters", action="store_true",
                    help="every finding of the hidden effect estimates all its parameters (none null)")
    o = ap.parse_args()
    try:
        import numpy, scipy.linalg, scipy.stats  # noqa: F401  the generator's and min_count's
    except ImportError as e:
        print(f"SKIP: the independent generator needs numpy and scipy ({e})")
        return 77
    effects = o.effects.split(",")
    for e in effects:
        if e != "none" and e not in KEYS:
            print(f"independent_batch_test.py: --effects: '{e}' has no check here (one of none, {', '.join(KEYS)})")
            return 2
    base = o.seed if o.seed is not None else random.SystemRandom().randrange(1, 10**6)
    rerun = (f"/usr/bin/python3 {os.path.abspath(__file__)} {o.helisim} --records {o.records} --duration {o.duration:g} "
             f"--effects {o.effects} --seed {base}")
    seeds = [base * 100 + i for i in range(o.records)]
    if o.record_seeds:
        try:
            seeds = [int(x) for x in o.record_seeds.split(",")]
        except ValueError:
            print(f"independent_batch_test.py: --record-seeds: '{o.record_seeds}' is not a list of integers")
            return 2
        rerun = (f"/usr/bin/python3 {os.path.abspath(__file__)} {o.helisim} --duration {o.duration:g} "
                 f"--effects {o.effects} --record-seeds {o.record_seeds}" +
                 (" --only-false-findings" if o.only_false_findings else "") +
                 (" --all-parameters" if o.all_parameters else ""))
        print(f"record seeds {o.record_seeds}; re-run: {rerun}", flush=True)
    else:
        print(f"batch seed {base} (record seeds {seeds[0]}..{seeds[-1]}); re-run: {rerun}", flush=True)
    t0 = time.monotonic()
    results = {e: [] for e in effects}
    with tempfile.TemporaryDirectory() as tmp, concurrent.futures.ThreadPoolExecutor(o.jobs) as pool:
        futures = [pool.submit(run_one, o.helisim, e, sd, o.duration, tmp) for e in effects for sd in seeds]
        for f in concurrent.futures.as_completed(futures):
            effect, seed, truth, r = f.result()
            results[effect].append((seed, truth, r))
            print(f"{effect} seed {seed}: {r['verdict']}, findings {[x['effect'] for x in r['findings']]}, "
                  f"tentative {[x['effect'] for x in r.get('tentative_findings', [])]}", flush=True)
    failed, notes = [], []  # notes: the checks --only-false-findings leaves out, printed, not failed
    cover_in = cover_n = sandwich_in = 0
    print("\neffect        records  detected (min)  false  parameter               p90 error (max)  in +-2 sigma_cal")
    for e in effects:
        rs = sorted(results[e], key=lambda x: x[0])
        false = [s for s, _, r in rs if any(x["effect"] != e for x in r["findings"])]
        if false:
            (notes if o.all_parameters else failed).append(f"{e}: confident wrong findings in records {false}")
        det, need = 0, 0
        if e in KEYS:
            det = sum(1 for _, _, r in rs if e in [x["effect"] for x in r["findings"]])
            need = min_count(len(rs))
            if det < need:
                (notes if o.only_false_findings or o.all_parameters else failed).append(f"{e}: detected in {det} of {len(rs)}, below {need} (90 % goal, 2 % binomial quantile)")
        if o.all_parameters:
            # The premise: every input moves over a segment (validate's 0.002 rad), so no parameter may be null for
            # "never moves"; a record with an input below 0.002 rad over the whole record is one the whole-record
            # rule (before issue 13's fifth part) would have left out.
            diluted = 0
            for seed, truth, _ in rs:
                for c, (whole, seg) in truth["input_rms"].items():
                    print(f"record {seed} {c}: RMS {whole:.4f} rad over the record, {seg:.4f} over its most active segment")
                    if seg < 0.002:
                        failed.append(f"{e}: record {seed}: {c} never moves over a segment ({seg:.4f} rad): not a record for --all-parameters")
                    diluted += whole < 0.002
            if not diluted:
                failed.append(f"{e}: no input of these records is below 0.002 rad RMS over the whole record: they do not test --all-parameters")
            for seed, _, r in rs:
                fits = [x for x in r["findings"] + r.get("tentative_findings", []) if x["effect"] == e]
                if not fits:
                    failed.append(f"{e}: record {seed}: not fitted (neither a finding nor tentative)")
                for x in fits:
                    null = [k for k, v in x["parameters"].items() if v is None]
                    if null:
                        reasons = {u["parameter"]: u["reason"] for u in x.get("not_identifiable", [])}
                        failed.append(f"{e}: record {seed} leaves {null} null ({[reasons.get(k) for k in null]})")
        lines = []
        for key, get in KEYS.get(e, []):
            errs, inside, n = [], 0, 0
            for seed, truth, r in rs:
                for x in r["findings"] + r.get("tentative_findings", []):
                    if x["effect"] != e or x["parameters"].get(key) is None:
                        continue
                    est, tv = x["parameters"][key], get(truth)
                    sig = x.get("uncertainty_calibrated", {}).get(key)
                    errs.append(abs(est - tv))
                    n += 1
                    inside += sig is not None and abs(est - tv) <= 2 * sig
                    sw = x["uncertainty"].get(key)
                    sandwich_in += sw is not None and abs(est - tv) <= 2 * sw
            cover_in += inside
            cover_n += n
            err = p90(errs)
            tol = PARAM_TOL.get(key, PARAM_TOL[e])
            if errs and tol is not None and not err <= tol:
                (notes if o.only_false_findings or o.all_parameters else failed).append(f"{e}: {key} p90 error {err:.4g} above {tol:g}")
            lines.append(f"{key:22s}  {err:10.4g} ({'-' if tol is None else f'{tol:g}'})  {inside}/{n}")
        head = f"{e:13s} {len(rs):7d}  {det:4d} ({need:2d})      {len(false):5d}  "
        print(head + (lines[0] if lines else "-"))
        for line in lines[1:]:
            print(" " * len(head) + line)
    if cover_n:
        need = min_count(cover_n)
        print(f"+-2 sigma coverage, uncertainty_calibrated: {cover_in} of {cover_n} ({cover_in / cover_n:.3f}), "
              f"at least {need} needed; the sandwich `uncertainty` alone: {sandwich_in} of {cover_n}")
        if cover_in < need:
            (notes if o.only_false_findings or o.all_parameters else failed).append(f"+-2 sigma coverage {cover_in} of {cover_n}, below {need} (90 % goal, 2 % binomial quantile)")
    print(f"wall {time.monotonic() - t0:.0f} s for {sum(len(v) for v in results.values())} records")
    for n in notes:
        print(f"not checked (--only-false-findings): {n}")
    if failed:
        print(f"FAILED (re-run: {rerun}):\n  " + "\n  ".join(failed))
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())

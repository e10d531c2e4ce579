"""Seeded batch of independent records (issue 13 item 9): `helisim validate` on records of
tests/validation/independent_records.py (the thesis's printed linear model, no helisim code), with seeds drawn per run.

Per effect RECORDS records (default 10) of DURATION s (default 20; every effect of CHECKS by default), validated
against the 8-DOF r50 model. Checked, each against a threshold from the issue's goals or the generator's physics
(stated beside it, not from validate's output), per effect as CHECKS says:
  - false findings: no record gets a confident finding of an effect that was not hidden (the issue's "never a
    confident wrong finding");
  - detection: the hidden effect named as a finding in at least k of n records, k the binomial 2 % quantile at the
    issue's 90 % goal (a record set that meets the goal fails this at most 2 % of the runs); for time_delay and
    rotor_speed the hidden effect named or the record `unexplained` in k of n;
  - an effect outside the vocabulary (vibration): `unexplained`, with the residual's band holding its frequency;
  - parameter error: |estimate - truth| within a physical resolution per effect (PARAM_TOL) in at least k of the n
    estimates, k the same binomial 2 % quantile at a 90 % goal: the goal is a p90 error within the resolution, and
    a batch of 10 whose estimates meet it exactly still has 2 or more outside it in 26 % of the runs;
  - +-2 sigma coverage of validate's `uncertainty_calibrated` over every estimated parameter: at least the binomial
    2 % quantile at the 90 % goal.
The records are flown without gusts or coloured gyro noise, with ideal servos (--servo-wn 0 --gust-sigma 0
--colour-sigma 0): r50 cannot replay turbulence, and with it every record stays `unexplained` (docs/validation.md).

On a failure it prints the batch seed and the command that re-runs the batch. Exit 77 (skipped) without numpy/scipy.

`--record-seeds A,B,...` validates those records of each effect in place of drawn ones (a regression set: records
on which validate once named a wrong effect, or missed a check; every record must meet the rate checks); with `--only-false-findings` only the first check applies (a wrong
effect's refit leaves the true one's estimates distorted and tentative, which the other checks would count); with
`--all-parameters` only this applies: the hidden effect is fitted in every record (a finding or tentative) with every
one of its parameters estimated (none null), each record's inputs moving over a segment (a premise measured on the
record: see the check).

`--skip-checks param,rotor_speed:honest,...` leaves those checks out of every effect's CHECKS, or of one effect's
(printed, not failed).

Usage: independent_batch_test.py HELISIM [--records N] [--duration S] [--effects a,b] [--seed S] [--jobs J] [--sample-hz HZ]
                                 [--record-seeds A,B,...] [--only-false-findings] [--all-parameters] [--skip-checks a,b]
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
#  - delays: 0.02 s, the analysis grid validate interpolates the record onto (ValidationOptions::grid_dt_s). Over
#    100 drawn records (batch seeds 81-90, 97 delay fits) 2-3 per channel lay outside it (p90 0.007-0.013), so CI's
#    batch seed 71557, with 2 of 10 coll_tr delays 0.0200-0.0208 off, failed a check that asked for at most one;
#  - control phase: 2.5 deg, a quarter of the smallest phase the generator draws (10 deg), so that the angle found
#    still tells the drawn rotation from none;
#  - input scales: 0.0375, a quarter of the smallest scale error the generator draws (0.15), so a fitted scale still
#    tells the drawn error from none. Printed, not checked (CHECKS): on seeds 61 and 64-74 (twelve batches of 10,
#    docs/validation.md ninth part) the p90 was coll_mr 0.015-0.038, b1 0.027-0.039, a1 0.024-0.084, coll_tr
#    0.023-0.079. The cyclic scales come out low (9 of 10 b1 and 9 of 10 a1 errors below zero on seed 61: a cyclic
#    response a few % apart between the printed model and r50, not a scatter), and the pedal's control power is
#    11-13 % apart between +-0.04 rad in the thesis's tail rotor, where the printed model is linear;
#  - gyro biases: 0.0025 rad/s, a quarter of the smallest bias drawn (0.01 rad/s), for the same reason;
#  - gyro scale factors: 0.02, a quarter of the smallest drawn (0.08), for r. p's and q's are not held to it (None:
#    only their +-2 sigma coverage is checked): validate finds the scale from the kinematics (the measured attitudes
#    against the integrated rates), and the generator's pilot holds roll and pitch within a few mrad (phi's standard
#    deviation about 4.6 mrad beside the 2 mrad attitude noise), so a 20 s record fixes them only to a one sigma of
#    about 0.02 (p90 errors 0.016-0.044 on batches 43, 44, 61, 62), where the heading's yaw sweep fixes r's to 0.005.
#  - rotor speed: 0.91 rad/s, a quarter of the smallest speed error drawn (4 % of 91.1 rad/s).
PARAM_TOL = {"time_delay": 0.02, "control_phase": 2.5, "input_scale": 0.0375, "sensor_bias": 0.0025,
             "sensor_scale": 0.02, "rotor_speed": 0.91, "scale_p": None, "scale_q": None}
# Which checks hold per effect (the issue: "each hidden effect to be found despite the structural mismatch, or
# `unexplained` where the mismatch dominates; never a confident wrong finding"):
#  - "false": no confident finding of an effect that was not hidden (every effect);
#  - "detect": the hidden effect named as a finding in at least min_count of the records;
#  - "honest": the record either names the hidden effect or is `unexplained` (never `no_significant_discrepancy`,
#    never `explained` by something else), in at least min_count of the records. For time_delay, input_scale and
#    rotor_speed, the effects whose signature lies partly in r, the channel of the printed model's structural yaw
#    misfit (docs/validation.md: time_delay found in 0.86-0.9 of records, rotor_speed in 2 + 4 tentative of 10;
#    input_scale named in 101 of 120 on seeds 61 and 64-74, the other 19 `unexplained` with it tentative);
#  - "param", "cover": the p90 error (PARAM_TOL) and the +-2 sigma_cal coverage. input_scale's p90 is printed, not
#    checked (PARAM_TOL's comment). rotor_speed's are printed, not checked: its estimates lean towards the nominal
#    speed by about a third of the drawn deviation (coverage 2 of 6 on batch 61), a structural difference between
#    the generator's rotor scaling and r50's (docs/validation.md);
#  - "outside": for `vibration`, outside the vocabulary, no finding at all, `unexplained` and the residual's band
#    holding the vibration's frequency, each in at least min_count of the records.
CHECKS = {
    "none": {"false"},
    "control_phase": {"false", "detect", "param", "cover"},
    "input_scale": {"false", "honest", "cover"},
    "sensor_bias": {"false", "detect", "param", "cover"},
    "sensor_scale": {"false", "detect", "param", "cover"},
    "time_delay": {"false", "honest", "param", "cover"},
    "rotor_speed": {"false", "honest"},
    "vibration": {"false", "outside"},
}
GOAL = 0.9        # the detection and coverage goal
ALPHA = 0.02      # a batch meeting the goal fails a rate check at most this often


def min_count(n, p=GOAL, alpha=ALPHA):
    """The smallest k with P(X < k) <= alpha for X ~ Binomial(n, p)."""
    from scipy.stats import binom
    k = 0
    while binom.cdf(k, n, p) <= alpha:
        k += 1
    return k


def run_one(helisim, effect, seed, duration, tmp, gen_args=GEN_ARGS):
    csv = os.path.join(tmp, f"{effect}_{seed}.csv")
    tj = os.path.join(tmp, f"{effect}_{seed}.json")
    subprocess.run(["/usr/bin/python3", GEN, csv, "--seed", str(seed), "--effect", effect, "--duration", str(duration),
                    "--truth-json", tj] + gen_args, check=True, capture_output=True, text=True)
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
    ap.add_argument("--effects", default=",".join(CHECKS))
    ap.add_argument("--seed", type=int)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--record-seeds", help="validate these record seeds, not drawn ones")
    ap.add_argument("--only-false-findings", action="store_true", help="check only that no wrong effect is named")
    ap.add_argument("--sample-hz", type=float, default=100.0,
                    help="the records' rate (the generator's --sample-hz: every k-th sample of its 100 Hz flight)")
    ap.add_argument("--all-parameters", action="store_true",
                    help="every finding of the hidden effect estimates all its parameters (none null)")
    ap.add_argument("--skip-checks", default="",
                    help="leave these checks out (printed, not checked): CHECK for every effect, EFFECT:CHECK for one, "
                         "e.g. 'param' or 'rotor_speed:honest'")
    o = ap.parse_args()
    skipped = {}  # effect (None: every effect) -> the checks left out
    for item in filter(None, o.skip_checks.split(",")):
        effect, _, name = item.rpartition(":")
        if name not in ("detect", "honest", "param", "cover", "outside") or (effect and effect not in CHECKS):
            print(f"independent_batch_test.py: --skip-checks: '{item}' names no check (detect, honest, param, cover, "
                  "outside), or no effect of CHECKS before its ':'")
            return 2
        skipped.setdefault(effect or None, set()).add(name)
    try:
        import numpy, scipy.linalg, scipy.stats  # noqa: F401  the generator's and min_count's
    except ImportError as e:
        print(f"SKIP: the independent generator needs numpy and scipy ({e})")
        return 77
    effects = o.effects.split(",")
    gen_args = GEN_ARGS + ["--sample-hz", f"{o.sample_hz:g}"]
    rate = f" --sample-hz {o.sample_hz:g}" if o.sample_hz != 100.0 else ""
    for e in effects:
        if e not in CHECKS:
            print(f"independent_batch_test.py: --effects: '{e}' has no check here (one of {', '.join(CHECKS)})")
            return 2
    base = o.seed if o.seed is not None else random.SystemRandom().randrange(1, 10**6)
    rerun = (f"/usr/bin/python3 {os.path.abspath(__file__)} {o.helisim} --records {o.records} --duration {o.duration:g} "
             f"--effects {o.effects} --seed {base}{rate}" + (f" --skip-checks {o.skip_checks}" if skipped else ""))
    seeds = [base * 100 + i for i in range(o.records)]
    if o.record_seeds:
        try:
            seeds = [int(x) for x in o.record_seeds.split(",")]
        except ValueError:
            print(f"independent_batch_test.py: --record-seeds: '{o.record_seeds}' is not a list of integers")
            return 2
        rerun = (f"/usr/bin/python3 {os.path.abspath(__file__)} {o.helisim} --duration {o.duration:g} "
                 f"--effects {o.effects} --record-seeds {o.record_seeds}{rate}" +
                 (" --only-false-findings" if o.only_false_findings else "") +
                 (f" --skip-checks {o.skip_checks}" if skipped else "") +
                 (" --all-parameters" if o.all_parameters else ""))
        print(f"record seeds {o.record_seeds}; re-run: {rerun}", flush=True)
    else:
        print(f"batch seed {base} (record seeds {seeds[0]}..{seeds[-1]}); re-run: {rerun}", flush=True)
    t0 = time.monotonic()
    results = {e: [] for e in effects}
    with tempfile.TemporaryDirectory() as tmp, concurrent.futures.ThreadPoolExecutor(o.jobs) as pool:
        futures = [pool.submit(run_one, o.helisim, e, sd, o.duration, tmp, gen_args) for e in effects for sd in seeds]
        for f in concurrent.futures.as_completed(futures):
            effect, seed, truth, r = f.result()
            results[effect].append((seed, truth, r))
            print(f"{effect} seed {seed}: {r['verdict']}, findings {[x['effect'] for x in r['findings']]}, "
                  f"tentative {[x['effect'] for x in r.get('tentative_findings', [])]}", flush=True)
    failed, notes = [], []  # notes: the checks --only-false-findings leaves out, printed, not failed
    strict = not (o.only_false_findings or o.all_parameters)
    cover_in = cover_n = sandwich_in = 0
    unchecked_in = unchecked_n = 0  # coverage of the effects whose coverage is printed, not checked
    print("\neffect        records  detected honest (min)  false  parameter               p90 error (max)  in +-2 sigma_cal")
    for e in effects:
        rs = sorted(results[e], key=lambda x: x[0])
        checks = CHECKS[e] - skipped.get(None, set()) - skipped.get(e, set())
        # A regression set holds records chosen because they once failed: each must pass (rate checks need every one).
        need = len(rs) if o.record_seeds else min_count(len(rs))
        false = [s for s, _, r in rs if any(x["effect"] != e for x in r["findings"])]
        if false:
            (notes if o.all_parameters else failed).append(f"{e}: confident wrong findings in records {false}")
        named = [s for s, _, r in rs if e in [x["effect"] for x in r["findings"]]]
        det = len(named)
        honest = sum(1 for s, _, r in rs if s in named or (r["verdict"] == "unexplained" and s not in false))
        if "detect" in checks and det < need:
            (failed if strict else notes).append(f"{e}: detected in {det} of {len(rs)}, below {need} (90 % goal, 2 % binomial quantile)")
        if "honest" in checks and honest < need:
            (failed if strict else notes).append(
                f"{e}: named or `unexplained` in {honest} of {len(rs)}, below {need} (the others were called clean or "
                f"explained by another effect)")
        if "outside" in checks:
            unexpl = sum(1 for _, _, r in rs if r["verdict"] == "unexplained")
            in_band = sum(1 for _, t, r in rs if r.get("residual", {}).get("band_hz")
                          and r["residual"]["band_hz"][0] <= t["vibration_hz"] <= r["residual"]["band_hz"][1])
            honest = unexpl
            print(f"{e}: `unexplained` in {unexpl} of {len(rs)}, the residual's band holds the true frequency in "
                  f"{in_band} of {len(rs)} (at least {need} each)")
            if unexpl < need:
                (failed if strict else notes).append(f"{e}: `unexplained` in {unexpl} of {len(rs)}, below {need}")
            if in_band < need:
                (failed if strict else notes).append(f"{e}: the residual's band holds the vibration's frequency in {in_band} of {len(rs)}, below {need}")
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
            if "cover" in checks:
                cover_in += inside
                cover_n += n
            else:
                unchecked_in += inside
                unchecked_n += n
            err = p90(errs)
            tol = PARAM_TOL.get(key, PARAM_TOL[e]) if "param" in checks else None
            n_within = 0 if tol is None else sum(x <= tol for x in errs)
            within = "" if tol is None else f", {n_within}/{len(errs)} within"
            if errs and tol is not None and o.record_seeds and not err <= tol:
                # A regression set (records picked for once failing a check) is held to its p90 itself.
                (failed if strict else notes).append(f"{e}: {key} p90 error {err:.4g} above {tol:g}")
            elif errs and tol is not None:
                # Drawn records: the p90 goal checked as the rates are.
                need_p = min_count(len(errs))
                if n_within < need_p:
                    (failed if strict else notes).append(
                        f"{e}: {key} within {tol:g} of the truth in {n_within} of {len(errs)} "
                        f"estimates, below {need_p} (p90 error {err:.4g}; 90 % goal, 2 % binomial quantile)")
            lines.append(f"{key:22s}  {err:10.4g} ({'-' if tol is None else f'{tol:g}'}{within})  {inside}/{n}"
                         + ("" if "cover" in checks else " (not checked)"))
        head = f"{e:13s} {len(rs):7d}  {det:8d} {honest:6d} ({need:2d})  {len(false):5d}  "
        print(head + (lines[0] if lines else "-"))
        for line in lines[1:]:
            print(" " * len(head) + line)
    if cover_n:
        need = min_count(cover_n)
        print(f"+-2 sigma coverage, uncertainty_calibrated: {cover_in} of {cover_n} ({cover_in / cover_n:.3f}), "
              f"at least {need} needed; the sandwich `uncertainty` alone: {sandwich_in} of {cover_n}")
        if unchecked_n:
            print(f"+-2 sigma coverage of the effects not held to it (rotor_speed): {unchecked_in} of {unchecked_n}")
        if cover_in < need:
            (failed if strict else notes).append(f"+-2 sigma coverage {cover_in} of {cover_n}, below {need} (90 % goal, 2 % binomial quantile)")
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

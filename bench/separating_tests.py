"""Does the test flight that `helisim validate --suggest-test` names separate the two explanations? (issue 13, item 4)

Per record of the independent generator (tests/validation/independent_records.py): validate it with --suggest-test;
for every finding or tentative finding with an alternative, fly the suggested doublet on the same vehicle (the
generator's --flight 1 --no-excitation: its own noise, the same pilot holding the hover, the doublet flown
--repeats times, 4 s apart, from 3 s); then replay that test flight with each explanation's fitted values (validate
--set, its baseline cost) and with the truth's. The test picks the explanation that predicts it better, read in the
channels the first record's final model fits (neither its `misfit_channels` nor its `unresolved_noise_channels`),
where the structural mismatch is not what is measured. Where the hidden effect is one of the pair, the pick is right or wrong.

Usage: separating_tests.py HELISIM [--effects a,b] [--records N] [--seed S] [--record-seeds S1,S2]
                            [--jobs J] [--repeats R] [--generator-args ARGS] [--raw FILE.jsonl] [--check]
                            [--min-right F]
--check: exit 1 unless the test picks the hidden effect in at least --min-right (default all) of the pairs that hold
it, and at least one pair does.
"""
import argparse
import concurrent.futures
import json
import math
import os
import random
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
GEN = os.path.join(HERE, "..", "tests", "validation", "independent_records.py")
CHANNELS = ["coll_mr", "b1", "a1", "coll_tr"]
LB_PER_KG = 1.0 / 0.45359237
SLUG_FT2_PER_KG_M2 = 1.0 / 1.3558179483314004
# r50's values (helisim params --params r50) that a fitted explanation moves by an offset.
BASE = {"WT": 97.85, "FS_CG": 24.99, "WL_CG": 20.154, "RPM_MR": 870.0, "RPM_TR": 5400.0}


def set_args(effect, params):
    """validate --set arguments that put an explanation's fitted values into r50 (validate's apply_extension, in
    the parameter file's units), or None when a value is null (not identifiable: the base's stays)."""
    out = []
    s = lambda k, v: out.extend(["--set", f"{k}={v if isinstance(v, str) else repr(v)}"])
    p = {k: v for k, v in params.items() if v is not None}
    if effect == "input_scale":
        for c in CHANNELS:
            if f"input_scale_{c}" in p:
                s(f"actuators.{c}.input_scale", p[f"input_scale_{c}"])
    elif effect in ("time_delay", "actuator_lag"):
        # r50 flies no servos: validate's ideal ones (no lag, rate limit, travel limit or free play) carry the fit.
        s("actuators.enabled", "true")
        for c in CHANNELS:
            s(f"actuators.{c}.order", 1 if effect == "actuator_lag" else 0)
            s(f"actuators.{c}.rate_limit_rad_s", 0.0)
            s(f"actuators.{c}.min_rad", -1.0)
            s(f"actuators.{c}.max_rad", 1.0)
            s(f"actuators.{c}.free_play_rad", 0.0)
            if effect == "actuator_lag":
                s(f"actuators.{c}.time_constant_s", p["time_constant_s"])
            elif f"delay_{c}_s" in p:
                s(f"actuators.{c}.delay_s", p[f"delay_{c}_s"])
    elif effect == "rotor_speed":
        rpm = p["rotor_speed_rad_s"] * 30.0 / math.pi
        s("RPM_MR", rpm)
        s("RPM_TR", BASE["RPM_TR"] * rpm / BASE["RPM_MR"])  # geared
    elif effect == "yaw_damper":
        # validate's yaw damper: full authority, no washout (apply_extension).
        s("actuators.yaw_damper.enabled", "true")
        s("actuators.yaw_damper.authority_rad", 1.0)
        s("actuators.yaw_damper.washout_time_constant_s", 0.0)
        s("actuators.yaw_damper.gain_rad_per_rad_s", p["gain_rad_per_rad_s"])
    elif effect == "control_phase":
        s("actuators.control_phase_deg", p["control_phase_deg"])
    elif effect == "payload":
        s("WT", BASE["WT"] + p.get("mass_kg", 0.0) * LB_PER_KG)
        s("FS_CG", BASE["FS_CG"] + p.get("cg_shift_aft_m", 0.0) / 0.0254)
        s("WL_CG", BASE["WL_CG"] - p.get("cg_shift_down_m", 0.0) / 0.0254)
    elif effect == "hinge_offset":
        s("E_MR", p["hinge_offset_m"] / 0.3048)
    elif effect == "flybar_mixing":
        for k, name in (("k_mr_ratio", "K_MR"), ("k_beta_ratio", "K_BETA")):
            if k in p:
                s(name, p[k])
    elif effect == "inertia":
        for k, name in (("ix_kg_m2", "IX"), ("iy_kg_m2", "IY"), ("iz_kg_m2", "IZ")):
            if k in p:
                s(name, p[k] * SLUG_FT2_PER_KG_M2)
    else:
        return None
    return out


def truth_args(truth):
    """--set arguments for the generator's hidden effect, in the same vocabulary (None where r50 has no such key)."""
    e = truth["effect"]
    if e == "rotor_speed":
        return set_args(e, {"rotor_speed_rad_s": truth["rotor_speed_ratio"] * BASE["RPM_MR"] * math.pi / 30.0})
    if e == "input_scale":
        return set_args(e, {f"input_scale_{c}": v for c, v in zip(CHANNELS, truth["input_scale"])})
    if e == "time_delay":
        return set_args(e, {f"delay_{c}_s": v for c, v in zip(CHANNELS, truth["delay_s"])})
    if e == "control_phase":
        return set_args(e, {"control_phase_deg": truth["control_phase_deg"]})
    return [] if e == "none" else None


def channel_costs(helisim, csv, extra):
    out = subprocess.run([helisim, "validate", "--data", csv, "--params", "r50", "--json"] + extra, check=True,
                         capture_output=True, text=True).stdout
    return {c["channel"]: c["cost_before"] for c in json.loads(out)["baseline"]["channels"]}


def run_one(helisim, effect, seed, tmp, gen_args, repeats):
    csv, tj = os.path.join(tmp, f"{effect}_{seed}.csv"), os.path.join(tmp, f"{effect}_{seed}.json")
    subprocess.run(["/usr/bin/python3", GEN, csv, "--seed", str(seed), "--effect", effect, "--duration", "20",
                    "--truth-json", tj] + gen_args, check=True, capture_output=True)
    truth = json.load(open(tj))
    d = json.loads(subprocess.run([helisim, "validate", "--data", csv, "--params", "r50", "--json", "--suggest-test"],
                                  check=True, capture_output=True, text=True).stdout)
    # The channels the final model fits: neither misfit nor with a noise the record does not resolve (there the cost
    # is a lower bound; validate's separating doublet is read in the same channels).
    every = ["u", "v", "w", "p", "q", "r", "phi", "theta"]
    fitted = [c for c in every if c not in d["misfit_channels"] and c not in d["unresolved_noise_channels"]]
    fitted = fitted or every  # the model fits none: read in all, as validate then compares all
    rows = []
    for kind in ("findings", "tentative_findings"):
        for f in d[kind]:
            for a in f.get("alternatives", []):
                row = {"effect": effect, "seed": seed, "verdict": d["verdict"], "finding": f["effect"],
                       "tentative": kind != "findings", "alternative": a["effect"], "reason": a.get("reason", "bic"),
                       "input": a["separating_input"], "separation_sigma": a["separation_sigma"],
                       "fitted_channels": fitted}
                fs, al = set_args(f["effect"], f["parameters"]), set_args(a["effect"], a["parameters"])
                if fs is None or al is None:
                    row["skipped"] = "an effect without a parameter-file key here"
                    rows.append(row)
                    continue
                _, ch, amp, _, width = a["separating_input"].split(":")
                test = os.path.join(tmp, f"{effect}_{seed}_test.csv")
                extra = []
                for i in range(repeats):
                    extra += ["--extra-input", f"doublet:{ch}:{amp}:{3 + 4 * i}:{width}"]
                subprocess.run(["/usr/bin/python3", GEN, test, "--seed", str(seed), "--effect", effect, "--duration",
                                str(4 + 4 * repeats), "--flight", "1", "--no-excitation"] + gen_args + extra,
                               check=True, capture_output=True)
                costs = {"finding": channel_costs(helisim, test, fs), "alternative": channel_costs(helisim, test, al)}
                ta = truth_args(truth)
                if ta is not None:
                    costs["truth"] = channel_costs(helisim, test, ta)
                for k, c in costs.items():
                    row[f"{k}_cost_fitted"] = sum(c[x] for x in fitted) / len(fitted)
                    row[f"{k}_cost_all"] = sum(c.values()) / len(c)
                row["pick"] = f["effect"] if row["finding_cost_fitted"] <= row["alternative_cost_fitted"] else a["effect"]
                rows.append(row)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("helisim")
    ap.add_argument("--effects", default="rotor_speed,time_delay")
    ap.add_argument("--records", type=int, default=10)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3, help="times the suggested doublet is flown in the test flight")
    ap.add_argument("--generator-args", default="--servo-wn 0 --gust-sigma 0 --colour-sigma 0")
    ap.add_argument("--raw", help="JSON lines: one per pair")
    ap.add_argument("--record-seeds", help="these record seeds (comma-separated), not drawn ones")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--min-right", type=float, default=1.0,
                    help="with --check: the share of the pairs holding the hidden effect the test must pick it in")
    o = ap.parse_args()
    try:
        import numpy, scipy.linalg  # noqa: F401  the generator's
    except ImportError as e:
        print(f"SKIP: the independent generator needs numpy and scipy ({e})")
        sys.exit(77)
    seed = o.seed if o.seed is not None else random.randrange(1, 10 ** 6)
    print(f"separating_tests: seed {seed}, generator args '{o.generator_args}', {o.repeats} doublets per test flight")
    effects = o.effects.split(",")
    if o.record_seeds:
        jobs = [(e, int(s)) for e in effects for s in o.record_seeds.split(",")]
    else:
        jobs = [(e, seed * 100 + i) for e in effects for i in range(o.records)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp, concurrent.futures.ThreadPoolExecutor(o.jobs) as pool:
        futures = [pool.submit(run_one, o.helisim, e, s, tmp, o.generator_args.split(), o.repeats) for e, s in jobs]
        for fu in futures:
            rows += fu.result()
    if o.raw:
        with open(o.raw, "a") as f:
            for r in rows:
                f.write(json.dumps(r) + "\n")
    print("record  n/effect  finding (T: tentative) vs alternative  reason  test input  sep  "
          "test-flight cost (fitted channels): finding / alternative / truth  pick")
    right = wrong = 0
    for r in rows:
        if "skipped" in r:
            print(f"{r['seed']}  {r['finding']} vs {r['alternative']}: skipped ({r['skipped']})")
            continue
        held = r["effect"] in (r["finding"], r["alternative"])
        verdict = ("right" if r["pick"] == r["effect"] else "WRONG") if held else "(truth not in the pair)"
        right += held and r["pick"] == r["effect"]
        wrong += held and r["pick"] != r["effect"]
        print(f"{r['seed']}  {r['effect']}  {r['finding']}{' (T)' if r['tentative'] else ''} vs {r['alternative']}  "
              f"{r['reason']}  {r['input']}  {r['separation_sigma']:.2f}  "
              f"{r['finding_cost_fitted']:.3f} / {r['alternative_cost_fitted']:.3f} / "
              f"{r.get('truth_cost_fitted', float('nan')):.3f}  {r['pick']} {verdict}")
    print(f"pairs holding the hidden effect: {right + wrong}; the test flight picks it in {right}, the other in {wrong}")
    if o.check and (right == 0 or right < o.min_right * (right + wrong)):
        print(f"separating_tests: FAILED (seed {seed}; re-run: {' '.join(sys.argv)})")
        sys.exit(1)


if __name__ == "__main__":
    main()

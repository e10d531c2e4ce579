"""Does the test flight that `helisim validate --suggest-test` names separate the two explanations? (issue 13, item 4)

Per record of the independent generator (tests/validation/independent_records.py): validate it with --suggest-test;
for every finding or tentative finding with an alternative, fly the suggested doublet on the same vehicle (the
generator's --flight 1 --no-excitation: its own noise, the same pilot holding the hover, the doublet flown
--repeats times, 4 s apart, from 3 s); then `helisim validate --compare` replays that test flight with each
explanation's fitted values and with the truth's, fitting nothing, and reads it in the channels the first record's
final model fits (neither its `misfit_channels` nor its `unresolved_noise_channels`), where the structural mismatch is
not what is measured. The test picks the explanation that predicts it better. Where the hidden effect is one of the
pair, the pick is right or wrong.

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
RPM_MR = 870.0  # Appendix A: the generator's rotor speed ratio is over it


def truth_parameters(truth):
    """The generator's hidden effect in validate's keys, or None where it is no vehicle-side explanation (the sensor
    side, the vibration outside the vocabulary, none)."""
    e = truth["effect"]
    if e == "rotor_speed":
        return {"rotor_speed_rad_s": truth["rotor_speed_ratio"] * RPM_MR * math.pi / 30.0}
    if e == "input_scale":
        return {f"input_scale_{c}": v for c, v in zip(CHANNELS, truth["input_scale"])}
    if e == "time_delay":
        return {f"delay_{c}_s": v for c, v in zip(CHANNELS, truth["delay_s"])}
    if e == "control_phase":
        return {"control_phase_deg": truth["control_phase_deg"]}
    return None


def run_one(helisim, effect, seed, tmp, gen_args, repeats):
    csv, tj = os.path.join(tmp, f"{effect}_{seed}.csv"), os.path.join(tmp, f"{effect}_{seed}.json")
    subprocess.run(["/usr/bin/python3", GEN, csv, "--seed", str(seed), "--effect", effect, "--duration", "20",
                    "--truth-json", tj] + gen_args, check=True, capture_output=True)
    truth = json.load(open(tj))
    d = json.loads(subprocess.run([helisim, "validate", "--data", csv, "--params", "r50", "--json", "--suggest-test"],
                                  check=True, capture_output=True, text=True).stdout)
    # The earlier validation as --compare reads it, with the truth beside its explanations.
    earlier = dict(d)
    tp = truth_parameters(truth)
    if tp is not None:
        earlier["findings"] = d["findings"] + [{"effect": "truth", "parameters": tp, "alternatives": []}]
    earlier_path = os.path.join(tmp, f"{effect}_{seed}_validation.json")
    with open(earlier_path, "w") as f:
        json.dump(earlier, f)
    rows, compared = [], {}
    for kind in ("findings", "tentative_findings"):
        for f in d[kind]:
            for a in f.get("alternatives", []):
                row = {"effect": effect, "seed": seed, "verdict": d["verdict"], "finding": f["effect"],
                       "tentative": kind != "findings", "alternative": a["effect"], "reason": a.get("reason", "bic"),
                       "input": a["separating_input"], "separation_sigma": a["separation_sigma"]}
                if a["separating_input"] not in compared:
                    _, ch, amp, _, width = a["separating_input"].split(":")
                    test = os.path.join(tmp, f"{effect}_{seed}_test.csv")
                    extra = []
                    for i in range(repeats):
                        extra += ["--extra-input", f"doublet:{ch}:{amp}:{3 + 4 * i}:{width}"]
                    subprocess.run(["/usr/bin/python3", GEN, test, "--seed", str(seed), "--effect", effect,
                                    "--duration", str(4 + 4 * repeats), "--flight", "1", "--no-excitation"] + gen_args
                                   + extra, check=True, capture_output=True)
                    out = subprocess.run([helisim, "validate", "--data", test, "--params", "r50", "--json",
                                          "--compare", earlier_path], check=True, capture_output=True, text=True).stdout
                    compared[a["separating_input"]] = json.loads(out)["comparison"]
                c = compared[a["separating_input"]]
                cost = {e["name"]: e["cost_read"] for e in c["explanations"]}
                row["read_channels"] = c["read_channels"]
                row["finding_cost_read"] = cost[f["effect"]]
                row["alternative_cost_read"] = cost[a["effect"]]
                row["truth_cost_read"] = cost.get("truth", float("nan"))
                row["base_cost_read"] = cost["none"]
                row["pick"] = f["effect"] if row["finding_cost_read"] <= row["alternative_cost_read"] else a["effect"]
                # The pick's evidence over the other, as --compare weighs it: sum over the channels read of
                # n / tau ln(J_other / J_pick), tau the pick's residual correlation time.
                by_name = {e["name"]: e for e in c["explanations"]}
                pick, other = by_name[row["pick"]], by_name[a["effect"] if row["pick"] == f["effect"] else f["effect"]]
                row["evidence"] = sum(pick["effective_samples"][ch] * math.log(other["channels"][ch] / pick["channels"][ch])
                                      for ch in c["read_channels"])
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
          "test-flight cost (channels read): finding / alternative / truth  pick")
    right = wrong = 0
    for r in rows:
        held = r["effect"] in (r["finding"], r["alternative"])
        verdict = ("right" if r["pick"] == r["effect"] else "WRONG") if held else "(truth not in the pair)"
        right += held and r["pick"] == r["effect"]
        wrong += held and r["pick"] != r["effect"]
        print(f"{r['seed']}  {r['effect']}  {r['finding']}{' (T)' if r['tentative'] else ''} vs {r['alternative']}  "
              f"{r['reason']}  {r['input']}  {r['separation_sigma']:.2f}  "
              f"{r['finding_cost_read']:.3f} / {r['alternative_cost_read']:.3f} / {r['truth_cost_read']:.3f}  "
              f"{r['pick']} {verdict} (evidence {r['evidence']:.0f})")
    print(f"pairs holding the hidden effect: {right + wrong}; the test flight picks it in {right}, the other in {wrong}")
    if o.check and (right == 0 or right < o.min_right * (right + wrong)):
        print(f"separating_tests: FAILED (seed {seed}; re-run: {' '.join(sys.argv)})")
        sys.exit(1)


if __name__ == "__main__":
    main()

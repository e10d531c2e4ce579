"""`helisim validate` end to end: the JSON contract, the report, the extended parameter file read back by --params
(validating it again against the same record finds nothing, and `simulate` flies the delay it found), a
configuration that cannot be replayed, and bad records (exit status 2 with file:line:column, or a not_identifiable
verdict).

Usage: validate_cli_test.py HELISIM RECORD_WRITER
"""
import csv
import json
import math
import os
import concurrent.futures
import subprocess
import sys
import tempfile

HELISIM, WRITER = sys.argv[1], sys.argv[2]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


# The long validations are started ahead, two at a time (two cores; each is one single-threaded process): run()
# with the same arguments then waits for the one started ahead.
pool = concurrent.futures.ThreadPoolExecutor(max_workers=2)
ahead = {}


def run(*args):
    if args in ahead:
        return ahead.pop(args).result()
    return subprocess.run([HELISIM, *args], capture_output=True, text=True, timeout=600)


def run_ahead(*args, after=None):
    def job(before=ahead.get(after)):
        if before is not None:
            before.result()
        return subprocess.run([HELISIM, *args], capture_output=True, text=True, timeout=600)
    ahead[args] = pool.submit(job)


def vibrate(src, dst, axes):
    lines2 = open(src).read().splitlines()
    h2 = next(i for i, l in enumerate(lines2) if l.startswith("t,"))
    cols = lines2[h2].split(",")
    out_lines = lines2[: h2 + 1]
    for l in lines2[h2 + 1:]:
        v_ = l.split(",")
        t = float(v_[0])
        for phase, axis in enumerate(axes):
            v_[cols.index(axis)] = repr(float(v_[cols.index(axis)]) + 0.05 * math.sin(2 * math.pi * 3.0 * t + phase))
        out_lines.append(",".join(v_))
    with open(dst, "w") as fh:
        fh.write("\n".join(out_lines) + "\n")
    return dst


with tempfile.TemporaryDirectory() as tmp:
    rec = os.path.join(tmp, "yaw.csv")
    subprocess.run([WRITER, rec, "yaw_damper", "r50", "5", "100", "24"], check=True)
    report = os.path.join(tmp, "report")
    # Every record first (the checks below say what each one is), then their validations started ahead.
    two = os.path.join(tmp, "delay_damper.csv")
    subprocess.run([WRITER, two, "time_delay+yaw_damper", "r50", "1", "100", "24"], check=True)
    report2 = os.path.join(tmp, "report2")
    vib_path = vibrate(two, os.path.join(tmp, "vibration.csv"), ["p", "q"])
    vib_p_path = vibrate(rec, os.path.join(tmp, "vibration_p.csv"), ["p"])
    ind_path = os.path.join(tmp, "independent.csv")
    subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "independent_records.py"),
                    ind_path, "--seed", "1602", "--effect", "none", "--duration", "20", "--servo-wn", "0"], check=True)
    av = os.path.join(tmp, "avionics.csv")
    subprocess.run([WRITER, av, "none", "r50-avionics", "7", "100", "24"], check=True)
    for args in (("--data", rec, "--json", "--report", report), ("--data", two, "--json", "--report", report2),
                 ("--data", vib_path, "--json"), ("--data", ind_path, "--json"), ("--data", vib_p_path, "--json"),
                 ("--data", av, "--json", "--suggest-test"), ("--data", av, "--suggest-test")):
        run_ahead("validate", *args)
    run_ahead("validate", "--data", two, "--params", os.path.join(report2, "extended_params.toml"), "--json",
              after=("validate", "--data", two, "--json", "--report", report2))
    p = run("validate", "--data", rec, "--json", "--report", report)
    check(p.returncode == 0, f"validate exit {p.returncode}: {p.stderr}")
    out = json.loads(p.stdout)
    for key in ("verdict", "baseline", "findings", "extended_params"):
        check(key in out, f"JSON has {key}")
    check(out["verdict"] == "explained", f"verdict {out['verdict']}")
    check(out["findings"] and out["findings"][0]["effect"] == "yaw_damper", "yaw_damper named first")
    f = out["findings"][0]
    for key in ("parameters", "uncertainty", "cost_before", "cost_after", "gain", "evidence"):
        check(key in f, f"finding has {key}")
    check(abs(f["gain"] - (1 - f["cost_after"] / f["cost_before"])) < 1e-9, "gain = 1 - after/before")
    check(all(k.endswith(("_s", "_m", "_hz", "_rad_s", "_kg", "_m_s", "_kg_m2", "_ratio", "_rad_per_rad_s"))
              for k in f["parameters"]), "parameter keys end in their unit")
    truth = [l for l in open(rec) if l.startswith("# truth gain_rad_per_rad_s")][0]
    gain_truth = float(truth.split("=")[1])
    # 20 %: the tolerance of the unit test of the same effect.
    check(abs(f["parameters"]["gain_rad_per_rad_s"] - gain_truth) < 0.2 * gain_truth, "damper gain within 20 %")
    # Per channel: with the damper the only effect, what it explains in each channel is the baseline's cost minus
    # the final one (the replay without it is the base model's); nothing is left misfit, so nothing is tentative.
    chan = {c["channel"]: c for c in out["baseline"]["channels"]}
    if [x["effect"] for x in out["findings"]] == ["yaw_damper"]:
        red = f.get("channel_cost_reduction", {})
        check(set(red) == set(chan), f"channel_cost_reduction keys {sorted(red)}")
        for name, c in chan.items():
            want = c["cost_before"] - c["cost_after"]
            check(abs(red.get(name, float("nan")) - want) <= 1e-9 * max(1.0, abs(want)),
                  f"{name}: reduction {red.get(name)} against the channel's {want}")
        check(max(red, key=red.get) == "r", f"the damper explains yaw most: {red}")
    check(out.get("misfit_channels") == [] and f.get("misfit_share") == 0.0 and out["tentative_findings"] == [],
          f"explained record: misfit_channels {out.get('misfit_channels')}, share {f.get('misfit_share')}")
    for name in ("time_histories.png", "residuals.png", "bode.png", "extended_params.toml", "validation.json"):
        check(os.path.exists(os.path.join(report, name)), f"report has {name}")
    # The extended parameter file is accepted by --params of every other command.
    q = run("trim", "--params", os.path.join(report, "extended_params.toml"), "--json")
    check(q.returncode == 0, f"trim --params extended_params.toml: {q.stderr}")
    ext_text = open(os.path.join(report, "extended_params.toml")).read()
    # The damper is a key of the configuration, not a comment.
    check("[actuators.yaw_damper]" in ext_text and "gain_rad_per_rad_s = " in ext_text, "damper written as a key")
    check(out["extended_params"]["tables"].get("actuators.yaw_damper.enabled") is True, "JSON names the damper's key")

    # A delay and a yaw damper hidden together: found, written as keys, and the extended file then explains the same
    # record (validate finds nothing more) with the first run's final cost as its baseline. Seed 1 draws a damper of
    # 0.10 rad/(rad/s) behind a tail-rotor delay of 0.033 s: the plant's damper acts through the servo, and a high
    # gain behind a long delay destabilises the yaw loop (the record of seed 12 leaves the hover envelope).
    truth = {l.split()[2]: float(l.split("=")[1]) for l in open(two) if l.startswith("# truth ")}
    first = json.loads(run("validate", "--data", two, "--json", "--report", report2).stdout)
    names = [f["effect"] for f in first["findings"]]
    check(first["verdict"] == "explained" and "time_delay" in names and "yaw_damper" in names,
          f"delay + damper found: {first['verdict']} {names}")
    extended = os.path.join(report2, "extended_params.toml")
    ext_text = open(extended).read()
    check("# Effects outside" not in ext_text, "no comment-only findings")
    tables = first["extended_params"]["tables"]
    for ch in ("coll_mr", "b1", "a1", "coll_tr"):
        check(f"actuators.{ch}.delay_s" in tables, f"delay of {ch} is a key")
    check(tables.get("actuators.enabled") is True, "actuators switched on")
    # r50 has no actuators: the servos that carry the delay are ideal (no lag, rate limit or free play).
    check(tables.get("actuators.b1.order") == 0 and tables.get("actuators.b1.rate_limit_rad_s") == 0.0,
          f"ideal servos: {tables}")
    delay = next((f for f in first["findings"] if f["effect"] == "time_delay"), None)
    found_b1 = delay["parameters"]["delay_b1_s"] if delay else float("nan")
    # 0.015 s: the unit test's tolerance for a delay at 100 Hz (1.5 samples).
    check(abs(found_b1 - truth["delay_b1_s"]) < 0.015, f"delay_b1 {found_b1} vs truth {truth['delay_b1_s']}")
    # An explained record has no tentative effect.
    check(first.get("tentative_findings") == [], f"explained record: tentative_findings {first.get('tentative_findings')}")
    # uncertainty_independent_segments: the same fit's sigma with the 2 s segments taken as independent, beside the
    # long-run-variance (Newey-West, Bartlett lag L) sigma of `uncertainty`. Both exist exactly where the parameter is
    # identified. The two differ by the lag terms and the small-sample factors: with S segments, k parameters and
    # white scores, sigma^2 / sigma_ind^2 = (S-1)/(S-k) (1 + 2 sum_l w_l rho_l), each autocorrelation rho_l of the
    # scores ~ N(0, 1/S); the bound is that at 4 standard deviations (a factor mis-scaled by a parameter's range, or
    # the scaled units left in, exceeds it by orders of magnitude).
    segs = 24 // 2
    lags = max(1, int(4.0 * (segs / 100.0) ** (2.0 / 9.0)))
    weights = [1.0 - l / (lags + 1.0) for l in range(1, lags + 1)]
    k = sum(len(f["parameters"]) for f in first["findings"])
    spread = 2.0 * sum(w * w for w in weights) ** 0.5 / segs ** 0.5
    bound = ((segs - 1) / (segs - k) * (1.0 + 4.0 * spread)) ** 0.5
    differ = False
    for f in first["findings"]:
        ind = f.get("uncertainty_independent_segments")
        check(ind is not None and set(ind) == set(f["uncertainty"]), f"{f['effect']}: independent-segments sigma keys {ind}")
        for key, sg in f["uncertainty"].items():
            si = (ind or {}).get(key)
            check((sg is None) == (si is None), f"{key}: sigma {sg}, independent {si}: both or neither")
            if sg is None or si is None:
                continue
            check(si > 0 and sg / si < bound, f"{key}: sigma {sg} / independent {si} = {sg / si:.3f}, bound {bound:.3f}")
            differ = differ or sg != si
    check(differ, "the long-run and the independent-segments sigma are the same numbers (the lag terms are missing)")
    # uncertainty_calibrated = sqrt(sigma^2 + floor^2), the floor of a delay 0.0164 of its 0.4 s range times
    # sqrt(J - 1), J the final cost (ValidationOptions::floor_range_fraction, trained on independent records).
    excess = max(first["final"]["cost"] - 1.0, 0.0)
    for f in first["findings"]:
        for key, sg in f["uncertainty"].items():
            cal, fl = f.get("uncertainty_calibrated", {}).get(key), f.get("systematic_floor", {}).get(key)
            if sg is None or cal is None or fl is None:
                check(sg is None and cal is None, f"{key}: sigma {sg}, calibrated {cal}: null together")
                continue
            check(abs(cal * cal - sg * sg - fl * fl) <= 1e-9 * cal * cal, f"{key}: {cal}^2 != {sg}^2 + {fl}^2")
            if key.startswith("delay_"):
                check(abs(fl - 0.0164 * 0.4 * excess ** 0.5) <= 1e-9, f"{key}: floor {fl}, J {first['final']['cost']}")

    # An effect outside the vocabulary beside the hidden ones: a 3 Hz vibration pickup (0.05 rad/s) on the p and q
    # gyros of the same record. No candidate produces it, so the record stays unexplained, the residual names p and q
    # and the band holds 3 Hz. The rule is per channel: the channels whose final cost is above 2 are misfit (worst
    # first); a vehicle-side effect is tentative when more than half of what it explains lies in misfit channels
    # where it leaves more misfit (final cost - 1) than it explains, a finding otherwise. The damper explains the
    # yaw channel, which the vibration does not touch: named (finding or tentative, by the rule) within 20 %.
    v = json.loads(run("validate", "--data", vib_path, "--json").stdout)
    check(v["verdict"] == "unexplained", f"vibration record: verdict {v['verdict']}")
    check({"p", "q"} <= set(v["residual"]["channels"]), f"vibration in p, q: residual channels {v['residual']['channels']}")
    lo, hi = v["residual"]["band_hz"]
    check(lo <= 3.0 <= hi, f"residual band {lo}-{hi} Hz holds the 3 Hz vibration")
    vehicle_side = {"time_delay", "yaw_damper", "actuator_lag", "payload", "inertia", "wind", "hinge_offset",
                    "flybar_mixing", "ground_effect", "control_phase", "input_scale", "sensor_scale", "rotor_speed"}

    def check_rule(res, what):
        after = {c["channel"]: c["cost_after"] for c in res["baseline"]["channels"]}
        mis = res.get("misfit_channels", [])
        check(mis == sorted([c for c, x in after.items() if x > 2.0], key=lambda c: -after[c]),
              f"{what}: misfit_channels {mis} against the channels' final costs {after}")
        for f in res["findings"] + res.get("tentative_findings", []):
            if f["effect"] not in vehicle_side:
                continue
            for key in ("parameters", "uncertainty", "uncertainty_independent_segments", "not_identifiable", "gain",
                        "evidence", "channel_cost_reduction", "misfit_share", "contested_by"):
                check(key in f, f"{what}: {f['effect']} has {key}")
            red = f.get("channel_cost_reduction", {})
            pos = sum(x for x in red.values() if x > 0)
            share = sum(x for c, x in red.items() if x > 0 and c in mis and after[c] - 1.0 > x) / pos if pos > 0 else 0.0
            check(abs(share - f.get("misfit_share", -1)) < 1e-9, f"{what}: {f['effect']} share {f.get('misfit_share')} vs {share}")
            # A contest (a rival refitted in the finding's place) must name a channel the final model misfits
            # (cost above 2) that the rival fits to at most 2 and to at most half the final model's cost there.
            contests = f.get("contested_by", [])
            for k in contests:
                c = k["channel"]
                check(c in after and abs(k["channel_cost"] - after[c]) <= 1e-6 * max(1.0, after[c]) + 1e-9
                      and after[c] > 2.0 and k["rival_channel_cost"] <= 2.0 and after[c] >= 2.0 * k["rival_channel_cost"],
                      f"{what}: {f['effect']} contested by {k}: the final cost of {c} is {after.get(c)}")
            tentative = f in res.get("tentative_findings", [])
            check(tentative == (share > 0.5 or bool(contests) or (not mis and res["final"]["cost"] > 4.0)),
                  f"{what}: {f['effect']} {'tentative' if tentative else 'a finding'} with share {share:.3f}, "
                  f"contested by {[k['effect'] for k in contests]}")

    def check_stop(res, what):
        # Why the selection ended: one of the documented reasons; a refusal of a candidate that passed the BIC and
        # gain tests (wald, price, resolution) is said in the message, and only then. Nothing taken: the named candidate is the
        # best single fit by the channel BIC (the first of `candidates`), and a bic or gain stop holds for it there.
        st = res.get("selection_stop", {})
        reasons = {"no_candidate", "bic", "gain", "price", "resolution", "wald", "noise", "max_effects"}
        check(st.get("reason") in reasons and bool(st.get("detail")), f"{what}: selection_stop {st}")
        check((st.get("reason") in ("wald", "price", "resolution")) == ("not taken: " + st.get("detail", "?") in res["message"]),
              f"{what}: selection_stop {st} against the message {res['message']}")
        taken = [f for f in res["findings"] + res.get("tentative_findings", []) if f["effect"] in vehicle_side]
        if st.get("reason") in ("bic", "gain", "wald") and not taken and res["candidates"]:
            best = res["candidates"][0]
            check(st["effect"] == best["effect"], f"{what}: stop names {st['effect']}, the best candidate is {best}")
            if st["reason"] == "bic":
                check(best["delta_bic"] < 10.0, f"{what}: a bic stop for {best}")
            if st["reason"] == "gain":
                check(best["gain"] < 0.10 and best["delta_bic"] >= 10.0, f"{what}: a gain stop for {best}")
        if st.get("reason") == "price":
            check(bool(taken), f"{what}: a price stop (a second effect refused) with nothing taken")

    for res, what in ((out, "damper record"), (first, "delay + damper record")):
        check_stop(res, what)
    check_rule(v, "vibration on p, q")
    check_stop(v, "vibration on p, q")
    named = {f["effect"]: f for f in v["findings"] + v.get("tentative_findings", [])}
    check("yaw_damper" in named and abs(named["yaw_damper"]["parameters"]["gain_rad_per_rad_s"] -
                                        truth["gain_rad_per_rad_s"]) < 0.2 * truth["gain_rad_per_rad_s"],
          f"vibration on p, q: damper within 20 %: {[(x, f['parameters']) for x, f in named.items()]}")
    if v.get("tentative_findings"):
        check("tentative" in v["message"], f"message says tentative: {v['message']}")

    # Nothing hidden, a record made outside the project (tests/validation/independent_records.py: the thesis's
    # printed linear model, turbulence, coloured gyro noise, ideal servos): its misfit against r50 (unmodelled gusts
    # and the linear model's yaw) is what the fit can absorb. Every vehicle-side effect named is wrong, so none may
    # be a finding: what is fitted is tentative, and the rule above holds.
    n = json.loads(run("validate", "--data", ind_path, "--json").stdout)
    check(not [f["effect"] for f in n["findings"] if f["effect"] in vehicle_side],
          f"independent nominal record: confident wrong findings {[f['effect'] for f in n['findings']]}")
    check(n["final"]["cost"] == n["baseline"]["cost"] or n.get("tentative_findings"),
          f"independent nominal record: cost {n['baseline']['cost']} -> {n['final']['cost']} with nothing tentative")
    check_rule(n, "independent nominal record")
    check_stop(n, "independent nominal record")

    # What the message says of the thirteenth part's two rules (docs/validation.md), on independent records:
    # - 94198703 (delays): a pedal input_scale entered beside the stronger delays and left in r more than half of what
    #   it explains there; it is tentative, and the message says why;
    # - 10 Hz rotor_speed 6307: input_scale's gain lies almost all (0.998) in the trim residuals.
    def independent(name, seed, effect, rate):
        path = os.path.join(tmp, name)
        subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "independent_records.py"),
                        path, "--seed", str(seed), "--effect", effect, "--duration", "20", "--servo-wn", "0",
                        "--gust-sigma", "0", "--colour-sigma", "0", "--sample-hz", rate], check=True)
        return json.loads(run("validate", "--data", path, "--json").stdout)
    later = independent("later.csv", 94198703, "time_delay", "100")
    check([f["effect"] for f in later["findings"]] == ["time_delay"]
          and [f["effect"] for f in later["tentative_findings"]] == ["input_scale"]
          and "input_scale entered beside the stronger time_delay, and so must explain 2 times" in later["message"],
          f"94198703: time_delay found, input_scale tentative beside it: {later['message']}")
    on_trim = independent("on_trim.csv", 6307, "rotor_speed", "10")
    shares = [f["trim_share"] for f in on_trim["tentative_findings"] if f["effect"] == "input_scale"]
    check(not on_trim["findings"] and shares and shares[0] > 0.95
          and "almost all in the trim residuals" in on_trim["message"],
          f"10 Hz rotor_speed 6307: input_scale tentative on the trim ({shares}): {on_trim['message']}")

    # The fourteenth part's coarse-record floor (docs/validation.md): `record` holds the sample interval and each
    # input's interpolation share, recomputed here from the CSV (numpy, not validate's code); each finding's
    # `history_information_share` has its parameters' keys, in [0, 1]. On the 10 Hz input_scale record 6300 the
    # scales' systematic floor lies above the misfit floor alone (floor_range_fraction 0.0164 times the range 1 times
    # sqrt(J - 1)); on its 100 Hz twin it is that floor (the record is finer than the 0.02 s grid).
    import numpy as np

    def check_coarse_floor(rate, interval):
        name = f"scale_{rate}.csv"
        rec = independent(name, 6300, "input_scale", rate)
        rows = [ln for ln in open(os.path.join(tmp, name)) if not ln.startswith("#")]
        head = rows[0].strip().split(",")
        d = np.array([[float(v) for v in ln.split(",")] for ln in rows[1:]])
        t = d[:, head.index("t")]
        check(abs(rec["record"]["sample_interval_s"] - interval) < 1e-9,
              f"{rate} Hz: sample_interval_s {rec['record']['sample_interval_s']}")
        for c in ("coll_mr", "b1", "a1", "coll_tr"):
            u = d[:, head.index(c)]
            u0 = u[t <= t[0] + 2.0].mean()
            k = np.arange(1, len(t) - 1)
            k = k[t[k] > t[0] + 2.0]
            w = (t[k] - t[k - 1]) / (t[k + 1] - t[k - 1])
            want = np.sum((u[k] - (u[k - 1] + w * (u[k + 1] - u[k - 1]))) ** 2) / (1.5 * np.sum((u[k] - u0) ** 2))
            got = rec["record"]["input_interpolation_share"][c]
            check(abs(got - want) <= 1e-6 * want, f"{rate} Hz: {c} interpolation share {got}, numpy {want}")
        for f in rec["findings"] + rec["tentative_findings"]:
            hs = f["history_information_share"]
            if f["effect"] in ("sensor_bias", "sensor_scale", "sensor_filter"):
                continue
            check(set(hs) == set(f["parameters"]) and all(v is None or 0.0 <= v <= 1.0 for v in hs.values()),
                  f"{rate} Hz: {f['effect']} history_information_share {hs}")
            if f["effect"] != "input_scale":
                continue
            misfit_floor = 0.0164 * 1.0 * max(rec["final"]["cost"] - 1.0, 0.0) ** 0.5
            for key, fl in f["systematic_floor"].items():
                if fl is None:
                    continue
                if rate == "10":
                    check(fl > misfit_floor * (1 + 1e-9), f"10 Hz: {key} floor {fl} not above the misfit's {misfit_floor}")
                else:
                    check(abs(fl - misfit_floor) <= 1e-12 + 1e-9 * misfit_floor,
                          f"100 Hz: {key} floor {fl}, the misfit's {misfit_floor}")
    check_coarse_floor("10", 0.1)
    check_coarse_floor("100", 0.01)

    # A gyro scale factor from the kinematics of a 10 Hz record (independent sensor_scale record 6100, every tenth
    # sample): the trapezoid at 0.1 s misses the roll rate's fast part, and roll barely moves in a hover, so the
    # roll scale's sigma (about 0.22 here) is above 25 % of its range (0.6): null, with the reason, never a number
    # with that sigma; r's, which the heading's yaw sweep fixes, stays an estimate.
    full = os.path.join(tmp, "scale_100hz.csv")
    subprocess.run(["/usr/bin/python3", os.path.join(os.path.dirname(os.path.abspath(__file__)), "independent_records.py"),
                    full, "--seed", "6100", "--effect", "sensor_scale", "--duration", "20", "--servo-wn", "0",
                    "--gust-sigma", "0", "--colour-sigma", "0"], check=True)
    coarse = os.path.join(tmp, "scale_10hz.csv")
    with open(full) as src, open(coarse, "w") as dst:
        body = 0
        for line in src:
            if line.startswith("#") or line.startswith("t,"):
                dst.write(line)
                continue
            if body % 10 == 0:
                dst.write(line)
            body += 1
    c10 = json.loads(run("validate", "--data", coarse, "--json").stdout)
    sc = [f for f in c10["findings"] if f["effect"] == "sensor_scale"]
    check(len(sc) == 1, f"10 Hz sensor_scale record: findings {[f['effect'] for f in c10['findings']]}")
    if sc:
        sc = sc[0]
        reasons = {u["parameter"]: u["reason"] for u in sc.get("not_identifiable", [])}
        check(sc["parameters"]["scale_p"] is None and "Fisher information too small" in reasons.get("scale_p", ""),
              f"10 Hz: scale_p null with its reason: {sc['parameters']}, {reasons}")
        check(sc["parameters"]["scale_r"] is not None, f"10 Hz: scale_r estimated: {sc['parameters']}")
        for k, v in sc["parameters"].items():
            if v is not None:
                check(sc["uncertainty"][k] <= 0.25 * 0.6, f"10 Hz: {k} reported with sigma {sc['uncertainty'][k]}")

    # At 10 Hz (the thesis's rate) a 3 Hz vibration pickup (0.05 rad/s on p and q) leaks into their third differences,
    # the noise estimate, so by its cost the residual looks like noise (the binary before issue 13's eighth part:
    # no_significant_discrepancy). Its spectrum does not: a peak far above the median (the nominal in-house record's
    # unresolved channels peak at 2-4 times it, a coherent oscillation at more than 100). The record is unexplained,
    # p and q listed as coherent, the band holding 3 Hz; the same record without the pickup is not.
    nominal10 = os.path.join(tmp, "nominal_10hz.csv")
    subprocess.run([WRITER, nominal10, "none", "r50", "7", "10", "24"], check=True)
    n10 = json.loads(run("validate", "--data", nominal10, "--json").stdout)
    check(n10["verdict"] == "no_significant_discrepancy" and not n10["residual"]["coherent"],
          f"10 Hz nominal record: verdict {n10['verdict']}, coherent {n10['residual']['coherent']}")
    v10 = json.loads(run("validate", "--data", vibrate(nominal10, os.path.join(tmp, "vibration_10hz.csv"), ["p", "q"]),
                         "--json").stdout)
    coherent = {c["channel"]: c for c in v10["residual"]["coherent"]}
    lo, hi = v10["residual"]["band_hz"]
    check(v10["verdict"] == "unexplained" and {"p", "q"} <= set(coherent) and lo <= 3.0 <= hi,
          f"10 Hz vibration: verdict {v10['verdict']}, coherent {v10['residual']['coherent']}, band {lo}-{hi} Hz")
    check(all(abs(c["peak_hz"] - 3.0) <= 0.2 for c in coherent.values()),
          f"10 Hz vibration: coherent peaks {[(c['channel'], c['peak_hz']) for c in coherent.values()]} within one "
          f"0.195 Hz bin of 3 Hz")

    # A misfit in one channel does not make what is found in the others tentative: the damper record (yaw) with the
    # vibration on p alone stays unexplained in p, and the damper, which explains r, is a finding within 20 %.
    w = json.loads(run("validate", "--data", vib_p_path, "--json").stdout)
    check(w["verdict"] == "unexplained" and "p" in w.get("misfit_channels", []),
          f"vibration on p: verdict {w['verdict']}, misfit channels {w.get('misfit_channels')}")
    check_rule(w, "vibration on p")
    check_stop(w, "vibration on p")
    damper = [f for f in w["findings"] if f["effect"] == "yaw_damper"]
    check(len(damper) == 1 and abs(damper[0]["parameters"]["gain_rad_per_rad_s"] - gain_truth) < 0.2 * gain_truth,
          f"vibration on p: damper a finding within 20 %: {[(f['effect'], f['parameters']) for f in w['findings']]}, "
          f"tentative {[f['effect'] for f in w.get('tentative_findings', [])]}")
    second = json.loads(run("validate", "--data", two, "--params", extended, "--json").stdout)
    check(second["verdict"] == "no_significant_discrepancy",
          f"validate --params extended: {second['verdict']} {[f['effect'] for f in second['findings']]}")
    ratio = second["baseline"]["cost"] / first["final"]["cost"]
    print(f"re-validation: first final cost {first['final']['cost']:.4f}, second baseline "
          f"{second['baseline']['cost']:.4f}, ratio {ratio:.4f}, verdict {second['verdict']}")
    # 10 %: the same plant replays the same record; only the file's rounding (17 digits) may differ.
    check(abs(ratio - 1) < 0.10, f"second baseline within 10 % of the first final cost: ratio {ratio}")

    # `simulate --params extended_params.toml` flies the found delay: the pitch rate answers a b1 doublet later by
    # delay_b1_s than with r50 (the commands are the CSV's controls). Tolerance 0.02 s: the onset is seen at the
    # 0.01 s step, and the delay line interpolates between the two samples around t - T_d.
    def onset(params):
        path = os.path.join(tmp, "sim.csv")
        r = run("simulate", "--params", params, "--duration", "3", "--input", "doublet:b1:0.02:1.0:0.5", "--csv", path)
        check(r.returncode == 0, f"simulate --params {params}: {r.stderr}")
        rows = list(csv.DictReader(open(path)))
        q0 = float(rows[0]["q"])
        for row in rows:
            if float(row["t"]) >= 1.0 and abs(float(row["q"]) - q0) > 1e-4:
                return float(row["t"])
        return float("nan")
    shift = onset(extended) - onset("r50")
    print(f"simulate: pitch-rate onset later by {shift:.3f} s with the extended file (found delay_b1_s "
          f"{found_b1:.3f} s)")
    check(abs(shift - found_b1) < 0.02, f"simulate flies the found delay: shift {shift}")

    # A plant with turbulence cannot be replayed against a record: refused with file: key: reason, exit 2.
    turbulent = os.path.join(tmp, "turbulent.toml")
    with open(turbulent, "w") as fh:
        fh.write("[wind.turbulence]\nenabled = true\n")
    r = run("validate", "--data", two, "--params", turbulent)
    check(r.returncode == 2, f"turbulence refused with exit 2, got {r.returncode}")
    check(f"{turbulent}: wind.turbulence.enabled: " in r.stderr, f"file: key: reason in {r.stderr.strip()}")

    # The thesis's avionics box: a payload in a record of r50-avionics against r50.
    out = json.loads(run("validate", "--data", av, "--json", "--suggest-test").stdout)
    check(out["findings"] and out["findings"][0]["effect"] == "payload", "avionics box named payload")
    # --suggest-test: one input per alternative listed (of a finding or a tentative one), each one simulate accepts.
    alternatives = [a for k in ("findings", "tentative_findings") for f in out[k] for a in f["alternatives"]]
    check(out["suggested_inputs"] == [a["separating_input"] for a in alternatives], "suggested inputs are the alternatives'")
    for a in alternatives:
        check(a["reason"] in ("bic", "common_scale"), f"alternative {a['effect']}: reason {a['reason']}")
        check(a["reason"] != "bic" or min(a["delta_bic"], a["delta_bic_effective"]) < 10,
              f"alternative {a['effect']} within delta BIC 10 (or 10 over the effective residuals)")
        check(a["separation_sigma"] > 0, f"alternative {a['effect']}: a separating input")
        sim = run("simulate", "--params", "r50", "--input", a["separating_input"], "--duration", "3")
        check(sim.returncode == 0, f"simulate --input {a['separating_input']}: {sim.stderr}")
    text = run("validate", "--data", av, "--suggest-test").stdout
    check(("--input doublet:" in text) == bool(alternatives) and (bool(alternatives) or "no alternative" in text),
          "--suggest-test prints the --input lines")
    # --compare: the record replayed with each explanation of an earlier validation (here its own), fitting nothing.
    earlier = os.path.join(tmp, "avionics_validation.json")
    with open(earlier, "w") as fh:
        json.dump(out, fh)
    cmp = json.loads(run("validate", "--data", av, "--json", "--compare", earlier).stdout)["comparison"]
    expected = ["none"]
    for k in ("findings", "tentative_findings"):
        for f in out[k]:
            if f["effect"] in ("sensor_bias", "sensor_scale", "sensor_filter"):
                continue  # estimated from the test flight's own kinematics
            for name in [f["effect"]] + [a["effect"] for a in f["alternatives"]]:
                if name not in expected:
                    expected.append(name)
    names = [e["name"] for e in cmp["explanations"]]
    check(names == expected, f"--compare replays the base and every explanation once: {names} vs {expected}")
    # The base replayed by --compare is validate's baseline: the same sensor side, the same replay (to rounding).
    base_costs = {c["channel"]: c["cost_before"] for c in out["baseline"]["channels"]}
    none = cmp["explanations"][0]["channels"]
    check(all(abs(none[c] - v) <= 1e-9 * max(1.0, v) for c, v in base_costs.items()),
          f"--compare's base costs are validate's baseline: {none} vs {base_costs}")
    read_costs = {e["name"]: e["cost_read"] for e in cmp["explanations"]}
    check(cmp["best"] != "none" and read_costs[cmp["best"]] == min(v for k, v in read_costs.items() if k != "none"),
          f"--compare names the explanation of lowest cost in the channels read: {cmp['best']} of {read_costs}")
    # The evidence for the best over the next: sum over the channels read of n / tau ln(J_next / J_best).
    others = sorted((e for e in cmp["explanations"] if e["name"] not in ("none", cmp["best"])), key=lambda e: e["cost_read"])
    if others:
        b = next(e for e in cmp["explanations"] if e["name"] == cmp["best"])
        ev = sum(b["effective_samples"][c] * math.log(others[0]["channels"][c] / b["channels"][c])
                 for c in cmp["read_channels"])
        check(abs(cmp["evidence"] - ev) <= 1e-6 * max(1.0, abs(ev)) and cmp["decisive"] == (ev >= 10),
              f"--compare's evidence {cmp['evidence']} is sum n/tau ln(J_next/J_best) = {ev}")
        check(all(v > 0 for v in b["effective_samples"].values()), "effective samples are positive")
    for bad, why in (('{"findings": 3}', ": findings: not an array"),
                     ('{"findings": [{"effect": "payload", "parameters": {"mass_kg": "heavy"}}]}',
                      ": findings[0].parameters.mass_kg: not a number or null"),
                     ('{"findings": [{"effect": "payload", "parameters": {"mass_lb": 3}}]}', "mass_lb: no effect"),
                     ('{"findings": []}', ": no finding, tentative finding or alternative to compare"),
                     ("not json", ": not JSON")):
        path = os.path.join(tmp, "bad_earlier.json")
        with open(path, "w") as fh:
            fh.write(bad)
        r = run("validate", "--data", av, "--compare", path)
        check(r.returncode == 2 and path in r.stderr and why in r.stderr,
              f"--compare {bad}: exit 2 with file and reason, got {r.returncode}: {r.stderr.strip()}")
    r = run("validate", "--data", av, "--compare", earlier, "--suggest-test")
    check(r.returncode == 2 and "--compare" in r.stderr, "--compare refuses --suggest-test (exit 2)")
    params = run("params", "--params", os.path.join(report, "extended_params.toml"))
    check(params.returncode == 0, "params reads the extended file")

    # Bad records: exit 2 with file:line:column and the reason.
    lines = open(rec).read().splitlines()
    header_at = next(i for i, l in enumerate(lines) if l.startswith("t,"))
    cases = {
        "missing": (["t,coll_mr,b1,a1,p,q,r"] + ["0,0,0,0,0,0,0"], ":1: missing input column 'coll_tr'"),
        "nan": (lines[: header_at + 3] + [",".join(lines[header_at + 3].split(",")[:5] + ["nan"]
                                                   + lines[header_at + 3].split(",")[6:])] + lines[header_at + 4:],
                f":{header_at + 4}:6: value is not finite"),
        "backwards": (lines[: header_at + 3] + [lines[header_at + 1]] + lines[header_at + 3:], "time does not increase"),
    }
    for name, (content, expect) in cases.items():
        path = os.path.join(tmp, name + ".csv")
        with open(path, "w") as fh:
            fh.write("\n".join(content) + "\n")
        r = run("validate", "--data", path)
        check(r.returncode == 2, f"{name}: exit 2, got {r.returncode}")
        check(path in r.stderr, f"{name}: error names the file: {r.stderr.strip()}")
        if expect:
            check(expect in r.stderr, f"{name}: '{expect}' in {r.stderr.strip()}")
    # Too short and unexcited records are not identifiable (exit 0, clear verdict).
    short = os.path.join(tmp, "short.csv")
    with open(short, "w") as fh:
        fh.write("\n".join(lines[: header_at + 150]) + "\n")
    out = json.loads(run("validate", "--data", short, "--json").stdout)
    check(out["verdict"] == "not_identifiable", f"short record: {out['verdict']}")
    check(out["findings"] == [], "short record: no findings")
    still = os.path.join(tmp, "still.csv")
    rows = lines[header_at + 1:]
    first = rows[0].split(",")
    with open(still, "w") as fh:
        fh.write(lines[header_at] + "\n")
        for row in rows:
            f_ = row.split(",")
            fh.write(",".join([f_[0]] + first[1:5] + f_[5:]) + "\n")
    out = json.loads(run("validate", "--data", still, "--json").stdout)
    check(out["verdict"] == "not_identifiable", f"unexcited record: {out['verdict']}")
    check(not run("validate", "--data", os.path.join(tmp, "absent.csv")).returncode == 0, "absent file fails")
    # Options that would change nothing are refused.
    for opt in (["--plot", os.path.join(tmp, "x.png")], ["--terrain", "builtin:flat"], ["--bare"]):
        r = run("validate", "--data", rec, *opt)
        check(r.returncode == 2 and opt[0] in r.stderr, f"{opt[0]} refused with exit 2: {r.returncode} {r.stderr.strip()}")
    pool.shutdown()
    check(not ahead, f"every validation started ahead was used: {list(ahead)}")

print("validate_cli_test:", "FAILED" if failures else "ok", len(failures))
sys.exit(1 if failures else 0)

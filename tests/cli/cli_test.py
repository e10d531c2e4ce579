#!/usr/bin/python3
"""The helisim command end to end: JSON contracts of the issue, exit statuses, bad input (exit 2, nothing written).

Usage: /usr/bin/python3 tests/cli/cli_test.py PATH_TO_HELISIM
"""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

TOOL = sys.argv[1]
RESULTS = []


def run(*args):
    return subprocess.run([TOOL, *args], capture_output=True, text=True, timeout=120)


def check(name, condition, detail=""):
    RESULTS.append(bool(condition))
    print(("PASS " if condition else "FAIL ") + name + ("" if condition else f": {detail}"))


def main():
    tmp = tempfile.mkdtemp(prefix="helisim-cli-")

    r = run("trim", "--json")
    j = json.loads(r.stdout)
    check("trim exit 0", r.returncode == 0, r.stderr)
    check("trim contract", j["converged"] is True and isinstance(j["residual"], float)
          and all(k in j["state"] for k in "u v w p q r phi theta psi".split())
          and set(j["controls"]) == {"coll_mr", "b1", "a1", "coll_tr"}, j)

    r_si, r_en = json.loads(run("trim", "--json", "--speed", "6.096").stdout), \
        json.loads(run("trim", "--json", "--speed", "20", "--units", "english").stdout)
    check("--units english is the same trim in ft/s", abs(r_en["state"]["u"] - r_si["state"]["u"] / 0.3048) < 1e-6
          and abs(r_en["controls"]["b1"] - r_si["controls"]["b1"]) < 1e-9, (r_si["state"]["u"], r_en["state"]["u"]))

    r = run("linearize", "--json")
    j = json.loads(r.stdout)
    names = ["u", "w", "q", "theta", "beta_c_cr", "v", "p", "phi", "r", "beta_s_cr"]
    check("linearize contract", j["states"] == names and j["inputs"] == ["coll_mr", "b1", "a1", "coll_tr"]
          and len(j["F"]) == 10 and all(len(row) == 10 for row in j["F"]) and len(j["G"]) == 10
          and all(len(row) == 4 for row in j["G"])
          and all(set(m) == {"re", "im", "damping", "freq", "name"} for m in j["modes"]) and len(j["modes"]) == 10, j)
    j8 = json.loads(run("linearize", "--json", "--no-control-rotor").stdout)
    check("--no-control-rotor drops the control-rotor states", j8["states"] == [n for n in names if "beta" not in n])
    j12 = json.loads(run("linearize", "--json", "--flapping", "first-order").stdout)
    check("--flapping first-order adds the TPP states", j12["states"] == names + ["a1s", "b1s"])

    r = run("bode", "--input", "a1", "--output", "p", "--delay", "0.1", "--json", "--points", "50")
    j = json.loads(r.stdout)
    check("bode contract", r.returncode == 0 and len(j["freq_rad_s"]) == 50 == len(j["gain_db"]) == len(j["phase_deg"]))

    path = os.path.join(tmp, "doublet.csv")
    r = run("simulate", "--duration", "20", "--input", "doublet:a1:0.02:2.0:1.0", "--csv", path)
    rows = list(csv.reader(open(path))) if os.path.exists(path) else [[]]
    check("simulate CSV columns", rows[0] == "t coll_mr b1 a1 coll_tr u v w p q r phi theta psi".split(), rows[0])
    check("simulate 100 Hz rows", len(rows) == 1 + 2001, len(rows))
    a1 = [float(x[3]) for x in rows[1:]]
    check("doublet in the record", abs(max(a1) - min(a1) - 0.04) < 1e-9, (max(a1), min(a1)))
    r = run("simulate", "--duration", "5", "--input", "doublet:b1:0.02:1:1", "--json")
    j = json.loads(r.stdout)
    check("simulate JSON summary", r.returncode == 0 and j["steps"] == 500 and "final_state" in j
          and j["peak_excursion"]["q"] > 0, j)
    lin = json.loads(run("simulate", "--duration", "1", "--input", "doublet:b1:0.005:0.1:0.2", "--json", "--linear").stdout)
    nl = json.loads(run("simulate", "--duration", "1", "--input", "doublet:b1:0.005:0.1:0.2", "--json").stdout)
    check("--linear beside nonlinear", abs(lin["peak_excursion"]["q"] - nl["peak_excursion"]["q"])
          < 0.05 * nl["peak_excursion"]["q"], (lin["peak_excursion"]["q"], nl["peak_excursion"]["q"]))

    inputs = os.path.join(tmp, "inputs.csv")
    with open(inputs, "w") as f:
        f.write("t,coll_mr,b1,a1,coll_tr\n0,0,0,0,0\n1,0,0.01,0,0\n2,0,0,0,0\n")
    r = run("simulate", "--duration", "3", "--input-file", inputs, "--json")
    check("input file of deviations", r.returncode == 0 and json.loads(r.stdout)["peak_excursion"]["q"] > 0, r.stderr)

    # Bad input: exit status 2, a message naming the file, line and key, and no output written.
    bad = os.path.join(tmp, "bad.toml")
    with open(bad, "w") as f:
        f.write("WT = 97.85\n\nE_MRR = 0.1\n")
    r = run("trim", "--params", bad)
    check("unknown key: exit 2, file:line: key", r.returncode == 2 and f"{bad}:3: E_MRR:" in r.stderr, r.stderr)
    with open(bad, "w") as f:
        f.write("IX = nan\n")
    r = run("linearize", "--params", bad)
    check("NaN parameter: exit 2", r.returncode == 2 and "IX" in r.stderr and "not finite" in r.stderr, r.stderr)
    with open(bad, "w") as f:
        f.write("WT = 97.85\n[sensors.gyro]\nlatency_s = -1\n")
    r = run("run", "--params", bad, "--duration", "1", "--out", os.path.join(tmp, "never.h5"))
    check("bad [sensors] table: helisim run exits 2 with file:line: key", r.returncode == 2
          and f"{bad}:3: sensors.gyro.latency_s:" in r.stderr and not os.path.exists(os.path.join(tmp, "never.h5")),
          (r.returncode, r.stderr))
    r = run("trim", "--params", os.path.join(tmp, "missing.toml"))
    check("missing file: exit 2", r.returncode == 2 and "cannot be read" in r.stderr, r.stderr)
    for args, what in [(["trim", "--set", "E_MR=abc"], "not a number"), (["trim", "--set", "WT=nan"], "not finite"),
                       (["trim", "--set", "NOPE=1"], "unknown parameter"),
                       (["trim", "--set", "WT=1500"], "no trim"),
                       (["trim", "--climb", "200"], "envelope"),
                       (["trim", "--units", "imperial"], "imperial"),
                       (["bode", "--output", "zz"], "unknown output"),
                       (["simulate", "--input", "doublet:a1:nan:1:1"], "not a finite number"),
                       (["simulate", "--input", "doublet:x9:0.1:1:1"], "unknown input channel")]:
        r = run(*args)
        check(f"{' '.join(args)}: exit 2", r.returncode == 2 and what in (r.stderr + r.stdout), (r.returncode, r.stderr))
    out = os.path.join(tmp, "never.csv")
    with open(inputs, "w") as f:
        f.write("t,coll_mr,b1,a1,coll_tr\n0,0,0,0,0\n1,0,nan,0,0\n")
    r = run("simulate", "--input-file", inputs, "--csv", out)
    check("NaN input file: exit 2, no CSV written", r.returncode == 2 and not os.path.exists(out) and ":3:" in r.stderr,
          r.stderr)
    with open(inputs, "w") as f:
        f.write("0,0,0,0,0\n1,0,0,0,0\n0.5,0,0,0,0\n")
    r = run("simulate", "--input-file", inputs)
    check("non-monotonic input file: exit 2", r.returncode == 2 and "time must increase" in r.stderr, r.stderr)

    params = run("params", "--params", "r50-avionics")
    with open(bad, "w") as f:
        f.write(params.stdout)
    a = json.loads(run("trim", "--json", "--params", bad).stdout)
    b = json.loads(run("trim", "--json", "--params", "r50-avionics").stdout)
    check("params output reads back as the same model", a["controls"] == b["controls"], (a["controls"], b["controls"]))

    j = json.loads(run("params", "--json", "--set", "E_MR=0.1").stdout)
    check("params --json", j["E_MR"] == {"value": 0.1, "unit": "ft"} and j["DIR"]["value"] == -1.0, j.get("E_MR"))

    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

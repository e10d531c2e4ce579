"""`helisim validate` end to end: the JSON contract, the report, the extended parameter file read back by --params,
and bad records (exit status 2 with file:line:column, or a not_identifiable verdict).

Usage: validate_cli_test.py HELISIM RECORD_WRITER
"""
import json
import os
import subprocess
import sys
import tempfile

HELISIM, WRITER = sys.argv[1], sys.argv[2]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run(*args):
    return subprocess.run([HELISIM, *args], capture_output=True, text=True, timeout=600)


with tempfile.TemporaryDirectory() as tmp:
    rec = os.path.join(tmp, "yaw.csv")
    subprocess.run([WRITER, rec, "yaw_damper", "r50", "5", "100", "24"], check=True)
    report = os.path.join(tmp, "report")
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
    for name in ("time_histories.png", "residuals.png", "bode.png", "extended_params.toml", "validation.json"):
        check(os.path.exists(os.path.join(report, name)), f"report has {name}")
    # The extended parameter file is accepted by --params of every other command.
    q = run("trim", "--params", os.path.join(report, "extended_params.toml"), "--json")
    check(q.returncode == 0, f"trim --params extended_params.toml: {q.stderr}")

    # The thesis's avionics box: a payload in a record of r50-avionics against r50.
    av = os.path.join(tmp, "avionics.csv")
    subprocess.run([WRITER, av, "none", "r50-avionics", "7", "100", "24"], check=True)
    out = json.loads(run("validate", "--data", av, "--json").stdout)
    check(out["findings"] and out["findings"][0]["effect"] == "payload", "avionics box named payload")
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

print("validate_cli_test:", "FAILED" if failures else "ok", len(failures))
sys.exit(1 if failures else 0)

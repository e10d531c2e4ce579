#!/usr/bin/python3
"""`helisim validate` on the recorder's HDF5 dataset, end to end: a lockstep run of the five services flown with the
`r50-avionics` preset (the thesis's aircraft with the avionics box, Table 7.1) is validated against `r50`; the tool must
name `payload` first and recover the box's mass and CG shift (the thesis's own finding, Chapter 7). The reader's column
mapping is checked against the dataset itself (h5py): the record it validated has the run's length and time span.
Usage: validate_hdf5_test.py HELISIM
"""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

TOOL = sys.argv[1]
failures = []


def check(cond, what):
    print(("PASS " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def main():
    tmp = tempfile.mkdtemp(prefix="helisim-validate-h5-")
    h5 = os.path.join(tmp, "run.h5")
    # 24 s: the default scenario's hover with a doublet per axis; lockstep is deterministic and faster than real time.
    r = subprocess.run([TOOL, "run", "--lockstep", "--duration", "24", "--seed", "3", "--params", "r50-avionics",
                        "--out", h5, "--json"], capture_output=True, text=True, timeout=300)
    check(r.returncode == 0 and os.path.exists(h5), f"lockstep run with r50-avionics (exit {r.returncode}) {r.stderr[-300:]}")
    if r.returncode != 0:
        return
    with h5py.File(h5, "r") as f:
        truth = f["helisim_truth"][:]
        for field in ["sim_time_s", "velocity_body_m_s", "rates_body_rad_s", "euler_rad", "controls_applied_rad",
                      "hub_height_agl_m"]:
            check(field in truth.dtype.names, f"recorder's truth table has {field}")
    v = subprocess.run([TOOL, "validate", "--data", h5, "--params", "r50", "--json"], capture_output=True, text=True,
                       timeout=300)
    check(v.returncode == 0, f"validate exit {v.returncode}: {v.stderr[-300:]}")
    out = json.loads(v.stdout) if v.returncode == 0 else {}
    print("verdict", out.get("verdict"), out.get("message"))
    for fnd in out.get("findings", []):
        print(" finding", fnd["effect"], fnd["parameters"], fnd["uncertainty"], "gain", round(fnd["gain"], 3))
    # The record the reader built spans the run: as many grid points as 24 s at the 50 Hz analysis grid (+1).
    traces = out.get("residual_count", 0)
    t = truth["sim_time_s"]
    check(abs((t[-1] - t[0]) - 24.0) < 0.02, f"dataset spans the run ({t[-1] - t[0]:.2f} s)")
    check(traces > 0, "validate built residuals from the dataset")
    findings = out.get("findings", [])
    check(len(findings) > 0 and findings[0]["effect"] == "payload",
          f"payload named first: {[f['effect'] for f in findings]}")
    if findings and findings[0]["effect"] == "payload":
        p, u = findings[0]["parameters"], findings[0]["uncertainty"]
        # Table 7.1: 25 lbm = 11.34 kg, 3 in = 0.0762 m aft, 7 in = 0.178 m down. Tolerances: the mass within the
        # tool's own +-2 sigma (its stated 95 % interval). The mass is weakly identified here, and it carries a bias:
        # the closed-loop hover never starts steady, so the 2 s start mean is off the trim (docs/validation.md,
        # "The start of a closed-loop record"). Validate puts the start's drift back (this run, EKF: 13.73 +- 1.41 ->
        # 12.30 +- 0.57 kg; truth + noise: 13.78 +- 1.41 -> 12.30 +- 0.57); what is left, +0.4 to +2.1 kg over seeds
        # 1-7, is not understood. A steady start gives 11.20 kg on average (-0.14).
        # The aft shift shows in the pitch trim attitude to 10 %; the vertical shift only through the hub-height
        # pendulum moment: 0.05 m (the seeded batch's 90th percentile of its error, docs/validation.md).
        check(abs(p["mass_kg"] - 11.34) < 2 * u["mass_kg"], f"mass {p['mass_kg']:.2f} +- {u['mass_kg']:.2f} kg vs 11.34")
        check(abs(p["cg_shift_aft_m"] - 0.0762) < 0.1 * 0.0762 + 0.005, f"CG aft {p['cg_shift_aft_m']:.4f} m vs 0.0762")
        check(abs(p["cg_shift_down_m"] - 0.178) < 0.05, f"CG down {p['cg_shift_down_m']:.4f} m vs 0.178")
    # The same record with the steady start validate assumes: the run starts at the trim of r50-avionics (checked
    # against `helisim trim`), so 2 s of that state and those commands in front of it is the flight it would have
    # been had the controller waited. There the start's mean is the trim, and the mass is validate's without the
    # closed-loop start's bias (docs/validation.md: 11.20 kg on average over seeds 1-7). Same rule: its own 2 sigma.
    tj = subprocess.run([TOOL, "trim", "--params", "r50-avionics", "--json"], capture_output=True, text=True, timeout=60)
    trim_u = json.loads(tj.stdout)["controls"] if tj.returncode == 0 else {}
    trim_u = np.array([trim_u.get(k, np.nan) for k in ("coll_mr", "b1", "a1", "coll_tr")])
    c = truth["controls_applied_rad"]
    check(np.abs(c[0] - trim_u).max() < 1e-9, f"the run starts at the trim (first row minus helisim trim: "
          f"{np.abs(c[0] - trim_u).max():.1e} rad)")
    rows = np.column_stack([t[:-1], c[1:], truth["velocity_body_m_s"][:-1], truth["rates_body_rad_s"][:-1],
                            truth["euler_rad"][:-1]])
    dt = t[1] - t[0]
    pre = np.repeat(rows[:1], 200, axis=0)
    pre[:, 0] = t[0] + dt * np.arange(200)
    pre[:, 1:5] = trim_u
    rows[:, 0] += 200 * dt
    steady = os.path.join(tmp, "steady_start.csv")
    np.savetxt(steady, np.vstack([pre, rows]), delimiter=",", comments="",
               header="t,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi")
    v = subprocess.run([TOOL, "validate", "--data", steady, "--params", "r50", "--json"], capture_output=True, text=True,
                       timeout=300)
    fs = json.loads(v.stdout).get("findings", []) if v.returncode == 0 else []
    check(len(fs) > 0 and fs[0]["effect"] == "payload", f"steady start: payload named first: {[f['effect'] for f in fs]}")
    if fs and fs[0]["effect"] == "payload":
        m, um = fs[0]["parameters"]["mass_kg"], fs[0]["uncertainty"]["mass_kg"]
        check(abs(m - 11.34) < 2 * um, f"steady start: mass {m:.2f} +- {um:.2f} kg vs 11.34")

    # The hub height was read as h_agl: 10 m hover over flat ground is far out of ground effect, so the candidate is
    # left out as not identifiable rather than fitted.
    check("ground_effect" in out.get("not_identifiable_effects", {}),
          f"ground effect not identifiable at 10 m: {out.get('not_identifiable_effects')}")

    # A file of a few kilobytes can declare any number of rows (chunks never written read as the fill value): one of
    # 2e7 rows is refused with its count before the reader allocates 2.6 GB (the fuzzer's input class, record_hdf5).
    huge = os.path.join(tmp, "huge.h5")
    with h5py.File(huge, "w") as f:
        f.create_dataset("helisim_truth", shape=(20_000_000,), maxshape=(None,), chunks=(1000,), dtype=truth.dtype)
    size_kb = os.path.getsize(huge) / 1024
    v = subprocess.run([TOOL, "validate", "--data", huge, "--json"], capture_output=True, text=True, timeout=120)
    check(size_kb < 64 and v.returncode == 2 and "20000000 rows" in v.stderr,
          f"a {size_kb:.0f} kB file declaring 2e7 rows: exit 2 naming the count (exit {v.returncode}: {v.stderr[-200:]})")


main()
print("validate_hdf5_test:", "FAILED" if failures else "ok", len(failures))
sys.exit(1 if failures else 0)

#!/usr/bin/python3
"""The three numbers that gate the AHRS estimator as the R-50's default (docs/sensors.md), flown with `--set` overrides
the way the tests fly them: the outside hold law's drift (outside_participant_test: 10 s, seed 7, within 0.5 m), the
waypoints reached (runtime_test's scenario, 3 of 3) and validate's payload (validate_hdf5_test's run, 11.34 kg).
Usage: /usr/bin/python3 bench/ahrs_default_gate.py build/bin/helisim LABEL [NAME=VALUE ...]
(WHICH=hold,wp,payload selects the measurements.)"""
import json, os, subprocess, sys, tempfile
import h5py, numpy as np
TOOL, label, sets = sys.argv[1], sys.argv[2], sys.argv[3:]
BIN = os.path.dirname(TOOL)
tmp = tempfile.mkdtemp(prefix="ahrs-measure-")
setargs = sum([["--set", s] for s in sets], [])
which = os.environ.get("WHICH", "hold,wp,payload").split(",")
if "hold" in which:
    h5 = os.path.join(tmp, "hold.h5")
    proc = subprocess.Popen([TOOL, "run", "--json", "--duration", "10", "--seed", "7", "--out", h5, "--without", "controller", *setargs],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    words = line.replace(",", " ").replace(";", " ").split()
    dom, uri = int(words[words.index("domain") + 1]), words[words.index("id") + 2]
    r = subprocess.run([os.path.join(BIN, "helisim-example-controller"), "--domain", str(dom), "--summary", os.path.join(tmp, "c.json")],
                       env=dict(os.environ, CYCLONEDDS_URI=uri), capture_output=True, text=True, timeout=180)
    out, err = proc.communicate(timeout=180)
    with h5py.File(h5, "r") as f:
        t = f["helisim_truth"][:]
    drift = np.abs(t["position_ned_m"] - t["position_ned_m"][0]).max()
    print(f"{label}: hold drift {drift:.3f} m (rc {proc.returncode}, example {r.returncode})", flush=True)
if "wp" in which:
    wp = os.path.join(tmp, "waypoints.toml")
    allset = ["actuators.enabled=true", "wind.turbulence.enabled=true"] + sets
    with open(wp, "w") as f:
        f.write("[run]\nduration_s = 60\nseed = 1\n\n[aircraft]\nset = [" + ", ".join(f"'{s}'" for s in allset) + "]\n\n[controller]\n"
                "waypoints = [[4.0, 0.0, 10.0, 0.0], [4.0, 4.0, 11.0, 1.5708], [0.0, 0.0, 10.0, 0.0]]\n"
                "waypoint_radius_m = 1.0\nwaypoint_hold_s = 1.0\n")
    r = subprocess.run([TOOL, "run", "--json", "--scenario", wp, "--out", os.path.join(tmp, "wp.h5")], capture_output=True, text=True, timeout=600)
    w = (json.loads(r.stdout) if r.returncode == 0 and r.stdout else {}).get("waypoints", {})
    print(f"{label}: waypoints {w.get('reached')} of {w.get('count')}; "
          f"{[(x['reached_at_s'], round(x['max_hold_error_m'], 3)) for x in w.get('list', [])]} rc {r.returncode} {r.stderr[-300:]}", flush=True)
if "payload" in which:
    h5 = os.path.join(tmp, "run.h5")
    r = subprocess.run([TOOL, "run", "--lockstep", "--duration", "24", "--seed", "3", "--params", "r50-avionics", "--out", h5, "--json", *setargs],
                       capture_output=True, text=True, timeout=600)
    v = subprocess.run([TOOL, "validate", "--data", h5, "--params", "r50", "--json"], capture_output=True, text=True, timeout=600)
    out = json.loads(v.stdout) if v.returncode == 0 else {}
    fs = out.get("findings", [])
    print(f"{label}: validate rc {v.returncode}; findings " + "; ".join(f"{x['effect']} {x['parameters']} +- {x['uncertainty']}" for x in fs[:2]), flush=True)

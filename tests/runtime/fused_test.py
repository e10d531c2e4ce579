#!/usr/bin/python3
"""`helisim run --executor fused` against the distributed run (`--executor dds`).

Checks: for the same scenario and seed the two executors write the same tables (names, columns, types) and the same
root attributes but the run id; truth, sensors, ranging, actuators, environment and frame clock are equal bit for bit
in every column but receive_wall_time_s (a wall clock), and frame_done has the same (frame, service) rows. Two
scenarios: the default hover with doublets, and the NN controller with turbulence and servos over hills. Another seed
gives another truth (the comparison sees a difference). Options the fused executor cannot honour exit 2 naming it.
Usage: /usr/bin/python3 tests/runtime/fused_test.py PATH_TO_HELISIM
"""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

TOOL = sys.argv[1]
RESULTS = []
BIT_FOR_BIT = ["helisim_truth", "helisim_sensors", "helisim_ranging", "helisim_actuators", "helisim_environment",
               "helisim_frame_clock"]


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def run(*args, timeout=180):
    return subprocess.run([TOOL, "run", "--json", *args], capture_output=True, text=True, timeout=timeout)


def differences(fused, dds):
    """What differs between two datasets: tables, columns, row counts, values (bytes), attributes."""
    found = []
    with h5py.File(fused, "r") as f, h5py.File(dds, "r") as d:
        if set(f) != set(d):
            return [f"tables {sorted(f)} vs {sorted(d)}"]
        for name in d:
            a, b = f[name][:], d[name][:]
            if a.dtype != b.dtype:
                found.append(f"{name}: dtype {a.dtype} vs {b.dtype}")
                continue
            if len(a) != len(b):
                found.append(f"{name}: {len(a)} rows vs {len(b)}")
                continue
            if name == "helisim_frame_done":  # one row per role and frame, in the order the recorder took them
                if sorted(zip(a["frame"], a["service"])) != sorted(zip(b["frame"], b["service"])):
                    found.append(f"{name}: other (frame, service) rows")
                continue
            for column in a.dtype.names:
                if column != "receive_wall_time_s" and a[column].tobytes() != b[column].tobytes():
                    found.append(f"{name}.{column}")
        for key in set(f.attrs) | set(d.attrs):
            if key != "run_id" and (key not in f.attrs or key not in d.attrs or str(f.attrs[key]) != str(d.attrs[key])):
                found.append(f"attribute {key}")
    return found


def main():
    tmp = tempfile.mkdtemp(prefix="helisim-fused-")
    scenarios = {
        "default": ["--duration", "5", "--seed", "7"],
        "nn-doublets over hills": ["--scenario", "builtin:nn-doublets", "--duration", "4", "--seed", "11",
                                   "--terrain", "builtin:hills"],
    }
    paths = {}
    for label, args in scenarios.items():
        for executor in ["fused", "dds"]:
            path = os.path.join(tmp, f"{label.split()[0]}-{executor}.h5")
            r = run(*args, "--executor", executor, "--out", path)
            s = json.loads(r.stdout) if r.stdout else {}
            check(f"{label}: {executor} run completes", r.returncode == 0 and s.get("ok") and s.get("dataset") == path,
                  (r.returncode, r.stderr[-400:]))
            paths[(label, executor)] = path
        with h5py.File(paths[(label, "dds")], "r") as d:
            present = all(name in d for name in BIT_FOR_BIT)
            frames = len(d["helisim_truth"]) if present else 0
        expected = int(round(float(args[args.index("--duration") + 1]) / 0.01)) + 1
        check(f"{label}: every table, every frame", present and frames == expected, frames)
        diff = differences(paths[(label, "fused")], paths[(label, "dds")])
        check(f"{label}: fused and dds record identical tables", not diff, diff)

    other = os.path.join(tmp, "other-seed.h5")
    r = run("--duration", "5", "--seed", "8", "--executor", "fused", "--out", other)
    diff = differences(other, paths[("default", "dds")]) if r.returncode == 0 else ["no run"]
    check("another seed: the comparison sees other truth and sensors",
          "helisim_truth.position_ned_m" in diff and "helisim_sensors.gyro_rad_s" in diff and "attribute seed" in diff,
          diff)

    for refused in (["--realtime"], ["--without", "controller"], ["--omit", "controller"], ["--shm"],
                    ["--domain", "5"], ["--restart", "1"], ["--frame-timeout", "3"], ["--join-timeout", "3"],
                    ["--flightgear", "127.0.0.1:5599"]):
        r = run("--duration", "1", "--executor", "fused", "--out", os.path.join(tmp, "refused.h5"), *refused)
        check(f"--executor fused {' '.join(refused)} is refused (exit 2)",
              r.returncode == 2 and "--executor fused" in r.stderr and not os.path.exists(os.path.join(tmp, "refused.h5")),
              (r.returncode, r.stderr[-300:]))
    r = run("--duration", "1", "--executor", "fused", "--omit", "recorder")
    s = json.loads(r.stdout) if r.stdout else {}
    check("--executor fused --omit recorder flies every frame and writes nothing",
          r.returncode == 0 and s.get("frames") == 101 and s.get("dataset") == "", (r.returncode, r.stderr[-300:]))
    r = run("--duration", "1", "--executor", "threads")
    check("--executor threads is refused (exit 2)", r.returncode == 2, r.returncode)

    print(f"{sum(RESULTS)} of {len(RESULTS)} checks passed")
    return 0 if all(RESULTS) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""One vehicle, flown the same everywhere (issue 12), end to end through the command line:

1. A parameter file's [actuators] delay changes `helisim simulate`: the pitch rate answers a b1 doublet later by the
   added delay (the response's onset, measured on the CSV), and the CSV is not the run without the file.
2. `simulate --scenario F --out A.h5` and `run --lockstep --scenario F --out B.h5` (the scenario's open-loop law: the
   plant's trim plus its inputs, in its wind and turbulence, over its terrain) record the same truth: every column of
   helisim_truth, every state, to 1e-9 (they share the plant, so in fact bit for bit).
3. What simulate cannot fly in a scenario is refused with file:line: key and exit 2; `--bare` flies the airframe
   alone (no ground effect at 1 m: the hover sinks).
Usage: plant_cli_test.py HELISIM
"""
import csv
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


def run(*args, timeout=300):
    return subprocess.run([TOOL, *args], capture_output=True, text=True, timeout=timeout)


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def onset_s(header, data, channel, start_s, threshold):
    """First time after start_s at which |channel - its value at start_s| exceeds threshold."""
    t, y = data[:, header.index("t")], data[:, header.index(channel)]
    y0 = y[np.searchsorted(t, start_s)]
    after = np.nonzero((t >= start_s) & (np.abs(y - y0) > threshold))[0]
    return t[after[0]] if after.size else float("inf")


def main():
    tmp = tempfile.mkdtemp(prefix="helisim-plant-cli-")

    # 1. The delay of the parameter file flies in simulate.
    def params_file(name, delay):
        path = os.path.join(tmp, name)
        with open(path, "w") as f:
            f.write(f'base = "r50"\n[actuators]\nenabled = true\n[actuators.b1]\ndelay_s = {delay}\n')
        return path

    doublet = ["--duration", "4", "--input", "doublet:b1:0.02:1:0.5"]
    outputs = {}
    for name, params in [("none", None), ("default", params_file("servo.toml", 0.03)),
                         ("delayed", params_file("delay.toml", 0.2))]:
        path = os.path.join(tmp, name + ".csv")
        r = run("simulate", *doublet, "--csv", path, *(["--params", params] if params else []))
        check(r.returncode == 0, f"simulate with {name}: exit {r.returncode} {r.stderr[-200:]}")
        outputs[name] = read_csv(path)
    header = outputs["none"][0]
    check(not np.array_equal(outputs["none"][1], outputs["delayed"][1]), "the [actuators] table changes simulate's CSV")
    # The commands are the same; the pitch rate's response starts later by the added delay (0.2 - 0.03 s). The onset
    # is taken where |q - q(1 s)| first exceeds 1e-4 rad/s, a few percent of the servo-lagged response's first step:
    # resolved to the 10 ms step, so +-0.011 s.
    shift = onset_s(header, outputs["delayed"][1], "q", 1.0, 1e-4) - onset_s(header, outputs["default"][1], "q", 1.0, 1e-4)
    check(abs(shift - 0.17) <= 0.011, f"the pitch rate answers 0.17 s later with delay_s = 0.2 (measured {shift:.3f} s)")
    check(np.array_equal(outputs["default"][1][:, 1:5], outputs["delayed"][1][:, 1:5]), "the commands are the same")

    # 2. simulate --scenario and run --lockstep record the same truth.
    scenario = os.path.join(tmp, "open_loop.toml")
    with open(scenario, "w") as f:
        f.write("""[run]
duration_s = 6
seed = 5
[aircraft]
set = ["actuators.enabled=true", "actuators.b1.delay_s=0.08", "actuators.yaw_damper.enabled=true"]
[initial]
altitude_m = 3.0
[inputs]
signals = ["doublet:b1:0.02:1:0.5", "doublet:a1:0.02:3:0.5", "doublet:coll_mr:0.01:4:0.5"]
[controller]
law = "open-loop"
[wind]
speed_20ft_m_s = 2.0
direction_from_rad = 0.7
[wind.turbulence]
enabled = true
[[wind.gusts]]
start_s = 2.0
length_m = 5.0
amplitude_ned_m_s = [0.5, 0.0, -0.3]
[terrain]
spec = "builtin:hills"
""")
    sim_h5, run_h5 = os.path.join(tmp, "simulate.h5"), os.path.join(tmp, "run.h5")
    r = run("simulate", "--scenario", scenario, "--out", sim_h5, "--json")
    check(r.returncode == 0, f"simulate --scenario: exit {r.returncode} {r.stderr[-300:]}")
    r = run("run", "--lockstep", "--scenario", scenario, "--out", run_h5, "--json")
    check(r.returncode == 0, f"run --lockstep --scenario: exit {r.returncode} {r.stderr[-300:]}")
    if os.path.exists(sim_h5) and os.path.exists(run_h5):
        a = h5py.File(sim_h5)["helisim_truth"][:]
        b = h5py.File(run_h5)["helisim_truth"][:]
        b = b[np.argsort(b["frame"], kind="stable")]
        check(len(a) == len(b) == 601, f"601 frames each ({len(a)}, {len(b)})")
        worst = {}
        for field in a.dtype.names:
            if field in ("receive_wall_time_s", "command_frame"):
                continue  # when the row arrived; the frame numbering of the command (a sentinel for the safe one)
            worst[field] = float(np.max(np.abs(a[field].astype(float) - b[field][:len(a)].astype(float))))
        print("largest difference per column:", worst)
        check(all(v <= 1e-9 for v in worst.values()), "every truth column equal to 1e-9")
        moved = np.ptp(a["position_ned_m"], axis=0)
        check(np.all(moved > 0.01), f"the flight moved (position spans {moved} m): the test compares a real flight")
        env = h5py.File(run_h5)["helisim_environment"][:]
        check(np.max(np.abs(env["gust_body_m_s"])) > 0.1, "the run flew the scenario's turbulence")

    # 3. Refusals and --bare.
    bad = os.path.join(tmp, "closed_loop.toml")
    with open(bad, "w") as f:
        f.write('[run]\nduration_s = 2\n\n[controller]\ndescend_to_m = 1.0\n')
    r = run("simulate", "--scenario", bad)
    check(r.returncode == 2 and f"{bad}:5: controller.descend_to_m:" in r.stderr, f"closed-loop key refused: {r.stderr}")
    with open(bad, "w") as f:
        f.write('[services]\nwithout = ["terrain"]\n')
    r = run("simulate", "--scenario", bad)
    check(r.returncode == 2 and f"{bad}:2: services.without:" in r.stderr, f"deployment key refused: {r.stderr}")
    j = {}
    for bare in (False, True):
        r = run("simulate", "--duration", "1", "--altitude", "1", "--json", *(["--bare"] if bare else []))
        j[bare] = json.loads(r.stdout) if r.returncode == 0 else {}
    # At 1 m the trim holds in ground effect; the bare airframe is trimmed out of it and flies the same 1 m as free air.
    check(j[False].get("ground_effect_ratio", 1) > 1.05 and j[True].get("ground_effect_ratio") == 1.0,
          f"ground effect at 1 m with the plant, none bare ({j[False].get('ground_effect_ratio')}, "
          f"{j[True].get('ground_effect_ratio')})")

    print(f"{len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

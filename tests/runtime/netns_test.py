#!/usr/bin/python3
"""The services on separate hosts: two Linux network namespaces joined by a veth link (deploy/lab/netns.sh), the
lab's Cyclone XML (deploy/lab/cyclonedds-lab.xml: a named interface, unicast peers, no multicast), each service
started in its namespace by `helisim run`'s per-service launch prefix. Host A runs the dynamics and the recorder,
host B the sensors, terrain and controller, so every frame crosses the link four times.

It passes the one-machine run's checks: a lockstep run completes with every frame in every service and in the
dataset, and records the same truth, bit for bit, as the one-machine run with the same seed; a real-time run holds
every frame with no command stale; a controller killed with SIGKILL on host B is restarted there and rejoins within
2 s. Needs root (CAP_NET_ADMIN and CAP_SYS_ADMIN, as `ip netns` does): without them it reports SKIP (exit 77).
Usage: /usr/bin/python3 tests/runtime/netns_test.py PATH_TO_HELISIM
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

TOOL = sys.argv[1]
ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
NETNS = os.path.join(ROOT, "deploy", "lab", "netns.sh")
LAB_XML = os.path.join(ROOT, "deploy", "lab", "cyclonedds-lab.xml")
RESULTS = []
SKIP = 77


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def scenario(path, host_a, host_b, mode, duration_s):
    with open(path, "w") as f:
        f.write(f'[run]\nduration_s = {duration_s}\nmode = "{mode}"\nseed = 5\n\n'
                f'[services]\nconfig = "{LAB_XML}"\n\n[services.launch]\n')
        for service, host in [("dynamics", host_a), ("recorder", host_a), ("sensors", host_b),
                              ("terrain", host_b), ("controller", host_b)]:
            f.write(f'{service} = ["nsenter", "--net=/run/netns/{host}"]\n')


def summary(stdout):
    try:
        return json.loads(stdout)
    except ValueError:
        return {}


def main():
    tag = str(os.getpid())
    host_a, host_b = f"hs{tag}a", f"hs{tag}b"
    up = subprocess.run(["bash", NETNS, "up", host_a, host_b], capture_output=True, text=True)
    if up.returncode != 0:
        subprocess.run(["bash", NETNS, "down", host_a, host_b], capture_output=True)
        print(f"SKIP: cannot create network namespaces here ({up.stderr.strip()[-200:]})")
        return SKIP
    try:
        tmp = tempfile.mkdtemp(prefix="helisim-netns-")
        lab = os.path.join(tmp, "lab.toml")
        scenario(lab, host_a, host_b, "lockstep", 10)
        r = subprocess.run([TOOL, "run", "--json", "--scenario", lab, "--out", os.path.join(tmp, "lab.h5")],
                           capture_output=True, text=True, timeout=180)
        s = summary(r.stdout)
        services = s.get("services", {})
        check("two hosts, lockstep: every service finishes every frame",
              r.returncode == 0 and len(services) == 5
              and all(v.get("exit_code") == 0 and v.get("frames_done", v.get("frames")) == 1001 for v in services.values()),
              (r.returncode, r.stderr[-400:], {k: v.get("frames_done", v.get("frames")) for k, v in services.items()}))
        r1 = subprocess.run([TOOL, "run", "--json", "--scenario", "builtin:hover", "--duration", "10", "--seed", "5",
                             "--out", os.path.join(tmp, "one.h5")], capture_output=True, text=True, timeout=180)
        s1 = summary(r1.stdout)
        same = False
        if s.get("dataset") and s1.get("dataset"):
            with h5py.File(s["dataset"], "r") as fa, h5py.File(s1["dataset"], "r") as fb:
                a, b = fa["helisim_truth"][:], fb["helisim_truth"][:]
            same = len(a) == 1001 and len(b) == 1001 and all(
                np.array_equal(a[n], b[n]) for n in a.dtype.names if n != "receive_wall_time_s")
        check("two hosts record the same truth, bit for bit, as one machine", same, (r1.returncode, r1.stderr[-300:]))

        # Real time across the link, with the controller on host B killed at 4 s and restarted there 1 s later.
        scenario(lab, host_a, host_b, "realtime", 12)
        proc = subprocess.Popen([TOOL, "run", "--json", "--scenario", lab, "--restart-delay", "1",
                                 "--out", os.path.join(tmp, "rt.h5")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        time.sleep(5.0)
        subprocess.run(["pkill", "-9", "-P", str(proc.pid), "-f", "helisim-controller"], capture_output=True)
        out, err = proc.communicate(timeout=120)
        s = summary(out)
        d = s.get("services", {}).get("dynamics", {})
        faults = s.get("faults", [])
        print(f"  real time across hosts: latency_us {s.get('latency_us')}, jitter_us {s.get('jitter_us')}, "
              f"deadline misses {s.get('deadline_misses')}, stale frames {d.get('stale_frames')}")
        check("two hosts, real time: every frame, the killed controller reported and restarted",
              proc.returncode == 0 and s.get("frames") == 1201 and len(faults) == 1
              and faults[0]["service"] == "controller" and faults[0]["exit_code"] == 128 + signal.SIGKILL,
              (proc.returncode, faults, err[-400:]))
        check("the restarted controller rejoins across the link within 2 s",
              bool(faults) and faults[0].get("restarted") and 0.0 <= faults[0].get("rejoined_after_s", -1) < 2.0, faults)
        # 1 s without commands is 100 frames; the stale limit takes 3 and rejoining up to 2 s more (200).
        check("stale commands only while the controller was down", 50 <= d.get("stale_frames", -1) <= 300, d)
    finally:
        subprocess.run(["bash", NETNS, "down", host_a, host_b], capture_output=True)
    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""The fault campaign (issue 16): three hosts in network namespaces, A (dynamics, recorder), B (sensors, terrain) and
C (controller), joined by helisim-netem-link (tools/netem_link: a user-space link of TUN devices, seeded, that
drops, delays with jitter and partitions; used in place of `tc netem`, which this kernel and CI may lack). Each fault
is flown in real time and in lockstep:
  none       the link with no impairment (the reference)
  loss       5 % of the packets of every host dropped
  delay      every packet of every host held 20 ms +- 10 ms (uniform), so that packets overtake each other
  delay-C    the same on the controller's host's packets only
  partition  every packet to or from the controller's host dropped for 200 ms
Real time: the vehicle keeps flying (every frame, a finite state, the hover height held), on the safe command when
commands go stale; the dynamics' counters, the recorder's runs of frames and the dataset count the same frames; the
recorder loses nothing that reached it (every frame a service published is in the dataset); the summary names the
frames the partition cost, and the recovery time after it is measured from the dataset. Lockstep: the run completes
with the truth of the fault-free run bit for bit, or stops with the fault named, within a bound (never hangs).
Prints the campaign's table (docs/faults.md). Needs root, /dev/net/tun and network namespaces: else SKIP (exit 77).
Usage: /usr/bin/python3 tests/runtime/fault_campaign_test.py PATH_TO_HELISIM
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

TOOL = os.path.abspath(sys.argv[1])
LINK = os.path.join(os.path.dirname(TOOL), "helisim-netem-link")
ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
LAB_XML = os.path.join(ROOT, "deploy", "lab", "cyclonedds-lab.xml")
SKIP = 77
SAFE = 9223372036854775807  # idl/vehicle_state.idl COMMAND_FRAME_SAFE
G = 9.80665
DT = 0.01
# Real time 5 s (was 8 s): the 200 ms partition starts mid-flight, at half the fault-free run's packets (frames
# ~220-240 of 501), and fresh commands must return within 1 s of its end, over 2 s before the run's.
RT_DURATION_S, LS_DURATION_S = 5.0, 3.0
PARTITION_MS = 200.0
RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"), flush=True)


FAULTS = {  # helisim-netem-link's options per fault (seeded: the same packets meet the same fate in every run)
    "none": [],
    "loss 5 %": ["--loss", "0.05"],
    "delay 20+-10 ms": ["--delay-ms", "20", "--jitter-ms", "10"],
    "delay 20+-10 ms, C only": ["--delay-ms", "20", "--jitter-ms", "10", "--impair-from", "C"],
    "partition C 200 ms": ["--partition", "C", "--partition-ms", str(PARTITION_MS)],
    # Lockstep only: longer than the 2 s frame timeout, so the run must stop and name the controller.
    "partition C 3 s": ["--partition", "C", "--partition-ms", "3000"],
}


class Lab:
    def __init__(self, tmp):
        tag = str(os.getpid())
        self.ns = {h: f"hf{tag}{h.lower()}" for h in "ABC"}
        self.addr = {"A": "10.77.0.1", "B": "10.77.0.2", "C": "10.77.0.3"}
        self.tmp = tmp
        self.xml = os.path.join(tmp, "lab3.xml")
        with open(LAB_XML) as f:
            text = f.read()
        peer_b = '<Peer address="${HELISIM_LAB_HOST_B:-10.77.0.2}"/>'
        assert peer_b in text, "deploy/lab/cyclonedds-lab.xml: host B's Peer line changed"
        with open(self.xml, "w") as f:
            f.write(text.replace(peer_b, peer_b + '\n        <Peer address="10.77.0.3"/>'))

    def up(self):
        for n in self.ns.values():
            r = subprocess.run(["ip", "netns", "add", n], capture_output=True, text=True)
            if r.returncode != 0:
                return r.stderr.strip()
        return ""

    def down(self):
        for n in self.ns.values():
            subprocess.run(["ip", "netns", "del", n], capture_output=True)

    def start_link(self, fault, log, extra):
        args = [LINK, "--seed", "16", "--log", log, "--max-s", "300"]
        for h in "ABC":
            args += ["--host", f"{self.ns[h]}={self.addr[h]}"]
        args += [self.ns[a] if a in self.ns else a for a in FAULTS[fault]] + extra
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = proc.stdout.readline().strip()
        if line != "ready":
            proc.wait(timeout=10)
            raise RuntimeError(f"helisim-netem-link did not start (exit {proc.returncode}): {proc.stderr.read()[-300:]}")
        return proc

    def scenario(self, path, mode, duration_s):
        where = {"dynamics": "A", "recorder": "A", "sensors": "B", "terrain": "B", "controller": "C"}
        with open(path, "w") as f:
            f.write(f'[run]\nduration_s = {duration_s}\nmode = "{mode}"\nseed = 5\n\n'
                    f'[services]\nconfig = "{self.xml}"\n\n[services.launch]\n')
            for service, host in where.items():
                f.write(f'{service} = ["nsenter", "--net=/run/netns/{self.ns[host]}"]\n')


def run_case(lab, mode, fault, partition_after_packets=None):
    """One run through the link: the run's summary, the link's log, the truth and the streams' frames."""
    name = f"{mode}-{fault.split()[0]}{'-C' if 'C only' in fault else ''}"
    scen, log = os.path.join(lab.tmp, name + ".toml"), os.path.join(lab.tmp, name + ".link.json")
    out = os.path.join(lab.tmp, name + ".h5")
    duration = RT_DURATION_S if mode == "realtime" else LS_DURATION_S
    lab.scenario(scen, mode, duration)
    extra = [] if partition_after_packets is None else ["--partition-after-packets", str(partition_after_packets)]
    link = lab.start_link(fault, log, extra)
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen([TOOL, "run", "--json", "--scenario", scen, "--out", out],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # Never hangs: the frame timeout (2 s) ends a lockstep frame; real time takes its duration.
        bound_s = 90.0
        try:
            stdout, stderr = proc.communicate(timeout=bound_s)
            hung = False
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
            hung = True
    finally:
        link.send_signal(signal.SIGTERM)
        link.wait(timeout=10)
    wall = time.monotonic() - t0
    try:
        s = json.loads(stdout)
    except ValueError:
        s = {}
    with open(log) as f:
        link_log = json.load(f)
    data = {}
    if s.get("dataset") and os.path.exists(s["dataset"]):
        with h5py.File(s["dataset"], "r") as h:
            data["truth"] = h["helisim_truth"][:]
            for table in ("sensors", "ranging", "actuators"):
                data[table] = h[f"helisim_{table}"]["frame"][:]
    return {"name": name, "mode": mode, "fault": fault, "rc": proc.returncode, "hung": hung, "wall_s": wall,
            "summary": s, "stderr": stderr, "link": link_log, "data": data}


def runs_of(frames):
    """Consecutive runs [first, last] of a sorted frame list."""
    runs = []
    for f in frames:
        if runs and runs[-1][1] == f - 1:
            runs[-1][1] = f
        else:
            runs.append([f, f])
    return runs


def analyse_realtime(c, reference):
    s, d = c["summary"], c["data"]
    dyn = s.get("services", {}).get("dynamics", {})
    rec = s.get("services", {}).get("recorder", {})
    label = f"real time, {c['fault']}"
    frames = int(round(RT_DURATION_S / DT)) + 1
    truth = d.get("truth")
    check(f"{label}: the run ends by itself, every frame flown",
          not c["hung"] and c["rc"] == 0 and s.get("frames") == frames and truth is not None and len(truth) == frames,
          (c["rc"], c["hung"], s.get("frames"), c["stderr"][-400:]))
    if truth is None or len(truth) == 0:
        return None
    k = truth["frame"].astype(np.int64)
    cf = truth["command_frame"].astype(np.int64)
    later = k >= 1
    safe = later & (truth["command_frame"] == SAFE)
    held = later & ~safe & (cf < k - 1)
    fresh = later & (cf == k - 1)
    pos = truth["position_ned_m"].astype(float)
    # The vehicle keeps flying: a finite state, and the hover height (10 m, the ground below) held within 1 m.
    height_error = np.abs(pos[:, 2] - pos[0, 2])
    finite = all(np.all(np.isfinite(truth[n])) for n in truth.dtype.names if truth[n].dtype.kind == "f")
    check(f"{label}: the vehicle keeps flying (finite, hover height within 1 m: {np.max(height_error):.3f} m)",
          finite and np.max(height_error) < 1.0, (finite, float(np.max(height_error))))
    # Every counter reports the same frames: the dynamics' counters, the recorder's runs, the dataset's rows.
    nf = rec.get("not_fresh_command_frames", {})
    counts = (int(dyn.get("stale_frames", -1)), int(dyn.get("older_command_frames", -1)),
              int(nf.get("safe", {}).get("frames", -1)), int(nf.get("held", {}).get("frames", -1)),
              int(s.get("roles", {}).get("controller", {}).get("safe", -1)))
    check(f"{label}: safe and held frames counted alike by the dynamics, the recorder and the dataset",
          counts[0] == counts[2] == counts[4] == int(np.sum(safe)) and counts[1] == counts[3] == int(np.sum(held))
          and [list(r) for r in nf.get("safe", {}).get("runs", [])] == runs_of(list(k[safe])),
          (counts, int(np.sum(safe)), int(np.sum(held))))
    # The recorder loses nothing that reached it: every frame a service published is in the dataset.
    # The recorder loses nothing that reached it: every frame a service published is in the dataset (with a
    # reliable stream and 10 s of writer history, what was published reaches the recorder). The frames of a stream
    # not in the dataset are the ones never published (e.g. skipped as history by a service, frames_done counting
    # only what it answered), and the summary lists exactly those, as runs.
    lost, unpublished, listed_right = 0, 0, True
    missing_runs = s.get("dataset_missing_frame_runs", {})
    last = int(k[-1])
    for table, service in (("sensors", "sensors"), ("ranging", "terrain"), ("actuators", "controller")):
        sv = s.get("services", {}).get(service, {})
        published = int(sv.get("frames_done", 0)) - int(sv.get("skipped", 0))
        rows = np.unique(d[table])
        lost += published - len(rows)
        absent = sorted(set(range(last + 1)) - set(int(f) for f in rows))
        unpublished += len(absent)
        listed_right = listed_right and [list(r) for r in missing_runs.get(table, [])] == runs_of(absent) \
            and s.get("dataset_missing_frames", {}).get(table) == len(absent)
    check(f"{label}: the dataset holds every frame published (lost 0); the summary lists the {unpublished} frames "
          f"never published", lost == 0 and listed_right, (lost, missing_runs, s.get("dataset_missing_frames")))
    row = {"mode": "real time", "fault": c["fault"], "frames": len(truth), "safe": int(np.sum(safe)),
           "held": int(np.sum(held)), "fresh": int(np.sum(fresh)), "lost": lost, "unpublished": unpublished, "cost": "", "recovery_ms": None,
           "link": c["link"], "max_dev_m": None, "misses": s.get("deadline_misses")}
    row["max_dev_m"] = float(np.max(np.linalg.norm(pos - pos[0], axis=1)))
    parts = c["link"].get("partitions", [])
    if c["fault"].startswith("partition"):
        check(f"{label}: the partition happened inside the run ({c['link'].get('partition_dropped')} packets cut)",
              len(parts) == 1 and c["link"].get("partition_dropped", 0) > 0
              and truth["receive_wall_time_s"][0] < parts[0]["start_wall_s"]
              and parts[0]["end_wall_s"] + 0.5 < truth["receive_wall_time_s"][-1], (parts, c["link"]))
        if len(parts) == 1:
            start, end = parts[0]["start_wall_s"], parts[0]["end_wall_s"]
            wall = truth["receive_wall_time_s"]
            not_fresh = later & ~fresh
            # The frames the partition cost: the runs of frames without a fresh command from its start on, to the
            # first fresh frame after its end.
            after_end = np.nonzero(fresh & (wall >= end))[0]
            first_fresh = int(after_end[0]) if len(after_end) else len(truth) - 1
            during = np.nonzero(not_fresh & (wall >= start) & (np.arange(len(truth)) < first_fresh))[0]
            cost = runs_of(list(k[during]))
            row["cost"] = ", ".join(f"{a}-{b}" for a, b in cost)
            row["recovery_ms"] = 1e3 * (wall[first_fresh] - end)
            summary_runs = [tuple(r) for r in nf.get("safe", {}).get("runs", []) + nf.get("held", {}).get("runs", [])]
            check(f"{label}: the summary names the frames the partition cost ({row['cost']})",
                  len(cost) > 0 and all(any(a <= f <= b for a, b in summary_runs) for f in k[during]), (cost, summary_runs))
            # Recovery: Cyclone's reliable protocol resends what the partition cut once a heartbeat (100 ms period)
            # is answered by a NACK; then the next command is fresh within the 3-frame stale limit. 1 s bounds it.
            check(f"{label}: fresh commands again {row['recovery_ms']:.0f} ms after the partition (< 1000 ms)",
                  0.0 <= row["recovery_ms"] < 1000.0, row["recovery_ms"])
            # Over the frames without a fresh command (T), the vehicle moves at most |v0| T + g T^2 / 2: even with no
            # thrust at all, or all of the trim thrust (m g) turned sideways, it accelerates by at most g.
            if len(during) > 0:
                i0, i1 = int(during[0]), first_fresh
                t_s = (i1 - i0) * DT
                v0 = float(np.linalg.norm(truth["velocity_ned_m_s"][i0]))
                moved = float(np.linalg.norm(pos[i1] - pos[i0]))
                bound = v0 * t_s + 0.5 * G * t_s ** 2
                check(f"{label}: on the safe command the vehicle moved {moved:.3f} m over {t_s:.2f} s "
                      f"(bound |v0| T + g T^2/2 = {bound:.3f} m)", moved <= bound, (moved, bound))
    return row


def analyse_lockstep(c, reference):
    s, d = c["summary"], c["data"]
    label = f"lockstep, {c['fault']}"
    frames = int(round(LS_DURATION_S / DT)) + 1
    truth = d.get("truth")
    failure = s.get("services", {}).get("dynamics", {}).get("failure", "")
    completed = c["rc"] == 0 and truth is not None and len(truth) == frames
    same = False
    if completed and reference is not None and reference["data"].get("truth") is not None:
        a, b = truth, reference["data"]["truth"]
        same = len(a) == len(b) and all(np.array_equal(a[n], b[n]) for n in a.dtype.names if n != "receive_wall_time_s")
    named = (not completed) and "not finished within" in failure and "by:" in failure
    check(f"{label}: never hangs ({c['wall_s']:.1f} s wall)", not c["hung"], c["stderr"][-300:])
    if c["fault"] == "partition C 3 s":
        check(f"{label}: longer than the frame timeout: stops, naming the controller ({failure})",
              named and "controller" in failure.split("by:")[-1], (c["rc"], failure, c["stderr"][-300:]))
    else:
        check(f"{label}: completes with the fault-free truth bit for bit, or stops with the fault named",
              (completed and same) or named, (c["rc"], failure, c["stderr"][-300:]))
    if c["fault"] == "partition C 200 ms":
        parts = c["link"].get("partitions", [])
        check(f"{label}: the partition happened inside the run ({c['link'].get('partition_dropped')} packets cut)",
              truth is not None and len(parts) == 1 and c["link"].get("partition_dropped", 0) > 0
              and truth["receive_wall_time_s"][0] < parts[0]["start_wall_s"] < truth["receive_wall_time_s"][-1],
              parts)
    cost = ""
    if truth is not None and len(truth) > 1 and c["fault"] == "partition C 200 ms":
        gaps = np.diff(truth["receive_wall_time_s"])
        i = int(np.argmax(gaps))
        cost = f"none lost; frame {int(truth['frame'][i + 1])} waited {1e3 * gaps[i]:.0f} ms"
    safe = 0 if truth is None else int(np.sum((truth["frame"] >= 1) & (truth["command_frame"] == SAFE)))
    lost = sum(v for v in s.get("dataset_missing_frames", {}).values())
    return {"mode": "lockstep", "fault": c["fault"], "frames": 0 if truth is None else len(truth), "safe": safe,
            "held": 0, "lost": lost, "cost": cost,
            "recovery_ms": None, "link": c["link"], "same": same, "wall_s": c["wall_s"], "failure": failure}


def print_table(rows):
    print("\n| mode | fault | frames flown | safe-command frames | stale (older command held) | lost in the dataset "
          "(of what arrived) | frames never published | frames the partition cost | recovery after the partition | link: packets lost / "
          "delayed / reordered / cut | largest distance from the start | deadline misses (the machine's load) | lockstep truth = fault-free |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lk = r["link"]
        rec = "" if r["recovery_ms"] is None else f"{r['recovery_ms']:.0f} ms"
        same = "" if r["mode"] != "lockstep" else ("yes" if r.get("same") else "no: " + r.get("failure", "").replace(".000000", ""))
        if r["mode"] == "lockstep":
            same += f" ({r['wall_s']:.1f} s wall)"
        dev = "" if r.get("max_dev_m") is None else f"{r['max_dev_m']:.2f} m"
        print(f"| {r['mode']} | {r['fault']} | {r['frames']} | {r['safe']} | {r['held']} | {r['lost']} | {r.get('unpublished', '')} | {r['cost']} "
              f"| {rec} | {lk.get('lost')} / {lk.get('delayed')} / {lk.get('reordered')} / "
              f"{lk.get('partition_dropped')} | {dev} | {'' if r.get('misses') is None else r['misses']} | {same} |")
    print(flush=True)


def main():
    if os.geteuid() != 0:
        print("SKIP: needs root (network namespaces, TUN devices)")
        return SKIP
    if not os.path.exists("/dev/net/tun"):
        print("SKIP: no /dev/net/tun (TUN devices for the impaired link)")
        return SKIP
    if not os.access(LINK, os.X_OK):
        print(f"FAIL: {LINK} not built")
        return 1
    tmp = tempfile.mkdtemp(prefix="helisim-faults-")
    lab = Lab(tmp)
    why = lab.up()
    if why:
        lab.down()
        print(f"SKIP: cannot create network namespaces here ({why[-200:]})")
        return SKIP
    rows = []
    try:
        try:
            ref_rt = run_case(lab, "realtime", "none")
        except RuntimeError as e:
            print(f"SKIP: {e}")
            return SKIP
        # The partition starts once the controller's host has sent half the packets it sent in the fault-free run:
        # mid-flight, however fast the run goes.
        def half_of(ref):
            return max(1, ref["link"].get("by_host", {}).get(lab.ns["C"], {}).get("sent", 2) // 2)
        rows.append(analyse_realtime(ref_rt, ref_rt))
        for fault in [f for f in FAULTS if f not in ("none", "partition C 3 s")]:
            after = half_of(ref_rt) if fault.startswith("partition") else None
            rows.append(analyse_realtime(run_case(lab, "realtime", fault, after), ref_rt))
        ref_ls = run_case(lab, "lockstep", "none")
        rows.append(analyse_lockstep(ref_ls, ref_ls))
        for fault in ("loss 5 %", "delay 20+-10 ms", "partition C 200 ms", "partition C 3 s"):
            after = half_of(ref_ls) if fault.startswith("partition") else None
            rows.append(analyse_lockstep(run_case(lab, "lockstep", fault, after), ref_ls))
    finally:
        lab.down()
    print_table([r for r in rows if r])
    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

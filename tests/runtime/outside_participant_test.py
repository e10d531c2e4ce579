#!/usr/bin/python3
"""Outside participants (docs/contract.md): examples/outside_controller, written from the contract alone, flies as the
controller of `helisim run --without controller`, in lockstep and in real time.

Checks: lockstep flies every frame on its commands, bit for bit (its commands are truth's applied controls), twice
with the same truth, and replaying the in-house controller's commands reproduces the in-house run's truth bit for bit;
a lost first sample is resent and answered again to the same truth;
bad commands (NaN, +-inf, beyond +-1 rad) are refused, counted and never flown, in both modes; a real-time run whose
outside controller dies flies on but is not ok; start-up waits for a controller that joins 2 s late, and without one
fails within --join-timeout naming it; a domain held by a run is refused to another; a participant announcing another
contract version is refused; every other role (terrain, sensors, recorder) left outside behaves the same way.
Usage: /usr/bin/python3 tests/runtime/outside_participant_test.py PATH_TO_HELISIM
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
BIN = os.path.dirname(TOOL)
EXAMPLE = os.path.join(BIN, "helisim-example-controller")
SAFE = 2**63 - 1  # COMMAND_FRAME_SAFE (idl/vehicle_state.idl)
RESULTS = []
TMP = tempfile.mkdtemp(prefix="helisim-outside-")


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def start_run(name, *args, duration_s=10):
    """Starts `helisim run --json`; returns the process and what its first stderr line names: domain, run id, URI."""
    proc = subprocess.Popen([TOOL, "run", "--json", "--duration", str(duration_s), "--seed", "7",
                             "--out", os.path.join(TMP, name + ".h5"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()  # "helisim run: DDS domain D, run id R, URI[; outside participants: ...]"
    words = line.replace(",", " ").replace(";", " ").split()
    start = {"domain": int(words[words.index("domain") + 1]), "run_id": int(words[words.index("id") + 1]),
             "uri": words[words.index("id") + 2], "line": line}
    return proc, start


def finish(proc, timeout=180):
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, (json.loads(out) if out.strip() else {}), err


def example(start, name, *args):
    summary = os.path.join(TMP, name + ".ctl.json")
    env = dict(os.environ, CYCLONEDDS_URI=start["uri"])
    r = subprocess.run([EXAMPLE, "--domain", str(start["domain"]), "--summary", summary, *args], env=env,
                       capture_output=True, text=True, timeout=180)
    ctl = json.load(open(summary)) if os.path.exists(summary) else {}
    return r, ctl


def fly(name, *args, run_args=(), delay_s=0.0, duration_s=10):
    """One run with the example as its controller; returns (exit, summary, stderr, example result, its summary)."""
    proc, start = start_run(name, "--without", "controller", *run_args, duration_s=duration_s)
    time.sleep(delay_s)
    r, ctl = example(start, name, *args)
    rc, s, err = finish(proc)
    return rc, s, err, r, ctl


def tables(name):
    with h5py.File(os.path.join(TMP, name + ".h5"), "r") as f:
        return f["helisim_truth"][:], f["helisim_actuators"][:]


def commands(act):
    return np.stack([act["coll_mr_rad"], act["b1_rad"], act["a1_rad"], act["coll_tr_rad"]], axis=1)


def same_truth(a, b):
    fields = [n for n in a.dtype.names if n != "receive_wall_time_s"]
    return len(a) == len(b) and all(np.array_equal(a[n], b[n]) for n in fields)


def bad_frames(hostile, frames):
    """The frames whose command the example's --hostile mode spoils: every Nth (outside_controller.c)."""
    return np.arange(hostile - 1, frames, hostile)


def main():
    # Lockstep, the hold law: every frame flown on the outside controller's command, exactly.
    rc, s, err, r, ctl = fly("hold_a")
    role = s.get("roles", {}).get("controller", {})
    print(f"  lockstep: {role.get('answered')} of {s.get('frames')} frames answered by the outside controller, "
          f"{role.get('safe')} on the safe command, {role.get('stale')} on an older one; wall {s.get('wall_s')} s")
    check("lockstep: the run completes with the outside controller", rc == 0 and s.get("ok") and r.returncode == 0
          and role.get("played_by") == "outside", (rc, r.returncode, err[-400:], r.stderr[-300:]))
    check("lockstep: 1001 of 1001 frames answered, none unanswered, none on the safe or an older command",
          s.get("frames") == 1001 and role.get("answered") == 1001 and role.get("unanswered") == 0
          and role.get("safe") == 0 and role.get("stale") == 0 and ctl.get("frames_done") == 1001, role)
    ta, aa = tables("hold_a") if rc == 0 else (None, None)
    if ta is not None:
        # truth(k+1) reports the controls flown over [t_k, t_k+1) and their command's frame (servos off: the command).
        flown = np.array_equal(commands(aa)[:-1], ta["controls_applied_rad"][1:]) and np.array_equal(
            ta["command_frame"][1:], aa["frame"][:-1]) and ta["command_frame"][0] == SAFE
        check("lockstep: its commands are truth's applied controls bit for bit, command_frame k-1", flown)
        # The hold law keeps the hover (a PD on sensor data: within 0.5 m over 10 s).
        drift = np.abs(ta["position_ned_m"] - ta["position_ned_m"][0]).max()
        check("lockstep: the outside hold law keeps the hover within 0.5 m", drift < 0.5, drift)
    rc_b, s_b, err_b, _, _ = fly("hold_b")
    tb = tables("hold_b")[0] if rc_b == 0 else None
    check("lockstep: two runs, bit-identical truth", ta is not None and tb is not None and same_truth(ta, tb),
          err_b[-300:])

    # A lost sample: the example drops the first sensors(0) it receives, as a subscriber whose shared-memory
    # connection is still being made misses it. The dynamics resends the slow frame 0 (every 0.5 s), the sensors
    # service answers it again unchanged, and the run flies on to the same truth bit for bit.
    rc_d, s_d, err_d, _, ctl_d = fly("dropped", "--drop-first", "1")
    td = tables("dropped")[0] if rc_d == 0 else None
    resent = s_d.get("services", {}).get("dynamics", {}).get("resent_frames")
    again = s_d.get("services", {}).get("sensors", {}).get("answered_again")
    print(f"  first sensors sample dropped: {resent} frame(s) resent, sensors answered again {again}, "
          f"controller answered {ctl_d.get('frames_done')}")
    check("lockstep, a lost first sample: resent, answered again, the same truth bit for bit",
          td is not None and ta is not None and same_truth(ta, td) and (resent or 0) >= 1 and (again or 0) >= 1
          and ctl_d.get("dropped") == 1 and ctl_d.get("frames_done") == 1001, (rc_d, resent, again, err_d[-300:]))

    # Against the in-house controller: replaying its commands frame by frame gives its truth bit for bit.
    ref = subprocess.run([TOOL, "run", "--json", "--duration", "10", "--seed", "7", "--out",
                          os.path.join(TMP, "inhouse.h5")], capture_output=True, text=True, timeout=180)
    ok = ref.returncode == 0
    if ok:
        t_ref, a_ref = tables("inhouse")
        replay = os.path.join(TMP, "replay.txt")
        with open(replay, "w") as f:
            for row in a_ref:  # repr: the shortest text that strtod reads back as the same double
                f.write(f"{row['frame']} {float(row['coll_mr_rad'])!r} {float(row['b1_rad'])!r} "
                        f"{float(row['a1_rad'])!r} {float(row['coll_tr_rad'])!r}\n")
        rc, s, err, r, ctl = fly("replay", "--law", "replay", "--replay", replay)
        ok = rc == 0 and ctl.get("replay_missing") == 0 and same_truth(t_ref, tables("replay")[0])
    check("lockstep: the in-house controller's commands replayed from outside give its truth bit for bit", ok,
          (ref.returncode, ref.stderr[-300:]))

    # Hostile, lockstep: every 7th command NaN, +inf, -inf, +1.5 or -2 rad. Each is refused and counted, its frame
    # flies the safe command (truth(k+1).command_frame says so), no bad value is ever flown, the run completes.
    rc, s, err, r, ctl = fly("hostile_lockstep", "--hostile", "7")
    role = s.get("roles", {}).get("controller", {})
    sent = sum(ctl.get("bad_sent", {}).values())
    bad = bad_frames(7, 1001)
    print(f"  hostile lockstep: {sent} bad commands sent ({ctl.get('bad_sent')}), {role.get('rejected')} refused, "
          f"{role.get('safe')} frames on the safe command")
    ok = rc == 0 and s.get("frames") == 1001 and sent == len(bad) == role.get("rejected")
    if ok:
        t, a = tables("hostile_lockstep")
        flown = t["controls_applied_rad"]
        safe_frames = np.nonzero(t["command_frame"][1:] == SAFE)[0]  # truth(k+1) names frame k's command
        ok = (np.array_equal(safe_frames, bad[bad < 1000]) and role.get("safe") == len(bad[bad < 1000])
              and np.isfinite(flown).all() and np.abs(flown).max() <= 1.0
              and t["rejected_commands"][-1] == len(bad[bad < 1000]))
    check("lockstep, hostile: every bad command refused and counted, its frame on the safe command, run completes",
          ok, (rc, role, ctl, err[-300:]))
    rc2, s2, _, _, _ = fly("hostile_lockstep_b", "--hostile", "7")
    check("lockstep, hostile: the safe-command frames are deterministic (bit-identical truth twice)",
          rc == 0 and rc2 == 0 and same_truth(tables("hostile_lockstep")[0], tables("hostile_lockstep_b")[0]))

    # Real time: every frame flown; the late share and the latency reported. 5 s (501 frames) of each real-time run
    # are wall time: the 1 % share is then 5 frames, and 71 bad commands reach the hostile check.
    rc, s, err, r, ctl = fly("realtime", run_args=("--realtime",), duration_s=5)
    role = s.get("roles", {}).get("controller", {})
    lat = s.get("latency_us", {})
    late_share = role.get("late", 0) / max(1, role.get("answered", 0))
    print(f"  real time: {s.get('frames')} frames, {role.get('answered')} answered, {role.get('late')} late "
          f"(share {late_share:.4f}), {role.get('unanswered')} unanswered, {role.get('stale')} on an older command, "
          f"{role.get('safe')} on the safe one; latency p50 {lat.get('p50', 0) / 1e3:.3f} ms, "
          f"p99 {lat.get('p99', 0) / 1e3:.3f} ms")
    check("real time: every frame flown, at most 1 % unanswered (the run's ok rule)",
          rc == 0 and s.get("ok") and s.get("frames") == 501 and role.get("unanswered_share", 1.0) <= 0.01,
          (rc, role, err[-300:]))
    # Hostile in real time: refused and counted, never flown (a frame flies the newest valid command or the safe one).
    rc, s, err, r, ctl = fly("hostile_realtime", "--hostile", "7", run_args=("--realtime",), duration_s=5)
    bad_rt = bad_frames(7, 501)
    role = s.get("roles", {}).get("controller", {})
    sent = sum(ctl.get("bad_sent", {}).values())
    print(f"  hostile real time: {sent} bad commands sent, {role.get('rejected')} refused, {role.get('stale')} frames "
          f"on an older command, {role.get('safe')} on the safe one, {role.get('late')} late")
    ok = rc == 0 and s.get("frames") == 501 and sent == len(bad_rt) and role.get("rejected") == sent
    if ok:
        t, _ = tables("hostile_realtime")
        flown = t["controls_applied_rad"]
        ok = (np.isfinite(flown).all() and np.abs(flown).max() <= 1.0
              and not np.isin(t["command_frame"], bad_rt).any())
    check("real time, hostile: every bad command refused and counted, none flown, run completes", ok,
          (rc, role, ctl, err[-300:]))

    # An outside controller that dies 1.5 s into a 5 s real-time run: the run flies on (the newest command, then the safe
    # one) and completes, but the role left ~70 % of the frames unanswered, beyond the 1 % share: not ok, exit 1.
    # Every unanswered frame but the last (frame N flies no command) flew an older (<= --stale-frames) or the safe one.
    proc, start = start_run("dies", "--without", "controller", "--realtime", duration_s=5)
    env = dict(os.environ, CYCLONEDDS_URI=start["uri"])
    ctl = subprocess.Popen([EXAMPLE, "--domain", str(start["domain"])], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    time.sleep(1.5)
    ctl.kill()
    ctl.wait()
    rc, s, err = finish(proc)
    role = s.get("roles", {}).get("controller", {})
    print(f"  outside controller killed at 1.5 s of 5: {role.get('unanswered')} frames unanswered "
          f"(share {role.get('unanswered_share', 0):.2f}), {role.get('safe')} on the safe command; exit {rc}")
    check("real time, the outside controller dies: every frame flown, the unanswered share reported, not ok",
          rc == 1 and s.get("frames") == 501 and not s.get("ok", True) and role.get("unanswered_share", 0) > 0.5
          and role.get("safe", 0) + role.get("stale", 0) >= role.get("unanswered", 0) - 1, (rc, role, err[-300:]))

    # Start-up: the outside controller joins 2 s late; no frame flies before it has joined.
    rc, s, err, r, ctl = fly("late_join", delay_s=2.0)
    d = s.get("services", {}).get("dynamics", {})
    role = s.get("roles", {}).get("controller", {})
    truth0_s = tables("late_join")[0]["receive_wall_time_s"][0] if rc == 0 else 0.0  # the recorder got truth(0)
    after_s = truth0_s - ctl.get("joined_wall_s", 1e300)
    print(f"  2 s late: the dynamics started frame 0 {d.get('joined_after_s', -1):.2f} s after its own start, "
          f"{after_s * 1e3:.1f} ms after the controller announced itself; its first frame {ctl.get('first_frame')}, "
          f"{role.get('safe')} frames on the safe command")
    check("start-up waits for a controller 2 s late: frame 0 after it joined, every frame its own",
          rc == 0 and d.get("joined_after_s", 0) > 1.0 and after_s > 0.0 and ctl.get("first_frame") == 0
          and role.get("answered") == 1001 and role.get("safe") == 0, (rc, d.get("joined_after_s"), after_s, role))
    # Without it: a clear error within the join timeout.
    t0 = time.monotonic()
    proc, _ = start_run("absent", "--without", "controller", "--join-timeout", "3")
    rc, s, err = finish(proc)
    elapsed = time.monotonic() - t0
    print(f"  no controller, --join-timeout 3: exit {rc} after {elapsed:.2f} s")
    check("no outside controller: exit 1 within the join timeout (+5 s), naming the controller",
          rc == 1 and elapsed < 8.0 and "controller: no announcement" in err and not s.get("ok", True),
          (rc, elapsed, err[-400:]))
    # SIGTERM to a run still waiting for its controller: the dynamics stops waiting, and the services that wait to
    # join get SIGTERM after 2 s together. Bound 8 s: those 2 s, the SIGTERM's exits, and the 5 s the runner gives a
    # stopping dynamics; before, each waiting service was given 10 s in turn (40 s in all).
    proc, _ = start_run("interrupted", "--without", "controller", "--join-timeout", "60")
    time.sleep(1.0)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    rc, s, err = finish(proc)
    elapsed = time.monotonic() - t0
    print(f"  SIGTERM while waiting for the controller: exit {rc} after {elapsed:.2f} s")
    check("SIGTERM while waiting to join: every service stops within 8 s, the stop named, not ok",
          rc == 1 and elapsed < 8.0 and "stopped (SIGINT or SIGTERM) while waiting for" in err
          and "did not exit within" not in err, (rc, elapsed, err[-400:]))
    # A run holds its domain (this one waits for a controller that never comes): asking for that domain is refused,
    # and another run takes the next free one and names it. The holder then ends by its join timeout: 5 s covers the
    # two runs' start-up (~1 s, a few under the sanitizer).
    proc, start = start_run("holder", "--without", "controller", "--join-timeout", "5")
    taken = subprocess.run([TOOL, "run", "--duration", "1", "--domain", str(start["domain"]), "--out",
                            os.path.join(TMP, "taken.h5")], capture_output=True, text=True, timeout=60)
    other = subprocess.run([TOOL, "run", "--json", "--duration", "1", "--out", os.path.join(TMP, "other.h5")],
                           capture_output=True, text=True, timeout=60)
    finish(proc)
    other_domain = json.loads(other.stdout).get("domain") if other.stdout.strip() else None
    check("a domain held by a run: --domain refused (exit 2), another run takes another domain and names it",
          taken.returncode == 2 and f"--domain {start['domain']}: in use" in taken.stderr and other.returncode == 0
          and other_domain is not None and other_domain != start["domain"]
          and f"DDS domain {other_domain}," in other.stderr, (taken.stderr[-200:], other.returncode, other_domain,
                                                              other.stderr[-300:]))

    # Another contract version: the controller refuses the run and the run refuses the controller.
    proc, start = start_run("mismatch", "--without", "controller", "--join-timeout", "10")
    r, _ = example(start, "mismatch", "--contract-version", "99")
    rc, s, err = finish(proc)
    check("contract version mismatch: refused by both sides",
          r.returncode == 2 and "refused" in r.stderr and rc == 1 and "implements contract version 99" in err,
          (r.returncode, r.stderr[-200:], rc, err[-300:]))
    r = subprocess.run([EXAMPLE, "--law", "hold"], capture_output=True, text=True, timeout=30)
    check("example: bad options exit 2", r.returncode == 2 and "--domain" in r.stderr, r.stderr)

    # The same rules for every other role: terrain, sensors and the recorder, each left outside and played by hand
    # by its helisim service (started 1 s late with the domain and run id the run names): the run waits for it, every
    # frame is answered, and the truth is the in-house run's bit for bit (the outside recorder's file has it).
    for role_name in ("terrain", "sensors", "recorder"):
        name = role_name + "_outside"
        proc, start = start_run(name, "--without", role_name)
        time.sleep(1.0)
        env = dict(os.environ, CYCLONEDDS_URI=start["uri"])
        extra = ["--out", os.path.join(TMP, name + ".h5")] if role_name == "recorder" else []
        played = subprocess.run([os.path.join(BIN, "helisim-" + role_name), "--domain", str(start["domain"]),
                                 "--run-id", str(start["run_id"]), "--seed", "7", *extra], env=env,
                                capture_output=True, text=True, timeout=180)
        rc, s, err = finish(proc)
        role = s.get("roles", {}).get(role_name, {})
        same = ref.returncode == 0 and played.returncode == 0 and same_truth(tables("inhouse")[0], tables(name)[0])
        print(f"  {role_name} outside: exit {rc}, its exit {played.returncode}, answered {role.get('answered')}, "
              f"unanswered {role.get('unanswered')}")
        check(f"{role_name} outside: waited for, every frame answered, the in-house run's truth bit for bit",
              rc == 0 and role.get("played_by") == "outside" and role.get("answered") == 1001 and same,
              (rc, played.returncode, role, err[-300:], played.stderr[-300:]))

    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

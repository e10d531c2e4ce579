#!/usr/bin/python3
"""A hostile participant (tests/runtime/hostile_participant.c) as the controller of `helisim run --without controller`:
frame k gets the kind k % 10 of command: valid, NaN, +-inf, beyond +-1 rad, a future frame, a past frame, a wrong
frame_id, a wrong sim_time_s, a 10 kHz flood (100 commands in the frame), wrong-size CDR payloads.

Checks, in lockstep: every refusal counted by its kind, exactly as sent; every frame whose command was refused flies
the safe command (truth(k+1).command_frame = COMMAND_FRAME_SAFE, the safe controls bit for bit) and the run goes on to
its last frame; the flood's 99 extra commands per frame are repeats, never flown. In real time: every refusal kind
counted, nothing refused ever flown. In both: no flown control that the hostile marked (0.05 rad off the safe one).
Usage: /usr/bin/python3 tests/runtime/hostile_test.py PATH_TO_HELISIM
"""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

TOOL = sys.argv[1]
HOSTILE = os.path.join(os.path.dirname(TOOL), "helisim-hostile")
SAFE = 2**63 - 1  # COMMAND_FRAME_SAFE (idl/vehicle_state.idl)
FRAMES = 1001     # 10 s at 100 Hz, frames 0 .. 1000
TMP = tempfile.mkdtemp(prefix="helisim-hostile-")
RESULTS = []
KINDS = ["valid", "nan", "inf", "out_of_range", "future_frame", "past_frame", "bad_frame_id", "bad_time", "flood",
         "malformed"]
REFUSED_KINDS = {1, 2, 3, 4, 5, 6, 7, 9}  # frames whose first command the dynamics must refuse


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def fly(name, *run_args):
    proc = subprocess.Popen([TOOL, "run", "--json", "--duration", "10", "--seed", "7", "--without", "controller",
                             "--out", os.path.join(TMP, name + ".h5"), *run_args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()  # "helisim run: DDS domain D, run id R, URI; outside participants: controller"
    words = line.replace(",", " ").replace(";", " ").split()
    domain, uri = words[words.index("domain") + 1], words[words.index("id") + 2]
    summary = os.path.join(TMP, name + ".hostile.json")
    hostile = subprocess.run([HOSTILE, "--domain", domain, "--summary", summary],
                             env=dict(os.environ, CYCLONEDDS_URI=uri), capture_output=True, text=True, timeout=120)
    out, err = proc.communicate(timeout=120)
    sent = json.load(open(summary)) if os.path.exists(summary) else {}
    return proc.returncode, (json.loads(out) if out.strip() else {}), err, hostile, sent


def truth(name):
    with h5py.File(os.path.join(TMP, name + ".h5"), "r") as f:
        return f["helisim_truth"][:]


def frames_of(kinds, upto):
    return np.array([k for k in range(upto) if k % 10 in kinds])


def never_flown(t):
    """No flown control is NaN, beyond +-1 rad or one the hostile marked: each channel is the safe command's or the
    valid command's (the safe one + 1e-3 rad), to rounding (servos off: the command itself)."""
    flown = t["controls_applied_rad"]
    safe = flown[0]  # truth(0): the trim, the safe command's controls
    offset = flown - safe
    finite = np.isfinite(flown).all() and np.abs(flown).max() <= 1.0
    marked = np.abs(offset).max() if finite else np.inf
    return finite and marked < 1e-3 + 1e-12, marked


def main():
    # Lockstep.
    rc, s, err, hostile, sent = fly("lockstep")
    role = s.get("roles", {}).get("controller", {})
    kinds = role.get("rejected_by_kind", {})
    print(f"  lockstep: exit {rc}, {s.get('frames')} frames; sent {sent.get('sent')}; wrong-size payloads written "
          f"{sent.get('malformed_written')}, refused by the C API {sent.get('malformed_refused_by_api')}")
    print(f"  lockstep: refused {role.get('rejected')} by kind {kinds}; repeated {role.get('repeated')}; "
          f"safe {role.get('safe')}; answered {role.get('answered')}; wall {s.get('wall_s', 0):.2f} s")
    n = {k: len(frames_of({i}, FRAMES)) for i, k in enumerate(KINDS)}
    expected = {"not_finite": n["nan"] + n["inf"], "out_of_range": n["out_of_range"],
                "bad_stamp": n["bad_frame_id"] + n["bad_time"], "future_frame": n["future_frame"],
                "past_frame": n["past_frame"], "wrong_size": n["malformed"]}
    check("lockstep: the run goes on to its last frame (no frame timeout), the hostile answered every frame",
          rc == 0 and s.get("frames") == FRAMES and hostile.returncode == 0 and sent.get("last_frame") == FRAMES - 1,
          (rc, err[-400:], hostile.stderr[-300:]))
    check("lockstep: the C API refuses the 20-byte payload, writes the long one, once per malformed frame",
          sent.get("malformed_refused_by_api") == n["malformed"] and sent.get("malformed_written") == n["malformed"],
          sent)
    check("lockstep: every refusal counted by its kind, exactly as sent", kinds == expected, (kinds, expected))
    # The flood's 99 extra commands a frame and the command after a refused payload are repeats (plus one per frame
    # the hostile answered again after a resend).
    repeats = 99 * n["flood"] + sent.get("malformed_written", 0) + sent.get("answered_again", 0)
    check("lockstep: the flood's extra commands are repeats, ignored", role.get("repeated") == repeats,
          (role.get("repeated"), repeats))
    t = truth("lockstep") if rc == 0 else None
    if t is not None:
        refused = frames_of(REFUSED_KINDS, FRAMES - 1)  # the last frame flies nothing
        flew = frames_of({0, 8}, FRAMES - 1)
        cf = t["command_frame"][1:]  # truth(k+1) names frame k's command
        safe_frames = np.nonzero(cf == SAFE)[0]
        flown_own = np.nonzero(cf != SAFE)[0]
        ok, marked = never_flown(t)
        safe_bits = np.array_equal(t["controls_applied_rad"][refused + 1],
                                   np.repeat(t["controls_applied_rad"][:1], len(refused), axis=0))
        print(f"  lockstep: {len(safe_frames)} frames on the safe command, {len(flown_own)} on their own; largest "
              f"flown offset from the safe command {marked:.3g} rad")
        check("lockstep: every refused frame flies the safe command bit for bit, every other its own command",
              np.array_equal(safe_frames, refused) and np.array_equal(flown_own, flew) and
              np.array_equal(cf[flew], flew) and safe_bits and role.get("safe") == len(refused),
              (len(safe_frames), len(refused), role.get("safe")))
        check("lockstep: nothing refused or marked is ever flown", ok, marked)
        check("lockstep: truth counts the refusals", t["rejected_commands"][-1] == sum(expected.values()),
              t["rejected_commands"][-1])

    # Real time: the hostile's flood makes its next answers late, so a refusal may answer a later frame than the one
    # it was sent for; every kind is counted and nothing refused is flown.
    rc, s, err, hostile, sent = fly("realtime", "--realtime")
    role = s.get("roles", {}).get("controller", {})
    kinds = role.get("rejected_by_kind", {})
    print(f"  real time: exit {rc}, {s.get('frames')} frames; refused {role.get('rejected')} by kind {kinds}; "
          f"repeated {role.get('repeated')}; late {role.get('late')}; on an older command {role.get('stale')}, "
          f"safe {role.get('safe')}")
    # In real time a command stamped with another frame answers none: the future- and past-frame kinds leave 20 % of
    # the frames unanswered, beyond the 1 % an outside role may leave, so the run flies every frame and is not ok.
    check("real time: every frame flown; the hostile's unanswered frames reported, the run not ok (exit 1)",
          rc == 1 and s.get("frames") == FRAMES and s.get("ok") is False and hostile.returncode == 0
          and role.get("unanswered") >= n["future_frame"] + n["past_frame"],
          (rc, s.get("ok"), role, err[-400:], hostile.stderr[-300:]))
    check("real time: every kind of refusal counted",
          set(kinds) == set(expected) and all(v > 0 for v in kinds.values()), kinds)
    # Every command the dynamics took is a valid answer, a refusal or a repeat; kinds 0, 8 and 9 send one valid
    # command each, and every other command is a refusal or a repeat.
    taken = FRAMES + 99 * n["flood"] + sent.get("malformed_written", 0) + sent.get("answered_again", 0)
    valid_sent = n["valid"] + n["flood"] + n["malformed"]
    rp = role.get("rejected", 0) + role.get("repeated", 0)
    check("real time: refusals and repeats account for every command but the valid ones",
          rp == taken - valid_sent and sent.get("malformed_written") == n["malformed"] == kinds.get("wrong_size"),
          (rp, taken, valid_sent, sent))
    if rc == 0:
        t = truth("realtime")
        ok, marked = never_flown(t)
        bad = frames_of(REFUSED_KINDS, FRAMES)
        cf = t["command_frame"]
        check("real time: nothing refused or marked is ever flown (no command_frame of a refused frame)",
              ok and not np.isin(cf[cf != SAFE], bad).any(), (marked, np.intersect1d(cf, bad)[:5]))

    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

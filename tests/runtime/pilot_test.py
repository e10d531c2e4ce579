#!/usr/bin/python3
"""A pilot in the loop without hardware: `helisim run --realtime --pilot FILE --pilot-map MAP`.

The stick stream is written here with Python's struct in the kernel's struct input_event layout (x86-64: struct
timeval as two int64, u16 type, u16 code, s32 value; 24 bytes), an independent generator, and replayed by
helisim-pilot through the same read(2) path that reads /dev/input/eventN. The mapping (normalize, deadband, expo,
sign, trim, range) and the replay's event-to-frame rule (an event tau after the first one is applied at the first
frame with sim_time_s >= tau) are computed again here, independently of libs/pilot_input. Checked in the dataset:

  A. a roll doublet by stick, flown between two hand-overs (controller -> pilot at 2 s, pilot -> controller at 6 s):
     - the pilot table's raw values are the recorded stick positions at each frame, its commands their mapping;
     - every frame the pilot flew (source PILOT), the command is the hover trim plus the mapping of the stick at that
       frame or up to 3 before (the pilot's sample for frame k may reach the controller after sensors(k));
     - the hand-overs have no step: the largest per-frame change of the command in the blend windows is bounded by
       the blend, |pilot - controller| dt / blend_s, plus the largest per-frame change of the sources themselves,
       and is a small part of the step a switch without blend makes;
     - the roll rate answers the stick with the sign of the mapping.
  B. a frozen axis with rate damping beneath the pilot ([sas]): the fault at the frame the freeze rule gives, the
     fallback to the controller's hold, counted in the run summary; switched to controller and back, the fault
     clears and comes again; the SAS offsets are -k_p p, +k_q q of the sensors' gyro of that frame.
  C. a FIFO whose writer closes: a lost device, counted; the controller flies.
  E. the FIFO removed and made again with a new writer: reopened with a bounded backoff, counted, handed back
     to the pilot without a step.
  F. rate mode ([rate], --controller nn): the sticks are the NN's p, q, r and climb command; a roll-rate doublet
     flies a body rate that follows it, and a centred stick holds the attitude.
  D. bad options and mapping files exit 2 with file, line, key and reason.
Usage: /usr/bin/python3 tests/runtime/pilot_test.py PATH_TO_HELISIM
       /usr/bin/python3 tests/runtime/pilot_test.py --write-stream DIR   (run A's stream and mapping, for a manual run)
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time

import h5py
import numpy as np

TOOL = sys.argv[1]  # or --write-stream DIR: write run A's a.events and a.toml there, and exit
TMP = tempfile.mkdtemp(prefix="helisim-pilot-")
RESULTS = []
DT = 0.01  # the run's frame period [s]
EV_SYN, EV_KEY, EV_ABS = 0, 1, 3  # linux/input-event-codes.h
SYN_REPORT = 0
ABS_X, ABS_Y, ABS_Z = 0, 1, 2
BTN_TRIGGER = 0x120
EPOCH = 1_700_000_000  # the recording's wall-clock start [s]
CHANNELS = ("coll_mr", "b1", "a1", "coll_tr")  # idl/actuators.idl order
# The pilot's sample of frame k reaches the controller with sensors(k) or a frame later; a loaded machine (a load
# average of 20 on 2 cores here) can delay it by one or two more. The controller's stale limit is 10 frames.
LAGS = (0, 1, 2, 3)


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def record(tau_us, etype, code, value):
    """One struct input_event: tv_sec, tv_usec (int64 each), type, code (u16), value (s32), little-endian."""
    return struct.pack("<qqHHi", EPOCH + tau_us // 1_000_000, tau_us % 1_000_000, etype, code, value)


AXES_A = {  # channel: (evdev code, raw_min, raw_max, sign, expo, deadband, range_rad, trim_rad)
    "a1": (ABS_X, 0, 2047, -1, 0.3, 0.05, 0.08, 0.002),
    "b1": (ABS_Y, -512, 511, 1, 0.0, 0.0, 0.06, -0.001),
    "coll_mr": (ABS_Z, 0, 255, 1, 0.2, 0.0, 0.04, 0.01),
}
NAMES = {ABS_X: "ABS_X", ABS_Y: "ABS_Y", ABS_Z: "ABS_Z"}


def map_text(axes, freeze_s, blend_s, sas=None):
    t = ""
    for ch, (code, lo, hi, sign, expo, db, rng, trim) in axes.items():
        t += (f"[channel.{ch}]\naxis = \"{NAMES[code]}\"\nraw_min = {lo}\nraw_max = {hi}\nsign = {sign}\n"
              f"expo = {expo}\ndeadband = {db}\nrange_rad = {rng}\ntrim_rad = {trim}\nfreeze_timeout_s = {freeze_s}\n\n")
    t += f"[switch]\nevent = \"BTN_TRIGGER\"\npilot_when = \"high\"\n\n[handover]\nblend_s = {blend_s}\n\n"
    if sas:
        t += "[sas]\nenabled = true\n" + "".join(f"{k} = {v}\n" for k, v in sas.items())
    return t


def mapped(axis, raw):
    """The mapping, written again from docs/pilot.md's equations."""
    _, lo, hi, sign, expo, db, rng, trim = axis
    x = min(1.0, max(-1.0, 2.0 * (raw - lo) / (hi - lo) - 1.0))
    d = 0.0 if abs(x) <= db else np.sign(x) * (abs(x) - db) / (1.0 - db)
    return trim + sign * rng * ((1.0 - expo) * d + expo * d ** 3)


def stream(duration_s, stick, switch_times, stop_axis=None):
    """Events every 10 ms at tau = 5 ms + 10 ms j (half a frame from every frame boundary), a header at tau = 0.
    Each axis dithers by one count (as a real ADC does); `stick(ch, t)` is the position in counts; the switch's
    key toggles at `switch_times`; `stop_axis` = (code, t): that axis sends nothing after t (frozen)."""
    events = [(0, EV_KEY, BTN_TRIGGER, 0), (0, EV_SYN, SYN_REPORT, 0)]
    state = 0
    for j in range(int(duration_s / 0.01)):
        tau_us = 5000 + 10000 * j
        t = tau_us / 1e6
        for ch, axis in AXES_A.items():
            code = axis[0]
            if stop_axis and code == stop_axis[0] and t > stop_axis[1]:
                continue
            events.append((tau_us, EV_ABS, code, int(stick(ch, t)) + (j + code) % 2))
        want = sum(1 for s in switch_times if t >= s) % 2
        if want != state:
            state = want
            events.append((tau_us, EV_KEY, BTN_TRIGGER, state))
        events.append((tau_us, EV_SYN, SYN_REPORT, 0))
    return events


def replay_state(events, frames_time):
    """Python's replay: per frame (its sim_time_s), the latest value of each axis and the switch."""
    taus = np.array([e[0] for e in events]) / 1e6
    out, i, cur = [], 0, {}
    for t in frames_time:
        while i < len(events) and taus[i] - taus[0] <= t + 1e-9:
            cur[(events[i][1], events[i][2])] = events[i][3]
            i += 1
        out.append(dict(cur))
    return out


def run(name, device, map_path, duration, extra=()):
    out = os.path.join(TMP, name + ".h5")
    r = subprocess.run([TOOL, "run", "--realtime", "--json", "--scenario", "builtin:hover", "--duration",
                        str(duration), "--pilot", device, "--pilot-map", map_path, "--out", out, *extra],
                       capture_output=True, text=True, timeout=duration * 3 + 120)
    s = json.loads(r.stdout) if r.stdout.strip().startswith("{") else {}
    return r, s, out


def tables(path):
    with h5py.File(path, "r") as f:
        return f["helisim_actuators"][:], f["helisim_pilot"][:], f["helisim_sensors"][:], f["helisim_truth"][:]


def by_frame(rows):
    return {int(r["frame"]): r for r in rows}


def command(row):
    return np.array([row["coll_mr_rad"], row["b1_rad"], row["a1_rad"], row["coll_tr_rad"]])


BLEND_A = 0.4


def stick_a(ch, t):
    if ch == "a1":  # the roll doublet: +-400 counts (x = +-0.39) for 0.5 s each
        return 1023 + (400 if 3.0 <= t < 3.5 else -400 if 3.5 <= t < 4.0 else 0)
    if ch == "b1":  # a slow ramp forward and back
        return 0 + int(120 * max(0.0, 1.0 - abs(t - 5.0) / 0.5))
    return 128


def write_a(directory):
    """Run A's mapping and stream: a.toml, a.events in `directory`; returns the events and the paths."""
    map_path = os.path.join(directory, "a.toml")
    open(map_path, "w").write(map_text(AXES_A, 3.0, BLEND_A))
    events = stream(8.0, stick_a, [2.0, 6.0])
    dev = os.path.join(directory, "a.events")
    with open(dev, "wb") as f:
        for e in events:
            f.write(record(*e))
    return events, dev, map_path


def test_doublet_and_handover():
    blend_s = BLEND_A
    duration = 8.0
    events, dev, map_path = write_a(TMP)
    r, s, out = run("a", dev, map_path, duration, ("--controller", "open-loop"))
    pilot_summary = s.get("pilot", {})
    check("A: the run with the pilot completes", r.returncode == 0 and s.get("ok") and
          s["services"]["pilot"]["exit_code"] == 0, (r.returncode, r.stderr[-600:]))
    if r.returncode != 0 or not pilot_summary:
        return
    act, pil, sen, tru = tables(out)
    trim = np.array(pilot_summary["hover_trim_rad"])
    # The pilot table against the recording, frame by frame.
    times = [float(p["sim_time_s"]) for p in pil]
    states = replay_state(events, times)
    raw_err = cmd_err = 0.0
    for p, st in zip(pil, states):
        for i, ch in enumerate(CHANNELS):
            if ch not in AXES_A:
                continue
            code = AXES_A[ch][0]
            want_raw = st.get((EV_ABS, code), 0.5 * (AXES_A[ch][1] + AXES_A[ch][2]))
            raw_err = max(raw_err, abs(p["raw"][i] - want_raw))
            cmd_err = max(cmd_err, abs(p[ch + "_rad"] - mapped(AXES_A[ch], want_raw)))
    print(f"  A: {len(pil)} pilot rows of {len(act)} frames; max |raw - recorded| {raw_err:g} counts, "
          f"max |pilot command - Python mapping| {cmd_err:.3g} rad")
    check("A: the pilot table is the recorded stick at every frame (exact) and its mapping (1e-12 rad: doubles)",
          len(pil) >= 0.98 * len(act) and raw_err == 0 and cmd_err <= 1e-12, (len(pil), raw_err, cmd_err))
    # The commands flown by the pilot against the recording through the Python mapping, lag 0 or 1 frame.
    expected = {}
    for p, st in zip(pil, states):
        e = trim.copy()
        for i, ch in enumerate(CHANNELS):
            if ch in AXES_A:
                centre = 0.5 * (AXES_A[ch][1] + AXES_A[ch][2])  # an axis that has not reported yet
                e[i] += mapped(AXES_A[ch], st.get((EV_ABS, AXES_A[ch][0]), centre))
        expected[int(p["frame"])] = e
    flown = [a for a in act if a["source"] == 1]
    worst, lags = 0.0, [0] * (len(LAGS) + 1)
    mapped_channels = [i for i, ch in enumerate(CHANNELS) if ch in AXES_A]
    for a in flown:
        k = int(a["frame"])
        errs = [np.max(np.abs(command(a)[mapped_channels] - expected[k - lag][mapped_channels]))
                if k - lag in expected else np.inf for lag in LAGS]
        lag = int(np.argmin(errs))
        lags[lag if errs[lag] <= 1e-9 else len(LAGS)] += 1
        worst = max(worst, errs[lag])
    n_pilot = len(flown)
    # Switch on at tau 2.005 s: applied at frame 201; the pilot's weight reaches 1 after blend_s / dt frames.
    want_pilot = round((6.0 - 2.0 - blend_s) / DT)
    print(f"  A: {n_pilot} frames flown by the pilot (about {want_pilot} expected); max |command - (trim + "
          f"mapping(recorded stick))| {worst:.3g} rad; frames by lag 0, 1, 2, 3: {lags[:-1]}, none: {lags[-1]}")
    check("A: every frame the pilot flew is the recorded stick through the mapping (1e-9 rad), lag <= 3 frames",
          abs(n_pilot - want_pilot) <= 5 and worst <= 1e-9 and lags[-1] == 0, (n_pilot, worst, lags))
    # The roll doublet's sign: a1 sign -1, so stick right (+400 counts) is a1 < trim, a roll to the left (p < 0).
    tb = by_frame(tru)
    p_first = np.mean([tb[k]["rates_body_rad_s"][0] for k in range(320, 350) if k in tb])
    p_second = np.mean([tb[k]["rates_body_rad_s"][0] for k in range(370, 400) if k in tb])
    print(f"  A: roll rate in the doublet's halves: {p_first:.4f}, {p_second:.4f} rad/s")
    check("A: the roll rate follows the stick doublet with the mapping's sign (negative, then positive)",
          p_first < -0.02 and p_second > p_first + 0.04, (p_first, p_second))
    # The hand-overs. The law beneath is open loop here (the plant's hover trim, constant: the summary's
    # hover_trim_rad), so that the blend is seen alone: a pilot offset m_k from the trim is flown as w_k m_k.
    ab = by_frame(act)
    frames = sorted(ab)
    ctrl_err = max(np.max(np.abs(command(ab[k]) - trim)) for k in range(0, 200) if k in ab)
    check("A: before the hand-over the open-loop law flies the hover trim (1e-12 rad)", ctrl_err <= 1e-12, ctrl_err)
    u = np.array([command(ab[k]) for k in frames])
    jumps = np.abs(np.diff(u, axis=0))[:, mapped_channels].max(axis=1)  # jumps[i]: into frame frames[i+1]
    jump_at = dict(zip(frames[1:], jumps))
    nb = int(round(blend_s / DT))
    pilot_off = {k: v - trim for k, v in expected.items()}  # the pilot's offsets m_k
    normal_pilot = max(np.max(np.abs(pilot_off[k] - pilot_off[k - 1])[mapped_channels]) for k in range(260, 295))
    for label, start in (("controller -> pilot", 201), ("pilot -> controller", 601)):
        window = [k for k in range(start - 2, start + nb + 4) if k in jump_at]
        # A switch without blend steps by the whole offset; the blend moves w by dt / blend_s a frame, so
        # |u_k - u_k-1| <= |m| dt / blend_s + max |m_k - m_k-1| (the stick's own change), + 1e-12 for the doubles.
        step = max(np.max(np.abs(pilot_off[k][mapped_channels])) for k in window if k in pilot_off)
        moving = max(np.max(np.abs(pilot_off[k] - pilot_off[k - 1])[mapped_channels]) for k in window
                     if k in pilot_off and k - 1 in pilot_off)
        bound = step * DT / blend_s + moving + 1e-12
        worst_jump = max(jump_at[k] for k in window)
        # Frames of the blend: neither the law's trim nor the pilot's (source 0 with the command off the trim).
        blended = sum(1 for k in window if ab[k]["source"] == 0 and abs(ab[k]["coll_mr_rad"] - trim[0]) > 1e-12)
        print(f"  A: hand-over {label} at frame {start}: max per-frame jump {worst_jump:.3g} rad ({blended} frames "
              f"blending over {blend_s} s), bound {bound:.3g}; a switch without blend: {step:.3g} rad; normal "
              f"per-frame change with the pilot flying: {normal_pilot:.3g} rad")
        check(f"A: hand-over {label}: no step (max jump <= the blend's bound, and < step / 10)",
              worst_jump <= bound and worst_jump < step / 10 and abs(blended - (nb - 1)) <= 1,
              (worst_jump, bound, step, blended))
    check("A: the run summary counts the hand-overs and no fault",
          pilot_summary.get("handovers_to_pilot") == 1 and pilot_summary.get("handovers_to_controller") == 1
          and pilot_summary["faults"].get("axis_frozen") == 0 and pilot_summary["faults"].get("device_lost") == 0,
          pilot_summary)


def test_frozen_axis_with_sas():
    blend_s, freeze_s = 0.3, 0.5
    sas = {"k_p": 0.01, "k_q": 0.02}
    map_path = os.path.join(TMP, "b.toml")
    open(map_path, "w").write(map_text(AXES_A, freeze_s, blend_s, sas))
    duration = 6.0
    # Pilot at 1 s; ABS_Y (b1) stops at 2 s; to the controller at 4 s and back to the pilot at 4.5 s.
    events = stream(duration, lambda ch, t: {"a1": 1023, "b1": 0, "coll_mr": 128}[ch], [1.0, 4.0, 4.5],
                    stop_axis=(ABS_Y, 2.0))
    dev = os.path.join(TMP, "b.events")
    with open(dev, "wb") as f:
        for e in events:
            f.write(record(*e))
    r, s, out = run("b", dev, map_path, duration)
    ps = s.get("pilot", {})
    check("B: the run with a frozen axis completes", r.returncode == 0 and s.get("ok"), (r.returncode, r.stderr[-600:]))
    if r.returncode != 0 or not ps:
        return
    act, pil, sen, tru = tables(out)
    # The freeze rule, again: with the pilot selected, an axis unchanged for more than freeze_s since the later of
    # its last change and the hand-over is frozen; latched until the switch goes to the controller.
    times = [float(p["sim_time_s"]) for p in pil]
    states = replay_state(events, times)
    last_change, engaged, prev, selected, fault, want_faults = None, None, None, False, False, []
    for p, st in zip(pil, states):
        t = float(p["sim_time_s"])
        v = st.get((EV_ABS, ABS_Y))
        if v != prev:
            last_change, prev = t, v
        sw = st.get((EV_KEY, BTN_TRIGGER), 0) == 1
        if sw and not selected:
            engaged = t
        selected = sw
        if not selected:
            fault = False
        if selected and not fault and t - max(last_change, engaged) > freeze_s:
            fault = True
            want_faults.append(int(p["frame"]))
    got_faults = [int(b["frame"]) for a, b in zip(pil[:-1], pil[1:]) if b["fault"] == 2 and a["fault"] != 2]
    print(f"  B: frozen-axis faults at frames {got_faults} (the rule gives {want_faults}); frozen channel "
          f"{set(int(p['frozen_channel']) for p in pil if p['fault'] == 2)}; summary {ps['faults']}; "
          f"fallback frames {ps['fallback_frames']}")
    check("B: the frozen axis (b1) is found at the frames the freeze rule gives, twice (cleared by the switch)",
          got_faults == want_faults and len(want_faults) == 2 and
          all(int(p["frozen_channel"]) == 1 for p in pil if p["fault"] == 2), (got_faults, want_faults))
    check("B: the run summary counts 2 frozen-axis faults and the fallback frames",
          ps["faults"].get("axis_frozen") == 2 and ps["faults"].get("device_lost") == 0 and
          ps["fallback_frames"] >= (4.0 - 2.51) / DT + (6.0 - 5.02) / DT - 10, ps)
    ab = by_frame(act)
    u = {k: command(ab[k])[:3] for k in ab}
    jump = lambda ks: max(np.max(np.abs(u[k] - u[k - 1])) for k in ks if k in u and k - 1 in u)
    nb = int(round(blend_s / DT))
    print(f"  B: the hover law's own per-frame change (sensor noise through its gains): max {jump(range(20, 100)):.3g} "
          f"rad; at the fallback (frames {want_faults[0]}-{want_faults[0] + nb + 2}): max {jump(range(want_faults[0], want_faults[0] + nb + 3)):.3g} rad")
    hold = [ab[k]["source"] for k in range(want_faults[0] + int(blend_s / DT) + 1 + len(LAGS), 400) if k in ab]
    check("B: after the fault and the blend the controller's hold flies", hold and all(x == 0 for x in hold), hold[:5])
    # SAS: every frame the pilot flew, command - trim - mapping = (-k_p p, +k_q q) of the sensors' gyro in that frame.
    trim = np.array(ps["hover_trim_rad"])
    sb, pb = by_frame(sen), by_frame(pil)
    worst, n = 0.0, 0
    for a in act:
        k = int(a["frame"])
        if a["source"] != 1 or k not in sb:
            continue
        g = sb[k]["gyro_rad_s"]
        sas_want = {"a1": -sas["k_p"] * g[0], "b1": sas["k_q"] * g[1], "coll_mr": 0.0}
        errs = []
        for lag in LAGS:
            if k - lag not in pb:
                continue
            e = 0.0
            for i, ch in enumerate(CHANNELS):
                if ch in AXES_A:
                    e = max(e, abs(a[ch + "_rad"] - trim[i] - pb[k - lag][ch + "_rad"] - sas_want[ch]))
            errs.append(e)
        worst, n = max(worst, min(errs)), n + 1
    print(f"  B: {n} frames with SAS; max |command - trim - stick - SAS(gyro)| {worst:.3g} rad")
    check("B: SAS adds -k_p p to a1 and +k_q q to b1 from the frame's gyro (1e-9 rad)", n > 50 and worst <= 1e-9,
          (n, worst))


def test_lost_device():
    map_path = os.path.join(TMP, "c.toml")
    open(map_path, "w").write(map_text(AXES_A, 0, 0.2))
    fifo = os.path.join(TMP, "c.fifo")
    os.mkfifo(fifo)

    def writer():  # a live device: events at 100 Hz of wall time for 4 s after the pilot opened it, then gone
        with open(fifo, "wb", buffering=0) as f:
            t0 = time.monotonic()
            f.write(record(0, EV_KEY, BTN_TRIGGER, 1) + record(0, EV_SYN, SYN_REPORT, 0))
            j = 0
            while time.monotonic() - t0 < 4.0:
                f.write(b"".join(record(j * 10000, EV_ABS, c, v + j % 2)
                                 for c, v in ((ABS_X, 1023), (ABS_Y, 0), (ABS_Z, 128))) +
                        record(j * 10000, EV_SYN, SYN_REPORT, 0))
                j += 1
                time.sleep(0.01)

    th = threading.Thread(target=writer, daemon=True)
    th.start()
    r, s, out = run("c", fifo, map_path, 7.0)
    th.join(timeout=10)
    ps = s.get("pilot", {})
    check("C: the run whose device is lost completes", r.returncode == 0 and s.get("ok"), (r.returncode, r.stderr[-600:]))
    if r.returncode != 0 or not ps:
        return
    act, pil, _, _ = tables(out)
    print(f"  C: summary faults {ps['faults']}, fallback frames {ps['fallback_frames']}, "
          f"frames flown by the pilot {ps['pilot_frames']}")
    check("C: the lost device is counted once, with its reason",
          ps["faults"].get("device_lost") == 1 and "writer closed" in ps["faults"].get("lost_reason", ""), ps["faults"])
    last = [a["source"] for a in act[-100:]]
    check("C: the last second is the controller's hold, the pilot table says device lost",
          all(x == 0 for x in last) and all(p["fault"] == 1 and not p["valid"] for p in pil[-100:]),
          (last[:3], [int(p["fault"]) for p in pil[-3:]]))


RECONNECT_GAP_S = 1.0  # how long the FIFO is gone (removed) between its two writers [s]


def test_reconnect():
    """E. A FIFO whose writer closes and whose path is removed, then made again 1 s later with a new writer: the
    pilot service retries with its bounded backoff (50 ms doubling to 1 s), the device is back when the new writer's
    bytes arrive, and the controller hands back from its hold to the pilot with the blend, without a step."""
    blend_s = 0.3
    map_path = os.path.join(TMP, "e.toml")
    open(map_path, "w").write(map_text(AXES_A, 0, blend_s))
    fifo = os.path.join(TMP, "e.fifo")
    os.mkfifo(fifo)
    done = threading.Event()
    a1_raw = 1023 + 300  # the stick held right: the pilot's a1 is off the trim, so that a step would show

    def feed(f, j):
        f.write(b"".join(record(j * 10000, EV_ABS, c, v + j % 2)
                         for c, v in ((ABS_X, a1_raw), (ABS_Y, 0), (ABS_Z, 128))) +
                record(j * 10000, EV_SYN, SYN_REPORT, 0))

    def writer():
        with open(fifo, "wb", buffering=0) as f:  # the first writer: 3 s, then the path is removed and it closes
            t0 = time.monotonic()
            f.write(record(0, EV_KEY, BTN_TRIGGER, 1) + record(0, EV_SYN, SYN_REPORT, 0))
            j = 0
            while time.monotonic() - t0 < 3.0:
                feed(f, j)
                j += 1
                time.sleep(0.01)
            os.unlink(fifo)
        time.sleep(RECONNECT_GAP_S)
        os.mkfifo(fifo)
        try:
            with open(fifo, "wb", buffering=0) as f:  # blocks until the pilot service reopens the path
                f.write(record(0, EV_KEY, BTN_TRIGGER, 1) + record(0, EV_SYN, SYN_REPORT, 0))
                while not done.is_set():
                    feed(f, j)
                    j += 1
                    time.sleep(0.01)
        except BrokenPipeError:  # the run ended first
            pass

    th = threading.Thread(target=writer, daemon=True)
    th.start()
    r, s, out = run("e", fifo, map_path, 9.0, ("--controller", "open-loop"))
    done.set()
    th.join(timeout=10)
    ps = s.get("pilot", {})
    check("E: the run whose device is lost and comes back completes", r.returncode == 0 and s.get("ok"),
          (r.returncode, r.stderr[-600:]))
    if r.returncode != 0 or not ps:
        return
    f = ps["faults"]
    outage = f.get("outages", [{}])[0] if f.get("outages") else {}
    # Attempts while the path is gone: at 0.05, 0.15, 0.35, 0.75 s after the loss (the backoff's doubling), the
    # next at 1.55 s finds it. A loaded machine may add one; a busy loop would fail thousands of times.
    print(f"  E: faults {json.dumps({k: f[k] for k in ('device_lost', 'reconnects', 'reopen_failures', 'reopen_error', 'lost_at_end')})}; "
          f"outage {outage}; hand-overs to the pilot {ps['handovers_to_pilot']}")
    check("E: one loss and one reconnect counted, the device not lost at the end",
          f.get("device_lost") == 1 and f.get("reconnects") == 1 and not f.get("lost_at_end"), f)
    check("E: bounded backoff: 3 to 8 failed reopen attempts over the 1 s gap (50 ms doubling to 1 s: 4), no busy loop",
          3 <= f.get("reopen_failures", 0) <= 8, f.get("reopen_failures"))
    check("E: the outage is the gap plus at most the backoff's bound (1 s) and 0.5 s of scheduling",
          RECONNECT_GAP_S <= outage.get("outage_s", -1) <= RECONNECT_GAP_S + 1.0 + 0.5, outage)
    act, pil, _, _ = tables(out)
    pb, ab = by_frame(pil), by_frame(act)
    faults = [(int(p["frame"]), int(p["fault"])) for p in pil]
    lost_k = next((k for k, fl in faults if fl == 1), None)
    back_k = next((k for k, fl in faults if lost_k is not None and k > lost_k and fl == 0), None)
    check("E: the pilot table has the loss and the return", lost_k is not None and back_k is not None, (lost_k, back_k))
    if lost_k is None or back_k is None:
        return
    pilot_after = [k for k in ab if k > back_k and ab[k]["source"] == 1]
    print(f"  E: device lost at frame {lost_k}, back at frame {back_k}; the pilot flies again from frame "
          f"{min(pilot_after) if pilot_after else None} (blend {blend_s} s = {int(round(blend_s / DT))} frames)")
    check("E: the pilot table says lost during the outage and valid again after it; the pilot flies again",
          all(pb[k]["fault"] == 1 and not pb[k]["valid"] for k in range(lost_k, back_k) if k in pb) and
          pilot_after and min(pilot_after) - back_k <= int(round(blend_s / DT)) + 1 + len(LAGS) and
          ps["handovers_to_pilot"] == 2, (lost_k, back_k, pilot_after[:1], ps["handovers_to_pilot"]))
    # The step a switch without blend would make: the pilot's offset m of each channel. With the open-loop law
    # (constant trim) the command is trim + w m: u_k - u_k-1 = (w_k - w_k-1) m_k + w_k-1 (m_k - m_k-1), so per channel
    # |u_k - u_k-1| <= (|m| + d) dt / blend_s + d, d the largest per-frame change of the stick's mapping (its dither).
    trim = np.array(ps["hover_trim_rad"])
    held = {"a1": a1_raw, "b1": 0, "coll_mr": 128}
    off = np.zeros(4)
    dither = np.zeros(4)
    for i, ch in enumerate(CHANNELS):
        if ch in held:
            off[i] = mapped(AXES_A[ch], held[ch])
            dither[i] = abs(mapped(AXES_A[ch], held[ch] + 1) - off[i])
    frames = sorted(ab)
    u = {k: command(ab[k]) for k in frames}
    for label, start in (("pilot -> hold at the loss", lost_k), ("hold -> pilot at the reconnect", back_k)):
        window = [k for k in range(start - 2, start + int(round(blend_s / DT)) + 6) if k in u and k - 1 in u]
        worst = np.max([np.abs(u[k] - u[k - 1]) for k in window], axis=0)
        bound = (np.abs(off) + dither) * DT / blend_s + dither + 1e-12
        fmt = lambda v: "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
        print(f"  E: {label} (frame {start}): max per-frame change per channel (coll_mr, b1, a1, coll_tr) "
              f"{fmt(worst)} rad; bound (|offset| + dither) dt / blend_s + dither {fmt(bound)}; a switch without "
              f"blend: {fmt(np.abs(off))}")
        # b1's offset (0.001 rad) is not above its 1-count dither (0.0001 rad): the step / 10 check is on a1, coll_mr.
        check(f"E: {label}: no step (each channel's max change <= the blend's bound; a1, coll_mr: < their step / 10)",
              np.all(worst <= bound) and worst[0] < abs(off[0]) / 10 and worst[2] < abs(off[2]) / 10,
              (worst, bound, off))
    off = off[2]
    stick_change = dither[2]
    a1_err = max(abs(u[k][2] - trim[2] - off) for k in pilot_after)
    check("E: after the reconnect the pilot's stick is flown: a1 = trim + its mapping (within the 1-count dither)",
          a1_err <= stick_change + 1e-9, a1_err)


ABS_RX = 3
AXES_F = {  # rate mode: (code, raw_min, raw_max, sign, expo, deadband); the [rate] table's full-deflection rates
    "a1": (ABS_X, 0, 2047, 1, 0.0, 0.02), "b1": (ABS_Y, 0, 2047, 1, 0.0, 0.02),
    "coll_mr": (ABS_Z, 0, 2047, 1, 0.0, 0.02), "coll_tr": (ABS_RX, 0, 2047, 1, 0.0, 0.02)}
RATE_F = {"p_rad_s": 0.5, "q_rad_s": 0.5, "r_rad_s": 0.5, "climb_m_s": 1.0}
P_STEP_RAD_S = 0.1  # the roll-rate command of the doublet's halves [rad/s]


def rate_map_text(blend_s):
    t = ""
    for ch, (code, lo, hi, sign, expo, db) in AXES_F.items():
        name = {ABS_X: "ABS_X", ABS_Y: "ABS_Y", ABS_Z: "ABS_Z", ABS_RX: "ABS_RX"}[code]
        t += (f"[channel.{ch}]\naxis = \"{name}\"\nraw_min = {lo}\nraw_max = {hi}\nsign = {sign}\nexpo = {expo}\n"
              f"deadband = {db}\n\n")
    t += f"[switch]\nevent = \"BTN_TRIGGER\"\npilot_when = \"high\"\n\n[handover]\nblend_s = {blend_s}\n\n[rate]\nenabled = true\n"
    return t + "".join(f"{k} = {v}\n" for k, v in RATE_F.items())


def shaped(axis, raw):
    """sign * shape(normalize(raw)): docs/pilot.md's mapping without range and trim."""
    _, lo, hi, sign, expo, db = axis
    x = min(1.0, max(-1.0, 2.0 * (raw - lo) / (hi - lo) - 1.0))
    d = 0.0 if abs(x) <= db else np.sign(x) * (abs(x) - db) / (1.0 - db)
    return sign * ((1.0 - expo) * d + expo * d ** 3)


def raw_for(axis, y):
    """The raw count whose shaped value is closest to y (expo 0): the inverse of the mapping, rounded."""
    _, lo, hi, sign, expo, db = axis
    x = np.sign(y) * (db + abs(y) * (1.0 - db))
    return int(round(lo + (x + 1.0) * (hi - lo) / 2.0))


def test_rate_augmentation():
    """F. Rate mode ([rate], --controller nn): the sticks are the NN controller's p, q, r and climb command (thesis
    Ch. 8, Fig. 8.1's pilot input). A replayed roll-rate doublet is flown as a body rate that follows the command
    through the NN's reference model; with the sticks centred (hands off) the attitude is held."""
    blend_s = 0.3
    map_path = os.path.join(TMP, "f.toml")
    open(map_path, "w").write(rate_map_text(blend_s))
    a1 = AXES_F["a1"]
    centre = 1023  # x = -0.0005, inside the 0.02 deadband with its 1-count dither: a hands-off stick is 0
    step_raw = raw_for(a1, P_STEP_RAD_S / RATE_F["p_rad_s"])
    p_step = RATE_F["p_rad_s"] * shaped(a1, step_raw)
    t_on, t_doublet, t_half = 1.0, 4.0, 3.0  # pilot at 1 s; +p for 3 s from 4 s, then -p for 3 s

    def stick(ch, t):
        if ch == "a1":
            return centre + (step_raw - centre if t_doublet <= t < t_doublet + t_half else
                             centre - step_raw if t_doublet + t_half <= t < t_doublet + 2 * t_half else 0)
        return centre

    events = [(0, EV_KEY, BTN_TRIGGER, 0), (0, EV_SYN, SYN_REPORT, 0)]
    state = 0
    duration = 13.0
    for j in range(int(duration / 0.01)):
        tau_us = 5000 + 10000 * j
        t = tau_us / 1e6
        for ch, axis in AXES_F.items():
            v = stick(ch, t)
            events.append((tau_us, EV_ABS, axis[0], v + ((j + axis[0]) % 2 if v == centre else 0)))
        if (t >= t_on) != state:
            state = int(t >= t_on)
            events.append((tau_us, EV_KEY, BTN_TRIGGER, state))
        events.append((tau_us, EV_SYN, SYN_REPORT, 0))
    dev = os.path.join(TMP, "f.events")
    with open(dev, "wb") as f:
        for e in events:
            f.write(record(*e))
    r, s, out = run("f", dev, map_path, duration, ("--controller", "nn"))
    ps = s.get("pilot", {})
    check("F: the rate-mode run completes", r.returncode == 0 and s.get("ok"), (r.returncode, r.stderr[-600:]))
    if r.returncode != 0 or not ps:
        return
    check("F: the summary says the rate augmentation flew", ps.get("augmentation") == "rate", ps.get("augmentation"))
    act, pil, sen, tru = tables(out)
    # The pilot table's rate command against the Python mapping of the recorded stick.
    states = replay_state(events, [float(p["sim_time_s"]) for p in pil])
    err = 0.0
    for p, st in zip(pil, states):
        want = [RATE_F["p_rad_s"] * shaped(a1, st.get((EV_ABS, ABS_X), 1023.5)),
                -RATE_F["q_rad_s"] * shaped(AXES_F["b1"], st.get((EV_ABS, ABS_Y), 1023.5)),
                RATE_F["r_rad_s"] * shaped(AXES_F["coll_tr"], st.get((EV_ABS, ABS_RX), 1023.5))]
        err = max(err, max(abs(a - b) for a, b in zip(p["rate_cmd_rad_s"], want)),
                  abs(p["climb_cmd_m_s"] - RATE_F["climb_m_s"] * shaped(AXES_F["coll_mr"], st.get((EV_ABS, ABS_Z), 1023.5))))
    print(f"  F: the roll-rate step {p_step:.4f} rad/s (stick {step_raw} counts); max |pilot table's rate command - "
          f"Python mapping| {err:.3g}")
    check("F: the pilot table's rate commands are the recorded sticks through the mapping (1e-12: doubles)",
          err <= 1e-12, err)
    tb = by_frame(tru)
    frames = sorted(tb)
    t_arr = np.array([tb[k]["sim_time_s"] for k in frames])
    p_true = np.array([tb[k]["rates_body_rad_s"][0] for k in frames])
    euler = np.array([tb[k]["euler_rad"] for k in frames])
    # The reference model the NN tracks (Fig. 8.1's command filter): first order, tau_p = 0.3 s, of the commanded
    # rate; integrated here exactly (zero-order hold per 10 ms frame) from the stick's command.
    tau_p = 0.3
    cmd = np.array([p_step if t_doublet <= t < t_doublet + t_half else -p_step
                    if t_doublet + t_half <= t < t_doublet + 2 * t_half else 0.0 for t in t_arr])
    ref = np.zeros_like(cmd)
    a = np.exp(-DT / tau_p)
    for i in range(1, len(cmd)):
        ref[i] = a * ref[i - 1] + (1 - a) * cmd[i - 1]
    nn = s.get("nn", {})
    loop_s = nn.get("pch_delay_s", 0.0) + nn.get("pch_lag_s", 0.0)
    print(f"  F: the loop's delay + lag (PCH model from the parameter tables) {loop_s:.4f} s")
    for label, t0 in (("+p", t_doublet), ("-p", t_doublet + t_half)):
        win = (t_arr >= t0) & (t_arr < t0 + t_half)
        late = (t_arr >= t0 + t_half - 1.0) & (t_arr < t0 + t_half)
        sign = 1 if label == "+p" else -1
        rms = float(np.sqrt(np.mean((p_true[win] - ref[win]) ** 2)))
        late_mean = float(np.mean(p_true[late]))
        print(f"  F: {label} half ({t_half} s): rms |p - reference model| {rms:.4f} rad/s; mean p over its last second "
              f"{late_mean:.4f} rad/s (reference model {float(np.mean(ref[late])):.4f}, command {sign * p_step:.4f})")
        # In the last second the reference model has settled (its own error e^(-2 s / 0.3 s) < 0.2 %). What is left
        # is the rate loop's error against what the thesis's inversion leaves out (x1 = 0: the flybar's rate
        # feedback, F(p, beta_s_cr) = 304 1/s^2, and the dihedral F(p, v) = -1.43 1/(m s) of `helisim linearize`),
        # which its PI (Ki = 6 1/s^2) and the NN take out only over seconds. The band [0.4, 1.2] of the command is
        # not a model of that loop: it fails a stick that does not reach the NN (p ~ 0), a wrong sign, or a wrong
        # scale (x2 or x0.5 of [rate] p_rad_s).
        check(f"F: {label}: the body rate follows the commanded rate: mean p over the last second in [0.4, 1.2] of "
              f"the command, rms error to the reference model over the half < 0.6 of the command",
              0.4 * p_step <= sign * late_mean <= 1.2 * p_step and rms < 0.6 * p_step, (late_mean, rms, p_step))
    hold = (t_arr >= t_on + blend_s + 0.5) & (t_arr < t_doublet)
    k_on = int(np.argmin(np.abs(t_arr - (t_on + blend_s))))
    drift = float(np.max(np.abs(euler[hold][:, :2] - euler[k_on, :2])))
    yaw = float(np.max(np.abs(euler[hold][:, 2] - euler[k_on, 2])))
    print(f"  F: hands off ({t_on + blend_s + 0.5:.1f}-{t_doublet:.1f} s): max |phi, theta - at the hand-over| "
          f"{drift:.4f} rad, |psi - at the hand-over| {yaw:.4f} rad")
    # A centred stick commands 0 rad/s: the RCAH holds the attitude reference the hand-over left. The hold loop sees
    # the AHRS's attitude, whose sample noise is 0.2 deg (libs/sensors' r50 default): 1 deg (0.0175 rad) is 5 sigma.
    check("F: hands off the attitude is held: roll, pitch and heading within 1 deg (5 sigma of the AHRS noise)",
          drift <= 0.0175 and yaw <= 0.0175, (drift, yaw))
    check("F: the pilot flew (source PILOT) from the blend's end to the run's end, no fault",
          ps["pilot_frames"] >= (duration - t_on - blend_s) / DT - 20 and ps["faults"]["device_lost"] == 0, ps)


def test_bad_input():
    good = os.path.join(TMP, "good.toml")
    open(good, "w").write(map_text(AXES_A, 1.0, 0.4))
    dev = os.path.join(TMP, "centre.events")
    with open(dev, "wb") as f:
        for e in stream(0.5, lambda ch, t: {"a1": 1023, "b1": 0, "coll_mr": 128}[ch], []):
            f.write(record(*e))
    bad = os.path.join(TMP, "bad.toml")
    open(bad, "w").write(map_text(AXES_A, 1.0, 0.4).replace("expo = 0.3", "expo = 3"))
    unknown = os.path.join(TMP, "unknown.toml")
    open(unknown, "w").write(map_text(AXES_A, 1.0, 0.4) + "[sas]\nenabled = false\nk_p = 0.01\n")
    rate_map = os.path.join(TMP, "rate.toml")
    open(rate_map, "w").write(rate_map_text(0.3))
    cases = [(["--realtime", "--pilot", dev, "--pilot-map", bad], "bad.toml:6: channel.a1.expo: out of range"),
             (["--realtime", "--pilot", dev, "--pilot-map", unknown], "sas: gains given with enabled = false"),
             (["--pilot", dev, "--pilot-map", good], "real time"),
             (["--realtime", "--pilot-map", good], "give --pilot"),
             (["--realtime", "--pilot", os.path.join(TMP, "nothing"), "--pilot-map", good], "no such device"),
             (["--realtime", "--pilot", dev, "--pilot-map", good, "--omit", "controller"], "helisim-controller"),
             (["--realtime", "--pilot", dev, "--pilot-map", rate_map, "--controller", "hover"],
              "rate: the sticks command the NN law's body rates")]
    for args, why in cases:
        b = subprocess.run([TOOL, "run", "--duration", "0.5", *args], capture_output=True, text=True, timeout=60)
        check(f"bad input ({why}): exit 2 naming it", b.returncode == 2 and why in b.stderr,
              (b.returncode, b.stderr[-300:]))
    d = subprocess.run([TOOL, "run", "--realtime", "--duration", "0.3", "--pilot", dev, "--json", "--out",
                        os.path.join(TMP, "d.h5")], capture_output=True, text=True, timeout=120)
    check("the example mapping deploy/pilot/transmitter.toml (the default --pilot-map) is accepted",
          d.returncode == 0, d.stderr[-300:])


class LaneOutput:
    """sys.stdout while the lanes run: each thread's prints go to its own buffer, written out whole when its test
    ends, so the two lanes' lines do not interleave."""
    local = threading.local()

    def write(self, text):
        buf = getattr(self.local, "buf", None)
        return buf.append(text) if buf is not None else sys.__stdout__.write(text)

    def flush(self):
        sys.__stdout__.flush()


def main():
    test_bad_input()
    # The five real-time runs (13, 9, 8, 7 and 6 s of wall time, each well under half a core) in two lanes, longest
    # first: ~25 s instead of ~46 s. Each run takes its own DDS domain; ctest runs this test alone (RUN_SERIAL).
    tests = [test_rate_augmentation, test_reconnect, test_doublet_and_handover, test_lost_device,
             test_frozen_axis_with_sas]
    lock = threading.Lock()
    sys.stdout = LaneOutput()

    def lane():
        while True:
            with lock:
                if not tests:
                    return
                test = tests.pop(0)
            LaneOutput.local.buf = []
            try:
                test()
            except Exception as e:  # a crash in one test is a failure, the other lane goes on
                check(f"{test.__name__} ran to its end", False, repr(e))
            text, LaneOutput.local.buf = "".join(LaneOutput.local.buf), None
            with lock:
                sys.__stdout__.write(text)
                sys.__stdout__.flush()

    lanes = [threading.Thread(target=lane) for _ in range(2)]
    for t in lanes:
        t.start()
    for t in lanes:
        t.join()
    sys.stdout = sys.__stdout__
    failed = RESULTS.count(False)
    if not failed:
        shutil.rmtree(TMP, ignore_errors=True)  # kept for a look when something failed
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    if TOOL == "--write-stream":
        os.makedirs(sys.argv[2], exist_ok=True)
        write_a(sys.argv[2])
        sys.exit(0)
    sys.exit(main())

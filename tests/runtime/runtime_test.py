#!/usr/bin/python3
"""The distributed runtime end to end: five service processes over Cyclone DDS on loopback, `helisim run`.

Checks: a lockstep run completes with every frame in every service and in the HDF5 dataset; two runs with one seed
record identical truth; a dataset is never overwritten; a missing controller gives the documented safe command; a
service killed with SIGKILL mid-run ends a lockstep run cleanly within the bounded wait (never a hang); in real time
the run survives a killed controller and recorder, restarts them, and loses no recorded frame; bad options exit 2.
Usage: /usr/bin/python3 tests/runtime/runtime_test.py PATH_TO_HELISIM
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
DEPLOY = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy")
RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def run(*args, timeout=180):
    return subprocess.run([TOOL, "run", "--json", *args], capture_output=True, text=True, timeout=timeout)


def truth(path):
    with h5py.File(path, "r") as f:
        return f["helisim_truth"][:]


def main():
    tmp = tempfile.mkdtemp(prefix="helisim-runtime-")
    a_path, b_path = os.path.join(tmp, "a.h5"), os.path.join(tmp, "b.h5")

    r = run("--duration", "10", "--seed", "7", "--out", a_path)
    s = json.loads(r.stdout) if r.stdout else {}
    check("lockstep run completes", r.returncode == 0 and s.get("ok"), (r.returncode, r.stderr[-400:]))
    services = s.get("services", {})
    check("five services, every frame", set(services) == {"dynamics", "sensors", "terrain", "controller", "recorder"}
          and all(v.get("exit_code") == 0 for v in services.values())
          and all(v.get("frames_done", v.get("frames")) == 1001 for v in services.values()), services)
    check("summary contract", all(k in s for k in ["mode", "duration_s", "wall_s", "real_time_factor", "frames",
                                                   "deadline_misses", "jitter_us", "latency_us", "services", "dataset"]), s.keys())
    with h5py.File(a_path, "r") as f:
        names = list(f.keys())
        t = f["helisim_truth"][:]
        ok = (any("truth" in n for n in names) and {"helisim_sensors", "helisim_ranging", "helisim_actuators"} <= set(names)
              and t.dtype.names[:3] == ("frame", "sim_time_s", "receive_wall_time_s") and len(t) == 1001
              and np.array_equal(t["frame"], np.arange(1001)) and f.attrs["seed"] == 7
              and "WT" in f.attrs["parameters"])
        check("dataset: tables per topic, every frame, metadata", ok, (names, len(t)))
        # The hover controller holds 10 m through the doublets of the default scenario (5 cm: doublets of 0.02 rad).
        down = t["position_ned_m"][:, 2]
        check("hover held at 10 m", np.all(np.abs(down + 10.0) < 0.5), (down.min(), down.max()))
        act = f["helisim_actuators"][:]
        check("every command recorded", len(act) == 1001, len(act))

    # The second run stores its tables uncompressed (--compression 0): the storage changes, not the data.
    r = run("--duration", "10", "--seed", "7", "--out", b_path, "--compression", "0")
    ta, tb = truth(a_path), truth(b_path)
    fields = [n for n in ta.dtype.names if n != "receive_wall_time_s"]
    check("same seed, bit-identical truth", r.returncode == 0 and all(np.array_equal(ta[n], tb[n]) for n in fields))
    with h5py.File(a_path, "r") as fa, h5py.File(b_path, "r") as fb:
        filters = (fa["helisim_truth"].compression, fb["helisim_truth"].compression)
    check("--compression 0: uncompressed tables (default gzip)", filters == ("gzip", None), filters)

    # LZ4 (Debian's hdf5-filter-plugin): the same data in every table, stored with HDF5's filters 2 (shuffle) and
    # 32004 (LZ4, the plugin that h5py's libhdf5 loads to read it back here); compared bit for bit (a ranging
    # channel without a return is NaN).
    lz_path = os.path.join(tmp, "lz4.h5")
    r = run("--duration", "10", "--seed", "7", "--out", lz_path, "--compression", "lz4")
    if r.returncode == 0:
        with h5py.File(a_path, "r") as fa, h5py.File(lz_path, "r") as fl:
            plist = fl["helisim_truth"].id.get_create_plist()
            lz_filters = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
            same = all(fa[t][n].tobytes() == fl[t][n].tobytes() for t in ("helisim_truth", "helisim_sensors",
                                                                   "helisim_actuators", "helisim_ranging")
                       for n in fa[t].dtype.names if n != "receive_wall_time_s")
    check("--compression lz4: shuffle + LZ4 (filters [2, 32004]), every table's data as with gzip",
          r.returncode == 0 and lz_filters == [2, 32004] and same, (r.returncode, r.stderr[-500:]))
    r = run("--duration", "1", "--compression", "zstd")
    check("--compression zstd: refused (exit 2)", r.returncode == 2 and "--compression" in r.stderr, r.stderr[-300:])

    if os.path.exists("/usr/bin/iox-roudi"):
        c_path = os.path.join(tmp, "shm.h5")
        r = run("--duration", "10", "--seed", "7", "--shm", "--out", c_path)
        s = json.loads(r.stdout) if r.stdout else {}
        tc = truth(c_path) if r.returncode == 0 else ta[:0]
        check("shared memory (iceoryx): completes, the same truth as over loopback",
              r.returncode == 0 and s.get("shared_memory") and all(np.array_equal(ta[n], tc[n]) for n in fields),
              (r.returncode, r.stderr[-2000:]))
        # The frame path rides iceoryx; the recorder joins over the loopback, whose reliable DDSI sends again what it
        # missed (over iceoryx the recorder lost 2-10 frames of every stream but the truth in 3 of 250 runs
        # under CPU load; docs/faults.md).
        def shm_readers(summary):
            svc = summary.get("services", {})
            return (svc.get("dynamics", {}).get("readers_on_shared_memory"),
                    svc.get("recorder", {}).get("readers_on_shared_memory"))
        expected = (["helisim/actuators", "helisim/sensors", "helisim/ranging"], [])
        check("shared memory: the dynamics' three answer readers on iceoryx, none of the recorder's",
              shm_readers(s) == expected, shm_readers(s))
        # The same with the user's own configuration turning shared memory on (a lab's --config): the recorder's
        # <SharedMemory> is turned off after it (--no-shared-memory); before, it got the file unchanged.
        r = run("--duration", "2", "--seed", "7", "--shm", "--config", os.path.join(DEPLOY, "cyclonedds-shm.xml"),
                "--out", os.path.join(tmp, "shm_config.h5"))
        got = shm_readers(json.loads(r.stdout) if r.stdout else {})
        check("shared memory from --config: the dynamics' readers on iceoryx, none of the recorder's",
              r.returncode == 0 and got == expected, (r.returncode, got, r.stderr[-500:]))
        # The last frame under CPU load: a service that deleted its participant right after its last answer lost
        # that answer over iceoryx (CI: "frame 1000: not finished within 2 s by: sensors terrain"). With four busy
        # loops on 2 cores the binary before the fix failed so in 7 of 15 runs of 10 s and 4 of 19 of 3 s, the
        # fixed one in 0 of 30; each service now stays until the dynamics has left. Five runs of 3 s (about 14 s):
        # every one completes (the binary before would pass this check in about 0.79^5 = 0.3 of its runs).
        hogs = [subprocess.Popen(["/bin/sh", "-c", "while :; do :; done"]) for _ in range(4)]
        try:
            loaded = [run("--duration", "3", "--seed", "7", "--shm", "--out", os.path.join(tmp, f"shm_load{i}.h5"))
                      for i in range(5)]
        finally:
            for h in hogs:
                h.kill()
                h.wait()
        def why(x):
            try:
                s = json.loads(x.stdout)
            except ValueError:
                s = {}
            return (x.returncode, x.stderr[-600:], s.get("failures"), s.get("dataset_missing_frame_runs"), s.get("faults"))
        check("shared memory under CPU load: every run answers its last frame",
              all(x.returncode == 0 for x in loaded), [why(x) for x in loaded if x.returncode != 0])
    r = run("--duration", "2", "--out", a_path)
    s = json.loads(r.stdout) if r.stdout else {}
    check("an existing dataset is never overwritten", r.returncode == 0 and s.get("dataset") == os.path.join(tmp, "a.1.h5")
          and len(truth(a_path)) == 1001, s.get("dataset"))

    r = run("--duration", "3", "--omit", "controller", "--out", os.path.join(tmp, "noctl.h5"))
    s = json.loads(r.stdout) if r.stdout else {}
    d = s.get("services", {}).get("dynamics", {})
    check("--omit controller: the safe command every frame, counted", r.returncode == 0 and d.get("stale_frames") == 300, d)

    # SIGKILL the controller mid-run: the dynamics reports it within its bounded frame wait, everyone exits.
    env = dict(os.environ)
    start = time.monotonic()
    proc = subprocess.Popen([TOOL, "run", "--json", "--duration", "600", "--out", os.path.join(tmp, "kill.h5")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    time.sleep(4.0)
    # This run's controller only: the runner's child of that name.
    subprocess.run(["pkill", "-9", "-P", str(proc.pid), "-f", "helisim-controller"], capture_output=True)
    out, err = proc.communicate(timeout=60)
    elapsed = time.monotonic() - start
    s = json.loads(out) if out else {}
    d = s.get("services", {}).get("dynamics", {})
    check("killed controller: run ends cleanly, reported", proc.returncode != 0 and "controller" in d.get("failure", "")
          and elapsed < 40 and all(v.get("exit_code") != -1 for v in s.get("services", {}).values()),
          (proc.returncode, d.get("failure"), elapsed, err[-300:]))

    # Real time: kill -9 the controller, later the recorder. The others keep running and the run reports both; the
    # dynamics flies the safe command while commands are stale; each is restarted 3 s later (--restart-delay) and
    # rejoins within 2 s; the restarted recorder's file has every frame (the writers' 10 s of history covers the gap)
    # and the killed one's file stays readable.
    rt_path = os.path.join(tmp, "faults.h5")
    proc = subprocess.Popen([TOOL, "run", "--json", "--realtime", "--stall-probe", "--scenario", "builtin:hover",
                             "--duration", "20", "--restart-delay", "3", "--out", rt_path], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    time.sleep(5.0)
    subprocess.run(["pkill", "-9", "-P", str(proc.pid), "-f", "helisim-controller"], capture_output=True)
    time.sleep(4.0)
    subprocess.run(["pkill", "-9", "-P", str(proc.pid), "-f", "helisim-recorder"], capture_output=True)
    out, err = proc.communicate(timeout=120)
    s = json.loads(out) if out else {}
    faults = {f["service"]: f for f in s.get("faults", [])}
    services = s.get("services", {})
    d = services.get("dynamics", {})
    check("real time, kill -9 controller and recorder: the run survives, both reported",
          proc.returncode == 0 and s.get("frames") == 2001 and set(faults) == {"controller", "recorder"}
          and all(f["exit_code"] == 128 + signal.SIGKILL for f in faults.values()), (proc.returncode, faults, err[-500:]))
    check("the others keep running: sensors and terrain answered every frame",
          all(services.get(n, {}).get("frames_done") == 2001 for n in ["sensors", "terrain"]),
          {n: services.get(n, {}).get("frames_done") for n in services})
    # Without a controller from its death to its rejoin (3 s restart delay + the measured rejoin time, which is
    # longer in the sanitizer build): 100 frames a second on the safe command, less the stale limit; 100 of margin.
    down_s = 3.0 + faults.get("controller", {}).get("rejoined_after_s", 0.0)
    check("dynamics: the safe command while commands are stale",
          200 <= d.get("stale_frames", 0) <= 100 * down_s + 100, (down_s, d.get("stale_frames"), d))
    # The stall probe ran beside it: every deadline miss is logged and given one cause, and the counts add up.
    platform = s.get("platform", {})
    causes = platform.get("deadline_miss_causes", {})
    log = platform.get("deadline_misses", [])
    check("real time: the stall probe watched every CPU and every deadline miss has a cause",
          len(platform.get("probe", {}).get("cpus", [])) == os.cpu_count()
          and all(c["wakeups"] > 15000 for c in platform["probe"]["cpus"])  # 1 kHz for the 20 s run, at least
          and sum(causes.values()) == s.get("deadline_misses") == len(log)
          and all(m["cause"] in causes and m["late_ms"] > 10.0 for m in log), platform)
    check("restarted services rejoin within 2 s",
          all(f.get("restarted") and 0.0 <= f.get("rejoined_after_s", -1) < 2.0 for f in faults.values()), faults)
    parts = s.get("dataset_parts", [])
    ok = len(parts) == 2 and s.get("dataset") == parts[-1]
    if ok:
        with h5py.File(parts[0], "r") as f:
            first = f["helisim_truth"]["frame"]
        with h5py.File(parts[1], "r") as f:
            t = f["helisim_truth"]["frame"]
            ok = (np.array_equal(t, np.arange(2001)) and f.attrs["continues_from"] == parts[0]
                  and len(f["helisim_sensors"]) == 2001 and len(first) > 0)
    check("restarted recorder: its file has every frame; the killed one's file is readable", ok, (parts, s.get("dataset")))

    scenario = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy", "scenarios",
                            "hover_lateral_doublets.toml")
    r = run("--scenario", scenario, "--duration", "4", "--out", os.path.join(tmp, "scenario.h5"))
    s = json.loads(r.stdout) if r.stdout else {}
    ok = r.returncode == 0 and s.get("frames") == 401 and s.get("seed") == 11
    if ok:
        with h5py.File(s["dataset"], "r") as f:
            t = f["helisim_truth"][:]
            ok = abs(t["position_ned_m"][0, 2] + 5.0) < 1e-9 and f.attrs["parameter_source"] == "r50-avionics"
    check("scenario file: its aircraft, altitude and seed; --duration overrides it", ok, (r.returncode, r.stderr[-300:]))
    # Ground effect in the recorded data: a descent from 5 m to a 1 m hover over flat ground. The hover controller's
    # integrators find the collective that holds 1 m; the model says it is the trim in ground effect at 1 m.
    ge_scenario = os.path.join(os.path.dirname(scenario), "descent_to_1m_ground_effect.toml")
    r = run("--scenario", ge_scenario, "--out", os.path.join(tmp, "ge.h5"))
    s = json.loads(r.stdout) if r.stdout else {}
    tr = subprocess.run([TOOL, "trim", "--altitude-agl", "1", "--json"], capture_output=True, text=True, timeout=60)
    trim_ige = json.loads(tr.stdout) if tr.returncode == 0 else {}
    ok = r.returncode == 0 and trim_ige
    detail = (r.returncode, r.stderr[-300:], tr.stderr[-200:])
    if ok:
        with h5py.File(s["dataset"], "r") as f:
            t = f["helisim_truth"][:]
        height = -t["position_ned_m"][:, 2]
        coll = t["controls_applied_rad"][:, 0]
        settled = slice(len(t) - 500, len(t))  # the last 5 s, 10 s after the descent ended
        start_coll, end_coll = coll[:100].mean(), coll[settled].mean()
        want_coll = trim_ige["controls"]["coll_mr"]
        want_ratio = trim_ige["ground_effect"]["thrust_ratio"]
        ratio = t["ground_effect_thrust_ratio"][settled].mean()
        detail = dict(height=height[settled].mean(), start_coll=start_coll, end_coll=end_coll, want_coll=want_coll,
                      ratio=ratio, want_ratio=want_ratio)
        print(f"  descent to 1 m: {detail}")
        # Height within 3 cm of the setpoint; collective within 10 % of the ground-effect change (about 0.005 rad)
        # of the trim in ground effect, and at least 80 % of that change below the collective at 5 m; the recorded
        # ratio within 0.005 of the trim's (the hub height moves with the attitude the doublet-free hover holds).
        ok = (abs(height[settled].mean() - 1.0) < 0.03 and abs(end_coll - want_coll) < 0.1 * (start_coll - want_coll)
              and start_coll - end_coll > 0.8 * (start_coll - want_coll) and abs(ratio - want_ratio) < 0.005
              and want_ratio > 1.05)
    check("descent to a 1 m hover: the recorded collective falls as the ground effect says", ok, detail)

    # Turbulence through the runtime: the dynamics' Dryden gusts (libs/disturbances) as the recorder stored them.
    # Same seed, same gusts; the recorded spectra match the MIL-F-8785C low-altitude forms, written here again.
    turb = os.path.join(os.path.dirname(os.path.abspath(__file__)), "turbulence.toml")
    gusts = []
    for name, duration in [("turb_a.h5", "300"), ("turb_b.h5", "20")]:
        r = run("--params", turb, "--scenario", "builtin:hover", "--duration", duration, "--seed", "4",
                "--out", os.path.join(tmp, name))
        s = json.loads(r.stdout) if r.stdout else {}
        if r.returncode != 0:
            gusts.append(None)
            continue
        with h5py.File(s["dataset"], "r") as f:
            gusts.append((f["helisim_environment"][:], f["helisim_truth"][:]))
    ok = all(g is not None for g in gusts)
    check("turbulence: same seed, the same recorded gusts", ok and np.array_equal(
        gusts[0][0]["gust_body_m_s"][:2000], gusts[1][0]["gust_body_m_s"][:2000]), "runs failed" if not ok else "")
    if ok:
        env, tr = gusts[0]
        phi, theta, psi = (tr["euler_rad"][: len(env), i] for i in range(3))
        g = env["gust_body_m_s"]
        # Body gusts back to NED (transpose of the 3-2-1 rotation), then into the turbulence axes: u along the mean
        # wind, v across it, w down.
        cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
        c = np.array([[ct * cp, ct * sp, -st], [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
                      [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]])  # body from NED, per sample
        ned = np.einsum("jin,nj->ni", c, g)
        mean_wind = env["wind_ned_m_s"].mean(axis=0)
        V = np.linalg.norm(mean_wind)
        along = mean_wind / V
        across = np.array([-along[1], along[0], 0.0])
        turb_uvw = np.stack([ned @ along, ned @ across, ned[:, 2]], axis=1)
        h = np.nanmean(tr["hub_height_agl_m"])
        hf = h / 0.3048
        k = 0.177 + 0.000823 * hf
        sw = 0.1 * 15.4
        su = sv = sw / k**0.4
        Lu = Lv = hf / k**1.2 * 0.3048
        Lw = h
        psd = {
            0: lambda w: su**2 * 2 * Lu / (np.pi * V) / (1 + (Lu * w / V) ** 2),
            1: lambda w: sv**2 * Lv / (np.pi * V) * (1 + 3 * (Lv * w / V) ** 2) / (1 + (Lv * w / V) ** 2) ** 2,
            2: lambda w: sw**2 * Lw / (np.pi * V) * (1 + 3 * (Lw * w / V) ** 2) / (1 + (Lw * w / V) ** 2) ** 2,
        }
        from scipy import signal as sps
        fs, nseg = 100.0, 1024
        segments = (len(turb_uvw) - nseg) // (nseg // 2) + 1
        worst, ok = [], True
        for i in range(3):
            f, pxx = sps.welch(turb_uvw[:, i], fs=fs, window="hann", nperseg=nseg, noverlap=nseg // 2)
            ks = np.arange(-200, 201)
            analytic = np.array([2 * np.pi * psd[i](2 * np.pi * np.abs(fi + ks * fs)).sum() for fi in f])
            edges = 0.2 * 100.0 ** (np.arange(9) / 8)  # 8 bands, 0.2-20 Hz
            dev = 0.0
            for f0, f1 in zip(edges[:-1], edges[1:]):
                sel = (f >= f0) & (f < f1)
                ratio = pxx[sel].mean() / analytic[sel].mean()
                # 5 standard errors of a Welch band mean (Hann, 50 % overlap), plus 5 % for V and h varying
                # with the hover (the generator takes them each frame, the analytic form their means).
                tol = 5 * np.sqrt(1.06 * 1.5 / (segments * sel.sum())) + 0.05
                dev = max(dev, abs(ratio - 1) / tol)
                ok &= abs(ratio - 1) < tol
            worst.append(round(dev, 2))
        var_w = turb_uvw[:, 2].var() / sw**2
        print(f"  turbulence: V {V:.2f} m/s, hub {h:.2f} m; worst band deviation / tolerance u, v, w = {worst}; "
              f"var(w)/sigma_w^2 = {var_w:.3f}")
        # var(w): L_w / V = 2 s, 300 s hold ~150 correlation times, a standard error of ~12 %: 3 of them.
        check("turbulence: recorded gust spectra match the Dryden forms (0.2-20 Hz), var(w) = sigma_w^2",
              ok and abs(var_w - 1) < 0.35, (worst, var_w))

    # The thesis's Figure 8.3 experiment through the DDS loop (builtin:nn-doublets: pitch-rate doublets, inversion
    # model diagonal only x 5, sensor noise and bias, servo lag and delay, Dryden turbulence): the NN must cut the
    # pitch-rate tracking error at least in half (issue 6), with the same seed for both laws.
    tracking = {}
    for law in ["nn", "inversion"]:
        r = run("--scenario", "builtin:nn-doublets", "--controller", law, "--duration", "60", "--seed", "1",
                "--out", os.path.join(tmp, f"nn_{law}.h5"))
        s = json.loads(r.stdout) if r.stdout else {}
        tracking[law] = s.get("tracking", {}) if r.returncode == 0 else {}
    q_nn, q_off = tracking["nn"].get("q_rms", 1e9), tracking["inversion"].get("q_rms", 0.0)
    print(f"  Figure 8.3 over DDS: q_rms NN {q_nn:.3f} rad/s, inversion only {q_off:.3f} rad/s")
    check("Figure 8.3 over DDS: the NN halves the pitch-rate tracking error", q_nn <= 0.5 * q_off, tracking)

    # Waypoint sequencing over DDS (issue 6): three waypoints with heading changes in Dryden turbulence, servo lag and
    # delay, the NN law; each must be reached (1 m, 0.1 rad, held 1 s) and every hold stay inside the radius.
    wp = os.path.join(tmp, "waypoints.toml")
    with open(wp, "w") as f:
        f.write("[run]\nduration_s = 60\nseed = 1\n\n[aircraft]\n"
                "set = [\"actuators.enabled=true\", \"wind.turbulence.enabled=true\"]\n\n[controller]\n"
                "waypoints = [[4.0, 0.0, 10.0, 0.0], [4.0, 4.0, 11.0, 1.5708], [0.0, 0.0, 10.0, 0.0]]\n"
                "waypoint_radius_m = 1.0\nwaypoint_hold_s = 1.0\n")
    r = run("--scenario", wp, "--out", os.path.join(tmp, "waypoints.h5"))
    w = (json.loads(r.stdout) if r.returncode == 0 and r.stdout else {}).get("waypoints", {})
    print(f"  waypoints over DDS: {w.get('reached')} of {w.get('count')}; "
          f"{[(x['reached_at_s'], round(x['max_hold_error_m'], 3)) for x in w.get('list', [])]}")
    check("waypoints over DDS: every waypoint reached within its radius",
          w.get("reached") == 3 and all(x["max_hold_error_m"] <= 1.0 for x in w.get("list", [])), w)

    bad = os.path.join(tmp, "bad.toml")
    with open(bad, "w") as f:
        f.write("[run]\nduration_s = 5\n\n[initial]\naltitude = 3\n")
    r = subprocess.run([TOOL, "run", "--scenario", bad], capture_output=True, text=True, timeout=30)
    check("bad scenario: exit 2, file:line: key", r.returncode == 2 and f"{bad}:5: initial.altitude: unknown key" in r.stderr,
          r.stderr)

    with open(bad, "w") as f:
        f.write("[run]\nduration_s = 5\n\n[controller]\nwaypoints = [[1.0, 2.0, 10.0]]\n")
    r = subprocess.run([TOOL, "run", "--scenario", bad], capture_output=True, text=True, timeout=30)
    check("bad waypoint: exit 2, file:line: key", r.returncode == 2 and f"{bad}:5: controller.waypoints:" in r.stderr,
          r.stderr)

    bad_xml = os.path.join(tmp, "bad.xml")
    with open(bad_xml, "w") as f:
        f.write("<CycloneDDS><Domain>\n<General><Bogus>1</Bogus></General>\n</Domain></CycloneDDS>\n")
    r = subprocess.run([TOOL, "run", "--config", bad_xml, "--duration", "1"], capture_output=True, text=True, timeout=60)
    check("bad DDS configuration: exit 2, Cyclone's element and line", r.returncode == 2 and "Bogus: unknown element" in r.stderr
          and "line 2" in r.stderr, (r.returncode, r.stderr[-400:]))
    r = subprocess.run([os.path.join(BIN, "helisim-controller"), "--config", bad_xml], capture_output=True, text=True,
                       timeout=60)
    check("a service alone with a bad --config: exit 2", r.returncode == 2 and "--config" in r.stderr, r.stderr[-300:])
    # An option only another law reads is refused, not accepted and never flown.
    for args, what in [(["--controller", "hover", "--inversion-error", "fig8.3"], "--inversion-error"),
                       (["--controller", "hover", "--pitch-doublets"], "--pitch-doublets"),
                       (["--controller", "nn", "--terrain", "builtin:hills"], "--terrain"),
                       (["--controller", "hover", "--wind-from", bad_xml], "--wind-from")]:
        r = subprocess.run([os.path.join(BIN, "helisim-controller"), *args], capture_output=True, text=True, timeout=60)
        check(f"helisim-controller {' '.join(args)}: exit 2 naming {what}",
              r.returncode == 2 and what in r.stderr, (r.returncode, r.stderr[-300:]))

    for args, what in [(["--scenario", "builtin:nope"], "builtin"), (["--without", "radar"], "--without"),
                       (["--config", os.path.join(tmp, "missing.xml")], "no such file")]:
        r = subprocess.run([TOOL, "run", *args], capture_output=True, text=True, timeout=30)
        check(f"run {' '.join(args)}: exit 2", r.returncode == 2 and what in r.stderr, (r.returncode, r.stderr))

    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

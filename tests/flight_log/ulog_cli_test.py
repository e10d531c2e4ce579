"""`helisim validate --data FLIGHT.ulg --ulog-map MAP.toml` end to end, on logs written by ulog_writer.py (struct, from
the format spec, independent of the C++ reader):
- a ULog validates like its CSV twin: the same verdict, the same findings in the same order, parameters within a
  tenth of their one-sigma uncertainty;
- bad logs and mappings exit 2 with file:offset: reason (file:line: key: reason for the mapping).

Usage: ulog_cli_test.py HELISIM RECORD_WRITER DEPLOY_MAP [--errors-only]

--errors-only: the bad logs and mappings alone, on one ULog (the sanitizer pass runs this: the reader's memory safety
is in the parsing; one whole validation of the ULog runs the fits; the twins' comparisons run in the Release pass).
"""
import json
import os
import struct
import subprocess
import sys
import tempfile
import tomllib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ulog_writer as uw  # noqa: E402

HELISIM, WRITER, MAP = sys.argv[1], sys.argv[2], sys.argv[3]
ERRORS_ONLY = sys.argv[4:] == ["--errors-only"]
if sys.argv[4:] and not ERRORS_ONLY:
    print(f"ulog_cli_test.py: unknown arguments {sys.argv[4:]}")
    sys.exit(2)
failures = []
mapping = tomllib.load(open(MAP, "rb"))


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run(*args):
    return subprocess.run([HELISIM, *args], capture_output=True, text=True, timeout=600)


COLUMNS = ["t", "coll_mr", "b1", "a1", "coll_tr", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "x", "y", "z",
           "h_agl"]


def write_csv(path, rows):
    with open(path, "w") as fh:
        fh.write(",".join(COLUMNS) + "\n")
        for r in rows:
            fh.write(",".join(repr(r[c]) for c in COLUMNS) + "\n")


def twins(tmp, name, effect, seed):
    """The writer's record (double, x, y, z added), the ULog of its rows, and the ULog's CSV twin: what the mapping
    makes of the logged float32 values, computed by ulog_writer.twin_row."""
    src = os.path.join(tmp, name + "_src.csv")
    # 16 s (8 of validate's 2 s segments): the checks compare three readings of one record with each other, not with
    # the truth, so the record need only be long enough for validate to find its effects (24 s cost 2x the CPU).
    subprocess.run([WRITER, src, effect, "r50", str(seed), "100", "16"], check=True)
    rows = uw.read_csv(src)
    paths = [os.path.join(tmp, name + s) for s in ("_double.csv", ".ulg", ".csv")]
    write_csv(paths[0], rows)
    twin = []
    with open(paths[1], "wb") as fh:
        fh.write(uw.write_record(rows, mapping, twin=twin))
    # The grid's times, as helisim computes them: the first sample's time plus k / rate_hz.
    t0 = (twin[0]["t"] - uw.START_US) * 1e-6
    for k, r in enumerate(twin):
        check(abs(r["t"] - uw.START_US - (t0 + k / 100.0) * 1e6) < 0.5, f"{name}: a 100 Hz record")
        r["t"] = t0 + k / mapping["grid"]["rate_hz"]
    uw.unwrap(twin, "phi")
    uw.unwrap(twin, "psi")
    write_csv(paths[2], twin)
    return paths


with tempfile.TemporaryDirectory() as tmp:
    twin_cases = (("yaw", "yaw_damper", 5), ("delay_damper", "time_delay+yaw_damper", 1))
    for name, effect, seed in twin_cases[:1] if ERRORS_ONLY else twin_cases:
        double_path, ulg_path, csv_path = twins(tmp, name, effect, seed)
        if ERRORS_ONLY:
            # One whole validation of the ULog, so that the sanitizer runs the fits too.
            b = run("validate", "--data", ulg_path, "--ulog-map", MAP, "--json")
            found = [f["effect"] for f in json.loads(b.stdout)["findings"]] if b.returncode == 0 else []
            check(b.returncode == 0 and found[:1] == ["yaw_damper"], f"{name}: ULog validates, damper first: "
                                                                      f"exit {b.returncode} {found} {b.stderr[-300:]}")
            continue
        a = run("validate", "--data", csv_path, "--json")
        b = run("validate", "--data", ulg_path, "--ulog-map", MAP, "--json")
        d = run("validate", "--data", double_path, "--json")
        check(a.returncode == 0 and b.returncode == 0 and d.returncode == 0,
              f"{name}: exits {a.returncode} {b.returncode} {d.returncode}: {b.stderr}")
        if a.returncode or b.returncode or d.returncode:
            continue
        ca, cb, cd = json.loads(a.stdout), json.loads(b.stdout), json.loads(d.stdout)
        fa, fb, fd = ([f["effect"] for f in c["findings"]] for c in (ca, cb, cd))
        print(f"{name}: CSV twin {ca['verdict']} {fa}, ULog {cb['verdict']} {fb}, double CSV {cd['verdict']} {fd}; "
              f"final cost {ca['final']['cost']:.6f} / {cb['final']['cost']:.6f} / {cd['final']['cost']:.6f}")
        check(ca["verdict"] == cb["verdict"] == cd["verdict"], f"{name}: verdicts {ca['verdict']} {cb['verdict']} "
                                                               f"{cd['verdict']}")
        check(fa == fb == fd and fa, f"{name}: findings {fa} vs {fb} vs {fd}")
        check(ca["final"]["cost"] == cb["final"]["cost"], f"{name}: final cost {ca['final']['cost']} vs {cb['final']['cost']}")
        for x, y, z in zip(ca["findings"], cb["findings"], cd["findings"]):
            for key, value in x["parameters"].items():
                sigma, other, orig = x["uncertainty"].get(key), y["parameters"].get(key), z["parameters"].get(key)
                if value is None or other is None or sigma is None:
                    check(value == other, f"{name}: {key} {value} vs {other}")
                    continue
                print(f"  {key}: CSV twin {value:.9g}, ULog {other:.9g} (diff {abs(value - other) / sigma:.2g} sigma), "
                      f"double CSV {orig:.6g} ({abs(orig - other) / sigma:.2g} sigma), sigma {sigma:.3g}")
                # The twin is the logged float32 values mapped in double with the same formulas, on the same grid:
                # the two records are the same numbers (repr round-trips), so the fits must agree to rounding. For
                # scale: rounding the record to float32 (6e-8) moves these fits by up to 0.5 sigma (delay_b1_s).
                check(abs(value - other) <= 1e-9 * sigma, f"{name}: {key} {value} vs {other} (sigma {sigma})")
        # The same with the mapping's default (deploy/ulog/px4.toml): no --ulog-map.
        if name == "yaw":
            c = run("validate", "--data", ulg_path, "--json")
            check(c.returncode == 0 and json.loads(c.stdout)["findings"] == cb["findings"], "default mapping")
            good = open(ulg_path, "rb").read()

    # Bad logs: exit 2, "file:offset: reason", the offset that of the message at fault.
    def short_log(mutate=None, seconds=1.0):
        rows = []
        for k in range(int(seconds * 100) + 1):
            rows.append({c: 0.0 for c in COLUMNS} | {"t": k * 0.01, "coll_mr": 0.1, "h_agl": 10.0})
        return uw.write_record(rows, mapping, extras=False)

    def expect_error(name, data, offset, reason, map_path=MAP):
        path = os.path.join(tmp, name + ".ulg")
        with open(path, "wb") as fh:
            fh.write(data)
        r = run("validate", "--data", path, "--ulog-map", map_path)
        msg = r.stderr.strip()
        check(r.returncode == 2, f"{name}: exit 2, got {r.returncode} ({msg})")
        check(f"{path}:{offset}: " in msg and reason in msg, f"{name}: '{path}:{offset}: ...{reason}' in '{msg}'")
        print(f"{name}: {msg.replace(tmp, 'TMP')}")

    base = short_log()
    # Truncated inside the last message.
    last = len(base) - (3 + 2 + 48)  # actuator_controls_0 is the last message: 3 + 2 + 8 + 8 + 32 bytes
    expect_error("truncated", base[:-10], last, "the log ends inside a message")
    accept = os.path.join(tmp, "accept.toml")
    with open(accept, "w") as fh:
        fh.write(open(MAP).read().replace("accept_truncated = false", "accept_truncated = true"))
    r = run("validate", "--data", os.path.join(tmp, "truncated.ulg"), "--ulog-map", accept, "--json")
    check(r.returncode == 0 and json.loads(r.stdout)["verdict"] == "not_identifiable",
          f"accept_truncated reads the 1 s before the cut: {r.returncode} {r.stdout[:200]} {r.stderr}")
    expect_error("magic", b"ULog\x01\x12\x36" + base[7:], 0, "wrong magic")
    expect_error("header", base[:12], 0, "shorter than the 16-byte ULog header")
    # A data message for msg_id 9, never subscribed.
    w = uw.UlogWriter()
    w.out = bytearray(base)
    at = w.message("D", struct.pack("<HQ", 9, 99))
    expect_error("unknown_id", bytes(w.out), at, "unknown msg_id 9")
    # esc_status refers to esc_report, which this log never defines.
    w = uw.UlogWriter()
    w.flag_bits()
    at = w.format("esc_status", uw.FORMATS["esc_status"])
    w.format("vehicle_attitude", uw.FORMATS["vehicle_attitude"])
    w.subscribe("vehicle_attitude", 0)
    expect_error("undefined_type", bytes(w.out), at, "type 'esc_report' is not defined")
    # An unknown incompatible flag bit: the spec says refuse.
    w = uw.UlogWriter()
    at = w.flag_bits(incompat=0x02)
    expect_error("incompat", bytes(w.out) + base[16:], at, "unknown incompatible flag bits")
    # A mapped field the topic does not have: at the topic's format message.
    fmt_at = base.find(b"vehicle_local_position:") - 3
    bad_map = os.path.join(tmp, "bad_field.toml")
    with open(bad_map, "w") as fh:
        fh.write(open(MAP).read().replace('field = "dist_bottom"', 'field = "dist_ground"'))
    expect_error("missing_field", base, fmt_at, "no field 'dist_ground' in 'vehicle_local_position'", bad_map)
    # A mapped topic that is not logged: at the end of the file (all of it searched).
    no_topic = os.path.join(tmp, "no_topic.toml")
    with open(no_topic, "w") as fh:
        fh.write(open(MAP).read().replace('topic = "vehicle_angular_velocity"', 'topic = "sensor_gyro"'))
    expect_error("missing_topic", base, len(base), "topic 'sensor_gyro' (multi_id 0) is not in the log", no_topic)

    # Bad mappings: file:line: key: reason.
    for name, old, new, expect in (
            ("unknown_key", "unit = \"rad/s\"", "units = \"rad/s\"", "channels.p.units: unknown key"),
            ("wrong_unit", "field = \"xyz[0]\"\nunit = \"rad/s\"", "field = \"xyz[0]\"\nunit = \"m/s\"",
             "channels.p.unit: 'm/s' is not a unit of p"),
            ("no_input", "[channels.coll_tr]", "[channels.unused_tr]", "channels.unused_tr: unknown channel"),
            ("bad_sign", "sign = -1", "sign = -2", "channels.b1.sign: must be 1 or -1")):
        path = os.path.join(tmp, name + ".toml")
        text = open(MAP).read()
        check(old in text, f"{name}: '{old}' in the mapping")
        text = text.replace(old, new, 1)
        with open(path, "w") as fh:
            fh.write(text)
        line = text[: text.index(new)].count("\n") + 1 + (new.count("\n") if name == "wrong_unit" else 0)
        r = run("validate", "--data", os.path.join(tmp, "yaw.ulg"), "--ulog-map", path)
        check(r.returncode == 2 and f"{path}:{line}: {expect}" in r.stderr,
              f"{name}: exit {r.returncode}, '{path}:{line}: {expect}' in '{r.stderr.strip()}'")
    r = run("validate", "--data", os.path.join(tmp, "yaw.csv"), "--ulog-map", MAP)
    check(r.returncode == 2 and "--ulog-map applies to a ULog record" in r.stderr, f"--ulog-map with CSV: {r.stderr}")

if failures:
    print(f"{len(failures)} failure(s)")
    sys.exit(1)
print("all ULog checks passed")

"""A ULog writer for the tests, written from the PX4 "ULog File Format" spec with struct (shares nothing with the
C++ reader): a CSV flight record (t, coll_mr, b1, a1, coll_tr, u, v, w, p, q, r, phi, theta, psi, h_agl, x, y, z)
becomes PX4's topics through the inverse of a mapping file (deploy/ulog/px4.toml).

    ulog_writer.py CSV MAP.toml OUT.ulg

As a module: UlogWriter builds a log message by message (tests use it to make broken logs).
"""
import csv
import math
import struct
import sys
import tomllib

MAGIC = b"ULog\x01\x12\x35"
SYNC = bytes([0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12])
START_US = 3_000_000  # the header's timestamp: logging started 3 s after boot
RECORD_START_US = 15_500_000  # the record's t = 0: 12.5 s into the log

# PX4's formats (field lists as in its uORB messages, cut to what the tests need). esc_status nests esc_report and
# comes first: a type may be used before it is defined.
FORMATS = {
    "esc_status": "uint64_t timestamp;uint8_t esc_count;esc_report[2] esc;uint8_t[3] _padding0",
    "esc_report": "uint32_t esc_errorcount;int32_t esc_rpm",
    "vehicle_angular_velocity": "uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;uint8_t[4] _padding0",
    "vehicle_attitude": "uint64_t timestamp;uint64_t timestamp_sample;float[4] q;float[4] delta_q_reset;"
                        "uint8_t quat_reset_counter;uint8_t[7] _padding0",
    "vehicle_local_position": "uint64_t timestamp;uint64_t timestamp_sample;bool xy_valid;bool z_valid;float x;"
                              "float y;float z;float vx;float vy;float vz;float dist_bottom;bool dist_bottom_valid;"
                              "uint8_t[5] _padding0",
    "actuator_controls_0": "uint64_t timestamp;uint64_t timestamp_sample;float[8] control",
}


class UlogWriter:
    def __init__(self, version=1, start_us=START_US):
        self.out = bytearray(MAGIC + struct.pack("<BQ", version, start_us))
        self.ids = {}

    def message(self, kind, payload):
        self.out += struct.pack("<HB", len(payload), ord(kind)) + payload
        return len(self.out) - len(payload) - 3

    def flag_bits(self, compat=0, incompat=0, appended=(0, 0, 0)):
        return self.message("B", struct.pack("<8B8B3Q", compat, 0, 0, 0, 0, 0, 0, 0, incompat, 0, 0, 0, 0, 0, 0, 0,
                                             *appended))

    def format(self, name, fields):
        return self.message("F", f"{name}:{fields};".encode())

    def info(self, key, value, kind="I", prefix=b""):
        k = key.encode()
        return self.message(kind, prefix + bytes([len(k)]) + k + value)

    def subscribe(self, name, msg_id, multi_id=0):
        self.ids[name] = msg_id
        return self.message("A", struct.pack("<BH", multi_id, msg_id) + name.encode())

    def data(self, name, body):
        return self.message("D", struct.pack("<H", self.ids[name]) + body)

    def string(self, level, t_us, text):
        return self.message("L", struct.pack("<BQ", level, t_us) + text.encode())


def euler_to_q(phi, theta, psi):
    """Z-Y-X Euler angles -> quaternion (w, x, y, z), body to NED."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


def body_to_ned(phi, theta, psi, v):
    """R(phi, theta, psi) v, the body vector in NED."""
    c, s = math.cos, math.sin
    r = [[c(theta) * c(psi), s(phi) * s(theta) * c(psi) - c(phi) * s(psi), c(phi) * s(theta) * c(psi) + s(phi) * s(psi)],
         [c(theta) * s(psi), s(phi) * s(theta) * s(psi) + c(phi) * c(psi), c(phi) * s(theta) * s(psi) - s(phi) * c(psi)],
         [-s(theta), s(phi) * c(theta), c(phi) * c(theta)]]
    return [sum(r[i][j] * v[j] for j in range(3)) for i in range(3)]


def raw_input(mapping, channel, value):
    m = mapping["channels"][channel]
    return (value - m.get("offset", 0.0)) / (m.get("sign", 1) * m.get("scale", 1.0))


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def twin_row(t_us, p, q, r, quat, vn, pos, h_agl, u, mapping):
    """What the mapping makes of one sample's logged (float32) values, computed here in double: the CSV twin."""
    n = math.sqrt(sum(c * c for c in quat))
    w, x, y, z = (c / n for c in quat)
    rot = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
           [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
           [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    body = [sum(rot[j][i] * vn[j] for j in range(3)) for i in range(3)]
    row = {"t": t_us, "p": p, "q": q, "r": r,
           "phi": math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
           "theta": math.asin(max(-1.0, min(1.0, 2 * (w * y - x * z)))),
           "psi": math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
           "u": body[0], "v": body[1], "w": body[2], "x": pos[0], "y": pos[1], "z": pos[2], "h_agl": h_agl}
    for c, raw in zip(("a1", "b1", "coll_tr", "coll_mr"), u):
        m = mapping["channels"][c]
        row[c] = m.get("sign", 1) * m.get("scale", 1.0) * raw + m.get("offset", 0.0)
    return row


def write_record(rows, mapping, extras=True, twin=None):
    """The log of a record's rows (dicts of floats), returned as bytes. extras: the messages a parser must read
    past (info, parameters, strings, sync, an unknown type, a nested topic). twin: a list that receives the rows the
    mapping makes of the logged values (twin_row)."""
    w = UlogWriter(version=1)
    w.flag_bits()
    for name, fields in FORMATS.items():
        w.format(name, fields)
    w.info("char[3] sys_name", b"PX4")
    w.info("char[7] ver_hw", b"SITL_R5")
    w.info("char[9] perf_top", b"part one ", kind="M", prefix=b"\x00")
    w.info("char[8] perf_top", b"part two", kind="M", prefix=b"\x01")
    w.info("int32_t SYS_AUTOSTART", struct.pack("<i", 4001), kind="P")
    w.info("float MC_ROLL_P", struct.pack("<f", 6.5), kind="P")
    w.info("float MC_ROLL_P", struct.pack("<f", 6.5), kind="Q", prefix=b"\x01")
    topics = ["vehicle_angular_velocity", "vehicle_attitude", "vehicle_local_position", "actuator_controls_0"]
    for i, name in enumerate(topics + ["esc_status"]):
        w.subscribe(name, i)
    w.string(ord("6"), START_US, "[logger] starting")
    for k, row in enumerate(rows):
        t_us = RECORD_START_US + round(row["t"] * 1e6)
        ts = struct.pack("<QQ", t_us, t_us - 120)
        phi, theta, psi = row["phi"], row["theta"], row["psi"]
        w.data("vehicle_angular_velocity", ts + struct.pack("<3f", row["p"], row["q"], row["r"]))  # padding left out
        w.data("vehicle_attitude", ts + struct.pack("<4f4fB7x", *euler_to_q(phi, theta, psi), 0, 0, 0, 0, 0))
        vn = body_to_ned(phi, theta, psi, [row["u"], row["v"], row["w"]])
        w.data("vehicle_local_position", ts + struct.pack("<??7f?5x", True, True, row["x"], row["y"], row["z"], *vn,
                                                          row["h_agl"], True))
        u = [raw_input(mapping, c, row[c]) for c in ("a1", "b1", "coll_tr", "coll_mr")]
        w.data("actuator_controls_0", ts + struct.pack("<8f", *u, 0, 0, 0, 0))
        if twin is not None:
            twin.append(twin_row(t_us, f32(row["p"]), f32(row["q"]), f32(row["r"]),
                                 [f32(c) for c in euler_to_q(phi, theta, psi)], [f32(c) for c in vn],
                                 [f32(row[c]) for c in ("x", "y", "z")], f32(row["h_agl"]), [f32(c) for c in u],
                                 mapping))
        if extras and k % 50 == 0:
            w.data("esc_status", struct.pack("<QB", t_us, 2) + struct.pack("<Ii", 0, 1500) * 2)  # padding left out
            w.message("S", SYNC)
            w.message("X", b"unknown type, skipped")
    return bytes(w.out)


def read_csv(path):
    """Rows of a record with x, y, z added (NED position integrated from the body velocity, trapezoidal)."""
    rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(l for l in open(path) if not l.startswith("#"))]
    pos, prev = [0.0, 0.0, -10.0], None
    for r in rows:
        vn = body_to_ned(r["phi"], r["theta"], r["psi"], [r["u"], r["v"], r["w"]])
        if prev is not None:
            dt = r["t"] - prev[0]
            pos = [pos[i] + 0.5 * dt * (vn[i] + prev[1][i]) for i in range(3)]
        r["x"], r["y"], r["z"] = pos
        prev = (r["t"], vn)
    return rows


def unwrap(rows, key):
    shift = 0.0
    for a, b in zip(rows, rows[1:]):
        raw = b[key] + shift
        shift += -2 * math.pi if raw - a[key] > math.pi else 2 * math.pi if raw - a[key] < -math.pi else 0.0
        b[key] += shift


if __name__ == "__main__":
    rows = read_csv(sys.argv[1])
    with open(sys.argv[2], "rb") as fh:
        mapping = tomllib.load(fh)
    with open(sys.argv[3], "wb") as fh:
        fh.write(write_record(rows, mapping))

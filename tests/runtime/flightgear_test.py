#!/usr/bin/python3
"""FlightGear live view: `helisim run --flightgear HOST:PORT` sends native-FDM packets (FGNetFDM version 24, FlightGear
src/Network/net_fdm.hxx, network byte order) from helisim-viewer. This test receives them on a UDP socket, decodes
them byte by byte from the layout written out below (not from helisim's encoder), and checks every packet against the
truth frame it came from in the run's dataset: position through its own WGS-84 conversion, attitude, Euler rates from
the body rates, velocities in ft/s, specific force in ft/s^2, the rotor rpm of the parameter set (RPM_MR, `helisim
params`); packets every 2nd frame (50 Hz of simulated time at 100 Hz frames). Bad options exit 2.
Usage: /usr/bin/python3 tests/runtime/flightgear_test.py PATH_TO_HELISIM
"""
import json
import math
import os
import re
import socket
import struct
import subprocess
import sys
import tempfile

import h5py
import numpy as np

TOOL = sys.argv[1]
TMP = tempfile.mkdtemp(prefix="helisim-fg-")
RESULTS = []
FT = 1.0 / 0.3048  # feet per metre (exact by definition)
KT = 3600.0 / 1852.0  # knots per m/s

# FGNetFDM v24, in declaration order: (name, struct code, count). u32 'I', i32 'i', float 'f', double 'd'; the
# struct has no padding beyond the explicit `padding` word (every double is at an offset divisible by 8).
LAYOUT = [("version", "I", 1), ("padding", "I", 1), ("longitude", "d", 1), ("latitude", "d", 1),
          ("altitude", "d", 1), ("agl", "f", 1), ("phi", "f", 1), ("theta", "f", 1), ("psi", "f", 1),
          ("alpha", "f", 1), ("beta", "f", 1), ("phidot", "f", 1), ("thetadot", "f", 1), ("psidot", "f", 1),
          ("vcas", "f", 1), ("climb_rate", "f", 1), ("v_north", "f", 1), ("v_east", "f", 1), ("v_down", "f", 1),
          ("v_wind_body_north", "f", 1), ("v_wind_body_east", "f", 1), ("v_wind_body_down", "f", 1),
          ("A_X_pilot", "f", 1), ("A_Y_pilot", "f", 1), ("A_Z_pilot", "f", 1), ("stall_warning", "f", 1),
          ("slip_deg", "f", 1), ("num_engines", "I", 1), ("eng_state", "I", 4), ("rpm", "f", 4),
          ("fuel_flow", "f", 4), ("fuel_px", "f", 4), ("egt", "f", 4), ("cht", "f", 4), ("mp_osi", "f", 4),
          ("tit", "f", 4), ("oil_temp", "f", 4), ("oil_px", "f", 4), ("num_tanks", "I", 1),
          ("fuel_quantity", "f", 4), ("num_wheels", "I", 1), ("wow", "I", 3), ("gear_pos", "f", 3),
          ("gear_steer", "f", 3), ("gear_compression", "f", 3), ("cur_time", "I", 1), ("warp", "i", 1),
          ("visibility", "f", 1), ("elevator", "f", 1), ("elevator_trim_tab", "f", 1), ("left_flap", "f", 1),
          ("right_flap", "f", 1), ("left_aileron", "f", 1), ("right_aileron", "f", 1), ("rudder", "f", 1),
          ("nose_wheel", "f", 1), ("speedbrake", "f", 1), ("spoilers", "f", 1)]
SIZE = {"I": 4, "i": 4, "f": 4, "d": 8}


def decode(data):
    """Field by field at its offset, big-endian."""
    out, at = {}, 0
    for name, code, count in LAYOUT:
        assert at % SIZE[code] == 0, name
        values = [struct.unpack_from(">" + code, data, at + i * SIZE[code])[0] for i in range(count)]
        out[name] = values if count > 1 else values[0]
        at += count * SIZE[code]
    return out, at


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def geodetic(lat0, lon0, north, east):
    """WGS-84 radii of curvature at lat0: meridian M and prime vertical N; flat-earth offsets over them."""
    a, e2 = 6378137.0, 6.69437999014e-3
    w = 1.0 - e2 * math.sin(lat0) ** 2
    m, n = a * (1.0 - e2) / w ** 1.5, a / math.sqrt(w)
    return lat0 + north / m, lon0 + east / (n * math.cos(lat0))


def f32(x):
    return float(np.float32(x))


def main():
    rpm = float(re.search(r"^RPM_MR = ([0-9.]+)", subprocess.run([TOOL, "params"], capture_output=True, text=True,
                                                                   timeout=30).stdout, re.M).group(1))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    lat0_deg, lon0_deg, alt0 = 47.4, 8.55, 430.0
    out = os.path.join(TMP, "fg.h5")
    r = subprocess.run([TOOL, "run", "--json", "--duration", "4", "--seed", "3", "--out", out, "--flightgear",
                        f"127.0.0.1:{port}", "--origin", f"{lat0_deg},{lon0_deg},{alt0}"],
                       capture_output=True, text=True, timeout=120)
    s = json.loads(r.stdout) if r.stdout.strip() else {}
    viewer = s.get("services", {}).get("viewer", {})
    check("run with --flightgear completes; the viewer ran", r.returncode == 0 and viewer.get("exit_code") == 0,
          (r.returncode, r.stderr[-400:]))
    sock.settimeout(0.5)
    packets = []
    try:
        while True:
            packets.append(sock.recv(4096))
    except socket.timeout:
        pass
    frames = 401  # frames 0 .. 400
    sent = list(range(0, frames, 2))
    print(f"  {len(packets)} packets received, the viewer sent {viewer.get('packets_sent')}, "
          f"{set(len(p) for p in packets)} bytes each")
    check("one 408-byte packet every 2nd frame (50 Hz of simulated time)",
          len(packets) == len(sent) == viewer.get("packets_sent") and all(len(p) == 408 for p in packets),
          (len(packets), viewer))
    if not packets or r.returncode != 0:
        return 1
    with h5py.File(out, "r") as f:
        truth = f["helisim_truth"][:]
    lat0, lon0 = math.radians(lat0_deg), math.radians(lon0_deg)
    worst = {}

    def near(name, got, want, tol):
        err = abs(got - want)
        worst[name] = max(worst.get(name, 0.0), err)
        return err <= tol

    ok = True
    for i, p in enumerate(packets):
        d, size = decode(p)
        t = truth[sent[i]]
        n, e, down = t["position_ned_m"]
        lat, lon = geodetic(lat0, lon0, n, e)
        phi, theta, psi = t["euler_rad"]
        pr, qr, rr = t["rates_body_rad_s"]
        u, v, w = t["velocity_body_m_s"]
        rates = (pr + (qr * math.sin(phi) + rr * math.cos(phi)) * math.tan(theta),
                 qr * math.cos(phi) - rr * math.sin(phi), (qr * math.sin(phi) + rr * math.cos(phi)) / math.cos(theta))
        speed = math.sqrt(u * u + v * v + w * w)
        # Doubles to 1e-12 rad (6 um) and 1e-9 m; floats to their rounding: 2^-23 relative, plus 1e-7 absolute.
        ft = lambda got, want: abs(got - want) <= 1.2e-7 * abs(want) + 1e-7
        ok &= size == 408 and d["version"] == 24 and d["padding"] == 0
        ok &= near("lat", d["latitude"], lat, 1e-12) and near("lon", d["longitude"], lon, 1e-12)
        ok &= near("alt", d["altitude"], alt0 - down, 1e-9)
        ok &= ft(d["agl"], -down) and ft(d["phi"], phi) and ft(d["theta"], theta) and ft(d["psi"], psi)
        ok &= ft(d["alpha"], math.atan2(w, u)) and ft(d["beta"], math.asin(v / speed) if speed > 0 else 0.0)
        ok &= ft(d["phidot"], rates[0]) and ft(d["thetadot"], rates[1]) and ft(d["psidot"], rates[2])
        ok &= ft(d["vcas"], speed * KT) and ft(d["climb_rate"], -t["velocity_ned_m_s"][2] * FT)
        ok &= all(ft(d[k], t["velocity_ned_m_s"][j] * FT) for j, k in enumerate(("v_north", "v_east", "v_down")))
        ok &= all(ft(d[k], t["velocity_body_m_s"][j] * FT)
                  for j, k in enumerate(("v_wind_body_north", "v_wind_body_east", "v_wind_body_down")))
        ok &= all(ft(d[k], t["accel_body_m_s2"][j] * FT) for j, k in enumerate(("A_X_pilot", "A_Y_pilot", "A_Z_pilot")))
        ok &= d["num_engines"] == 1 and d["eng_state"][0] == 2 and ft(d["rpm"][0], rpm)
        ok &= d["num_tanks"] == 0 and d["num_wheels"] == 0 and d["warp"] == 0
        if not ok:
            print(f"  packet {i} (frame {sent[i]}) differs: {d}")
            break
    check("every packet, decoded from the layout, matches its truth frame", ok, worst)
    d, _ = decode(packets[100])
    t = truth[200]
    print("  frame 200: truth position_ned_m", [round(float(x), 6) for x in t["position_ned_m"]], "euler_rad",
          [round(float(x), 6) for x in t["euler_rad"]], "velocity_ned_m_s",
          [round(float(x), 6) for x in t["velocity_ned_m_s"]])
    print("  packet 100: lat/lon deg %.9f %.9f alt %.4f m agl %.4f m phi/theta/psi %.6f %.6f %.6f rad "
          "v_n/e/d %.5f %.5f %.5f ft/s rpm %.1f" % (math.degrees(d["latitude"]), math.degrees(d["longitude"]),
                                                    d["altitude"], d["agl"], d["phi"], d["theta"], d["psi"],
                                                    d["v_north"], d["v_east"], d["v_down"], d["rpm"][0]))
    # The view moves when the vehicle does: the doublets' position change shows in lat/lon.
    first, last = decode(packets[0])[0], decode(packets[-1])[0]
    moved = math.hypot((last["latitude"] - first["latitude"]) * 6.37e6,
                       (last["longitude"] - first["longitude"]) * 6.37e6 * math.cos(lat0))
    check("the view follows the vehicle (its lat/lon change with its position)", moved > 0.01, moved)

    for args, why in (([], "--origin needs --flightgear"), (["--flightgear", "nohostport"], "expected HOST:PORT"),
                      (["--flightgear", "127.0.0.1:5500", "--origin", "95,8,0"], "|LAT| <= 89"),
                      (["--flightgear", "127.0.0.1:5500", "--flightgear-rate", "100"], "flightgear-rate")):
        extra = ["--origin", "47,8,0"] if not args else args
        b = subprocess.run([TOOL, "run", "--duration", "0.1", *extra], capture_output=True, text=True, timeout=30)
        check(f"bad option {' '.join(extra)}: exit 2", b.returncode == 2 and why.split()[0] in b.stderr,
              (b.returncode, b.stderr[-200:]))

    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

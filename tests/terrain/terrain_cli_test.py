#!/usr/bin/env python3
"""helisim range and trim --altitude-agl end to end, against an independent numpy model of the ranging geometry and
the Cheeseman-Bennett ratio; bad terrain input exits 2 naming the file.  Usage: terrain_cli_test.py HELISIM"""
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial.transform import Rotation

HELISIM = sys.argv[1]
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def run(*args):
    p = subprocess.run([HELISIM, *args], capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


# The default layout of docs/terrain.md: (name, position body [m], axis body), 15 deg half-angle, 16 rays, 0.2..10 m.
S30, C30 = 0.5, math.sqrt(3) / 2
LAYOUT = [("down", (0, 0, .55), (0, 0, 1)), ("fwd_down", (.6, 0, .55), (S30, 0, C30)),
          ("aft_down", (-.6, 0, .55), (-S30, 0, C30)), ("left_down", (0, -.35, .55), (0, -S30, C30)),
          ("right_down", (0, .35, .55), (0, S30, C30)), ("forward", (.6, 0, .45), (1, 0, 0)),
          ("left", (0, -.35, .45), (0, -1, 0)), ("right", (0, .35, .45), (0, 1, 0))]


def cone(axis, half_angle=math.radians(15), n=16):
    """Sunflower rays from the axis to the rim (ranging.hpp): cos t_i = 1 - (1 - cos a) i / (n - 1), phi_i = i * golden."""
    a = np.array(axis, float) / np.linalg.norm(axis)
    helper = np.array([0, 0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0, 0])
    e1 = np.cross(a, helper); e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    i = np.arange(n)
    ct = 1 - (1 - math.cos(half_angle)) * i / (n - 1)
    st = np.sqrt(1 - ct ** 2)
    phi = math.pi * (3 - math.sqrt(5)) * i
    return ct[:, None] * a + st[:, None] * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)


def flat_ranges(position, attitude):
    """Nearest return of each cone over the ground z = 0 (NED), None when no ray reaches it within 0.2..10 m."""
    c = Rotation.from_euler("ZYX", attitude[::-1]).as_matrix()  # NED from body, 3-2-1
    out = []
    for _, pos, axis in LAYOUT:
        o = np.array(position) + c @ np.array(pos)
        d = cone(axis) @ c.T
        t = np.where(d[:, 2] > 1e-9, -o[2] / np.maximum(d[:, 2], 1e-12), np.inf)
        t = t[t <= 10.0]
        r = t.min() if t.size else None
        out.append(r if r is not None and r >= 0.2 else None)
    return out


rng = np.random.default_rng(4)
for trial in range(8):
    pos = [float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), float(-rng.uniform(1, 6))]
    att = [float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-3, 3))]
    expected = flat_ranges(pos, att)
    for backend, tol in (("embree", 0.01), ("octomap", 0.1)):  # the 1 cm / the 0.1 m voxels
        code, out, err = run("range", "--terrain", "builtin:flat:extent_m=25", "--position", ",".join(map(str, pos)),
                             "--attitude", ",".join(map(str, att)), "--backend", backend, "--json")
        check(code == 0, f"range exit {code}: {err}")
        j = json.loads(out)
        check(abs(j["h_agl"] - (-pos[2])) <= tol, f"{backend} h_agl {j['h_agl']} vs {-pos[2]}")
        for ch, e in zip(j["channels"], expected):
            if e is None:
                check(not ch["valid"] or backend == "octomap", f"{backend} {ch['name']} valid without a return")
                continue
            if backend == "octomap" and abs(e - 10.0) < 0.3:
                continue  # the max-range cut acts on voxel entries
            # OctoMap: voxel rounding tol/2 along a ray at up to 75 deg off vertical: / cos(75) -> 0.2 m
            ch_tol = tol if backend == "embree" else 0.5 * tol / 0.25
            check(ch["valid"] and abs(ch["range_m"] - e) <= ch_tol,
                  f"{backend} trial {trial} {ch['name']}: {ch['range_m']} vs numpy {e:.4f}")

# Embree and OctoMap on the same hills.
for pos in ("3,4,-5", "-10,7,-3", "12,-15,-6"):
    res = {}
    for backend in ("embree", "octomap"):
        code, out, err = run("range", "--terrain", "builtin:hills:extent_m=20", "--position", pos, "--attitude", "0.1,-0.1,0.5",
                             "--backend", backend, "--json")
        check(code == 0, err)
        res[backend] = json.loads(out)
    check(abs(res["embree"]["h_agl"] - res["octomap"]["h_agl"]) <= 0.1,
          f"hills h_agl embree {res['embree']['h_agl']} octomap {res['octomap']['h_agl']}")

# Trim in ground effect: the ratio is Cheeseman-Bennett's at the hub height; collective falls towards the ground.
coll = []
for h in (0.6, 1.0, 2.0, 4.0):
    code, out, err = run("trim", "--altitude-agl", str(h), "--json")
    check(code == 0, f"trim --altitude-agl {h}: {err}")
    j = json.loads(out)
    z = j["ground_effect"]["hub_height_agl_m"]
    R = z / j["ground_effect"]["hub_height_over_radius"]  # the model's rotor radius
    v, vi = math.hypot(j["state"]["u"], j["state"]["v"]), j["rotor"]["inflow_mr"]
    expected = 1 / (1 - (R / (4 * max(z, 0.5 * R))) ** 2 / (1 + (v / vi) ** 2))
    check(abs(j["ground_effect"]["thrust_ratio"] - expected) < 1e-6, f"ratio {j['ground_effect']} vs {expected}")
    coll.append(j["controls"]["coll_mr"])
check(all(a < b for a, b in zip(coll, coll[1:])), f"collective must rise with height: {coll}")
code, out, _ = run("trim", "--json")
check(coll[-1] < json.loads(out)["controls"]["coll_mr"], "in ground effect below the free-air collective")

# Bad input: exit 2 with the file named; a position off the map is an invalid reading, exit 0.
with tempfile.TemporaryDirectory() as d:
    files = {"corrupt.bt": "# Octomap OcTree binary file\nid OcTree\nsize 500\nres 0.1\ndata\n\x03\x01",
             "empty.obj": "# no faces\n", "nan.csv": "0,0\n0,nan\n", "bad.stl": "not an stl"}
    for name, text in files.items():
        path = os.path.join(d, name)
        with open(path, "w") as f:
            f.write(text)
        backend = "octomap" if name.endswith(".bt") else "embree"
        for cmd in (["range", "--terrain", path, "--backend", backend, "--json"],
                    ["trim", "--altitude-agl", "1", "--terrain", path, "--terrain-backend", backend]):
            code, out, err = run(*cmd)
            check(code == 2 and name in err, f"{cmd[0]} {name}: exit {code}, stderr {err!r}")
code, out, err = run("range", "--terrain", "builtin:flat:extent_m=10", "--position", "500,0,-3", "--json")
j = json.loads(out) if code == 0 else {}
check(code == 0 and j.get("h_agl") is None and not any(c["valid"] for c in j.get("channels", [{"valid": 1}])),
      f"off the map: exit {code} {out}")
code, _, err = run("run", "--terrain", "/nonexistent/terrain.bt", "--duration", "1")
check(code == 2 and "terrain.bt" in err, f"run with a bad terrain: exit {code} {err!r}")
code, _, err = run("range", "--position", "nan,0,-3")
check(code == 2, f"nan position: exit {code}")

print("terrain_cli_test:", "FAILED" if failures else "ok", len(failures))
sys.exit(1 if failures else 0)

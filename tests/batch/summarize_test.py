#!/usr/bin/python3
"""helisim batch summarize DIR on a two-run ground-effect descent (5 m down towards 1 m and 2 m over flat ground):
the plots are written, and the recorded thrust ratio is Cheeseman-Bennett's at the recorded state. Bad DIR: exit 2.
Usage: summarize_test.py HELISIM"""
import json
import os
import subprocess
import sys
import tempfile

HELISIM = os.path.abspath(sys.argv[1])
ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
tmp = tempfile.mkdtemp(prefix="helisim-summarize-")
with open(f"{tmp}/plan.toml", "w") as f:
    f.write(f'[base]\nscenario = "{ROOT}/deploy/scenarios/descent_to_1m_ground_effect.toml"\n'
            '[set]\n"run.duration_s" = 8\n[[sweep]]\nkey = "controller.descend_to_m"\nlist = [1.0, 2.0]\n')
r = subprocess.run([HELISIM, "batch", f"{tmp}/plan.toml", "--out", f"{tmp}/b", "--jobs", "2"], capture_output=True,
                   text=True, timeout=300)
assert r.returncode == 0, r.stderr
r = subprocess.run([HELISIM, "batch", "summarize", f"{tmp}/b"], capture_output=True, text=True, timeout=120)
assert r.returncode == 0, r.stderr
s = json.loads(r.stdout)
print(s)
assert s["runs"] == 2
for png in ("ground_effect.png", "ranging.png"):
    assert png in s["plots"] and os.path.getsize(f"{tmp}/b/summary/{png}") > 10000, png
# Every frame of both runs: the hub stays above R/2, where the ratio is not clamped.
assert s["ground_effect_samples"] == 2 * 801, s
# The plant's ratio is 1/(1 - (R/4z)^2/(1 + (V/v_i)^2)) at the state the truth records; what remains is rounding and
# the hub height's single-precision ray distance (Embree: ~1e-7 relative at 5 m, dk/dz ~ 0.05 /m there).
assert s["ground_effect_max_abs_difference_from_cheeseman_bennett"] < 1e-6, s
r = subprocess.run([HELISIM, "batch", "summarize", f"{tmp}/none"], capture_output=True, text=True, timeout=60)
assert r.returncode == 2 and "no manifest.csv" in r.stderr, r.stderr
print("summarize: plots written, the recorded ground effect is Cheeseman-Bennett's")

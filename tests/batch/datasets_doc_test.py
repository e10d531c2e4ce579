#!/usr/bin/python3
"""docs/datasets.md's h5py example, run as written on a batch made here (two runs of 1 s at 4 m and 7 m over flat
ground): one line per complete run, its height, and the ranging's height error. Usage: datasets_doc_test.py HELISIM"""
import os
import re
import subprocess
import sys
import tempfile

HELISIM = os.path.abspath(sys.argv[1])
DOC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "datasets.md")
example = re.search(r"```python\n(.*?)```", open(DOC).read(), re.S).group(1)
assert len(example.strip().splitlines()) <= 10, "the example is at most 10 lines"
tmp = tempfile.mkdtemp(prefix="helisim-datasets-doc-")
with open(f"{tmp}/plan.toml", "w") as f:
    f.write('[set]\n"run.duration_s" = 1\n[[sweep]]\nkey = "initial.altitude_m"\nlist = [4.0, 7.0]\n')
r = subprocess.run([HELISIM, "batch", f"{tmp}/plan.toml", "--out", f"{tmp}/b", "--jobs", "2"], capture_output=True,
                   text=True, timeout=300)
assert r.returncode == 0, r.stderr
r = subprocess.run(["/usr/bin/python3", "-c", example.replace("DIR/", f"{tmp}/b/")], capture_output=True, text=True,
                   timeout=60)
print(r.stdout, r.stderr)
assert r.returncode == 0, "the example runs"
lines = [l.split() for l in r.stdout.splitlines()]
assert [l[0] for l in lines] == ["run-0000", "run-0001"], lines
for line, start_m in zip(lines, (4.0, 7.0)):
    height_m, error_m = float(line[2]), float(line[4])
    # The run starts in the hover trim at that height and holds it: drifting 0.5 m in 1 s would take a mean vertical
    # acceleration of 1 m/s^2 (a tenth of g), a fault, not a hover.
    assert abs(height_m - start_m) < 0.5, line
    # Flat ground at 0: the ranging's height is the truth's, to Embree's single-precision ray distance (~1e-6 m).
    assert error_m < 1e-4, line
print("the example of docs/datasets.md runs and reads every complete run")

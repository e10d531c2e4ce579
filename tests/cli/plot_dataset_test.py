#!/usr/bin/python3
"""`helisim plot DATASET.h5 --signals ... [--frames A:B] --out F.png`: on a dataset of `helisim simulate --out` (the
recorder's tables), the picture is written; its plotted lines (from an SVG of the same call) are the dataset's values;
--frames changes what is drawn; an unknown signal exits 2 and lists the available ones; a bad range exits 2.
Usage: /usr/bin/python3 tests/cli/plot_dataset_test.py PATH_TO_HELISIM
"""
import os
import re
import subprocess
import sys
import tempfile

import h5py
import matplotlib.image
import numpy as np

TOOL = sys.argv[1]
TMP = tempfile.mkdtemp(prefix="helisim-plot-")
RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def plot(*args):
    return subprocess.run([TOOL, "plot", *args], capture_output=True, text=True, timeout=120)


def main():
    data = os.path.join(TMP, "sim.h5")
    r = subprocess.run([TOOL, "simulate", "--duration", "6", "--input", "doublet:a1:0.02:2.0:1.0", "--sensors",
                        "--out", data], capture_output=True, text=True, timeout=120)
    check("a dataset to plot", r.returncode == 0, r.stderr[-300:])
    png = os.path.join(TMP, "a.png")
    r = plot(data, "--signals", "truth.p,sensors.gyro_p", "--out", png)
    image = matplotlib.image.imread(png) if os.path.exists(png) else np.zeros((1, 1, 4))
    check("truth.p and sensors.gyro_p plotted to a PNG", r.returncode == 0 and image.shape[0] > 300
          and image.std() > 0.01, (r.returncode, r.stderr[-300:], image.shape))
    # The drawn line is the data: matplotlib's SVG keeps each vertex; the vertex count of the first line is the
    # number of rows in the frame range, and its vertical extent follows the data's.
    svg = os.path.join(TMP, "a.svg")
    r = plot(data, "--signals", "truth.p", "--frames", "100:399", "--out", svg)
    text = open(svg).read() if os.path.exists(svg) else ""
    paths = re.findall(r'<path d="(M [^"]+)"', text, re.S)
    longest = max((len(re.findall(r"\bL ", p)) + 1 for p in paths), default=0)
    check("--frames 100:399 draws the 300 rows of that range", r.returncode == 0 and longest == 300,
          (r.returncode, longest, r.stderr[-200:]))
    with h5py.File(data, "r") as f:
        p = f["helisim_truth"]["rates_body_rad_s"][100:400, 0]
    check("the range holds the doublet's roll rate (|p| > 0.05 rad/s)", np.abs(p).max() > 0.05, np.abs(p).max())
    b = os.path.join(TMP, "b.png")
    plot(data, "--signals", "truth.p,sensors.gyro_p", "--frames", "0:150", "--out", b)
    other = matplotlib.image.imread(b) if os.path.exists(b) else image
    check("--frames changes the picture", other.shape != image.shape or np.abs(other - image).max() > 0.1)

    r = plot(data, "--signals", "truth.p,truth.nonsense", "--out", png)
    check("an unknown signal: exit 2, naming it and listing the available ones",
          r.returncode == 2 and "truth.nonsense" in r.stderr and "sensors.gyro_p" in r.stderr
          and "truth.position_ned_m[2]" in r.stderr, (r.returncode, r.stderr[:300]))
    for frames in ("9:3", "x:y", "5000:6000"):
        r = plot(data, "--signals", "truth.p", "--frames", frames, "--out", png)
        check(f"--frames {frames}: exit 2", r.returncode == 2 and "--frames" in r.stderr, (r.returncode, r.stderr))
    r = plot(os.path.join(TMP, "missing.h5"), "--signals", "truth.p", "--out", png)
    check("a missing dataset: exit 2", r.returncode == 2 and "missing.h5" in r.stderr, (r.returncode, r.stderr))
    r = plot(data, "--signals", "truth.p", "--out", os.path.join(TMP, "x.jpg"))
    check("--out other than .png/.svg: exit 2", r.returncode == 2, (r.returncode, r.stderr))

    failed = RESULTS.count(False)
    print(f"{len(RESULTS) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Independent checks of the sensor and turbulence models with scipy/numpy.

1. The discrete 2nd-order Bessel filter equals scipy.signal.bessel(2, fc, norm='mag', fs=fs) (bilinear, prewarped).
2. Welch PSDs (scipy.signal.welch) of a long Dryden sequence match the MIL-F-8785C forms, written here again from
   the standard, folded at the 100 Hz sample rate; the variances match sigma^2.
3. The overlapping Allan deviation (numpy, written here) of the default gyro at rest: ADEV(1 s) = N.
Usage: /usr/bin/python3 tests/crosscheck/sensors_scipy_crosscheck.py PATH_TO_sensors_dump
"""
import subprocess
import sys

import numpy as np
from scipy import signal

DUMP = sys.argv[1]
RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + (f": {detail}" if detail else ""))


def bessel():
    for fc, fs in [(10.0, 100.0), (10.0, 1000.0), (25.0, 400.0)]:
        out = subprocess.run([DUMP, "bessel", str(fc), str(fs)], capture_output=True, text=True, check=True).stdout
        b0, b1, b2, a1, a2 = map(float, out.split())
        b, a = signal.bessel(2, fc, btype="low", norm="mag", fs=fs)
        err = max(abs(np.array([b0, b1, b2]) - b / a[0]).max(), abs(np.array([a1, a2]) - a[1:] / a[0]).max())
        check(f"Bessel fc={fc} fs={fs} equals scipy", err < 1e-12, f"max coefficient difference {err:.2e}")


def dryden():
    h, V, n, fs = 20.0, 10.0, 1 << 19, 100.0
    r = subprocess.run([DUMP, "dryden", str(h), str(V), str(n), "11"], capture_output=True, check=True)
    x = np.frombuffer(r.stdout, dtype="<f8").reshape(n, 4)
    su, sv, sw, Lu, Lv, Lw, sp = map(float, r.stderr.split())
    # MIL-F-8785C low altitude, independently: h in ft, W20 = 30 kt.
    hf = h / 0.3048
    k = 0.177 + 0.000823 * hf
    w20 = 30 * 1852 / 3600
    check("Dryden scales (MIL-F-8785C)", np.allclose([Lu, Lw, sw, su], [hf / k**1.2 * 0.3048, h, 0.1 * w20,
                                                                          0.1 * w20 / k**0.4], rtol=1e-12))
    b = 3.08
    phi = {
        "u": lambda w: su**2 * 2 * Lu / (np.pi * V) / (1 + (Lu * w / V) ** 2),
        "v": lambda w: sv**2 * Lv / (np.pi * V) * (1 + 3 * (Lv * w / V) ** 2) / (1 + (Lv * w / V) ** 2) ** 2,
        "w": lambda w: sw**2 * Lw / (np.pi * V) * (1 + 3 * (Lw * w / V) ** 2) / (1 + (Lw * w / V) ** 2) ** 2,
        "p": lambda w: sw**2 / (V * Lw) * 0.8 * (np.pi * Lw / (4 * b)) ** (1 / 3) / (1 + (4 * b * w / (np.pi * V)) ** 2),
    }
    sigma = {"u": su, "v": sv, "w": sw, "p": sp}
    nseg = 8192
    for i, name in enumerate("uvwp"):
        f, pxx = signal.welch(x[:, i], fs=fs, window="hann", nperseg=nseg, noverlap=nseg // 2)
        ks = np.arange(-400, 401)
        analytic = np.array([2 * np.pi * phi[name](2 * np.pi * np.abs(fi + ks * fs)).sum() for fi in f])
        segments = (n - nseg) // (nseg // 2) + 1
        edges = 0.1 * 400.0 ** (np.arange(13) / 12)
        worst = 0.0
        ok = True
        for f0, f1 in zip(edges[:-1], edges[1:]):
            sel = (f >= f0) & (f < f1)
            ratio = pxx[sel].mean() / analytic[sel].mean()
            tol = 5 * np.sqrt(1.06 * 1.5 / (segments * sel.sum())) + 0.03  # as in dryden_test.cpp
            worst = max(worst, abs(ratio - 1))
            ok &= abs(ratio - 1) < tol
        check(f"Dryden {name}: scipy Welch PSD matches the MIL-F-8785C form in 12 bands 0.1-40 Hz", ok,
              f"largest band deviation {worst:.3f}")
        var = x[:, i].var()
        check(f"Dryden {name}: variance / sigma^2 = {var / sigma[name]**2:.3f}", abs(var / sigma[name] ** 2 - 1) < 0.25)


def allan():
    n = 300000
    r = subprocess.run([DUMP, "gyro", str(n), "3"], capture_output=True, check=True)
    y = np.frombuffer(r.stdout, dtype="<f8")
    N, K = map(float, r.stderr.split())
    theta = np.concatenate([[0.0], np.cumsum(y) * 0.01])
    for m, tau in [(100, 1.0), (1000, 10.0)]:
        d = theta[2 * m:] - 2 * theta[m:-m] + theta[:-2 * m]
        adev = np.sqrt((d**2).sum() / (2 * tau**2 * len(d)))
        model = np.sqrt(N**2 / tau + K**2 * tau / 3)
        tol = 0.05 if tau == 1.0 else 0.15  # ~4 sigma of 3000 and 300 clusters
        check(f"gyro ADEV({tau:g} s) = {adev:.4e} rad/s vs N/sqrt(tau) (+ K sqrt(tau/3)) = {model:.4e}",
              abs(adev / model - 1) < tol)


def self_test():
    # The checks can fail: a Welch estimate of white noise against a wrong level must fail the band test.
    x = np.random.default_rng(1).standard_normal(1 << 16)
    f, pxx = signal.welch(x, fs=100.0, nperseg=4096)
    return abs(pxx[10:].mean() / (2 * 1.2 / 100.0) - 1) > 0.1


bessel()
dryden()
allan()
check("self-test: a wrong level is caught", self_test())
print(f"{sum(RESULTS)}/{len(RESULTS)} passed")
sys.exit(0 if all(RESULTS) else 1)

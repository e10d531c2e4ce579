"""helisim validate on records it did not make (issue 13): tests/validation/independent_records.py flies the thesis's
printed linear hover model (Tables 5.5/5.6, no code shared with libs/), here with the main rotor's speed 5 % below
Appendix A's 870 rpm (the model's rotor terms rescaled by blade-element momentum theory, the trim collective moved
with it). validate, with the 8-DOF r50 model, must name `rotor_speed` with the true Omega inside its +-2 sigma, and
name nothing else.

Usage: independent_test.py HELISIM
"""
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
GEN = os.path.join(HERE, "independent_records.py")
OMEGA_0 = 870.0 * math.pi / 30.0  # Appendix A RPM_MR


def run(helisim, tmp, name, gen_args):
    csv = os.path.join(tmp, name + ".csv")
    subprocess.run(["/usr/bin/python3", GEN, csv] + gen_args, check=True)
    out = subprocess.run([helisim, "validate", "--data", csv, "--params", "r50", "--json"], check=True,
                         capture_output=True, text=True).stdout
    r = json.loads(out)
    print(f"{name}: {r['verdict']} cost {r['baseline']['cost']:.2f} -> {r['final']['cost']:.2f}; findings "
          + "; ".join(f"{f['effect']} {f['parameters']} +- {f['uncertainty']}" for f in r["findings"]))
    return r


def main():
    helisim = sys.argv[1]
    failures = []
    # Ideal servos, no turbulence, white gyro noise: the structural mismatch (printed linear model against r50) is
    # what is left beside the hidden effect.
    clean = ["--duration", "20", "--servo-wn", "0", "--gust-sigma", "0", "--colour-sigma", "0"]
    ratio = 0.95
    with tempfile.TemporaryDirectory() as tmp:
        r = run(helisim, tmp, "rotor_speed_0.95", ["--seed", "7", "--effect", "rotor_speed", "--rotor-speed-ratio",
                                                    str(ratio)] + clean)
        names = [f["effect"] for f in r["findings"]]
        if names != ["rotor_speed"]:
            failures.append(f"rotor speed 5 % low: findings {names}, expected exactly ['rotor_speed']")
        else:
            f = r["findings"][0]
            est, sig = f["parameters"]["rotor_speed_rad_s"], f["uncertainty"]["rotor_speed_rad_s"]
            truth = ratio * OMEGA_0
            # The reported one sigma is the claim under test: the truth inside +-2 sigma of it.
            if sig is None or not abs(est - truth) <= 2.0 * sig:
                failures.append(f"rotor_speed_rad_s {est} +- {sig}: truth {truth:.3f} outside +-2 sigma")
            else:
                print(f"rotor_speed_rad_s {est:.3f} +- {sig:.3f}, truth {truth:.3f} ({(est - truth) / sig:+.2f} sigma)")
    if failures:
        print("FAIL:\n  " + "\n  ".join(failures))
        return 1
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""The independent generator's rotor-speed physics against r50's (issue 13).

`independent_records.rotor_speed_model` rescales the thesis's printed hover model (Tables 5.5/5.6) to n times the
nominal rotor speed with blade-element laws of its own: the thrust tilt's part of the hub moment stays, K_beta and
the cyclic-pitch moment C go with Omega^2 (Eq. 5.22-5.23), the flap lag with 1/Omega, BEMT's inflow feedback on the
heave row. r50 shares no code with it: `helisim linearize --bare --set RPM_MR=... --set RPM_TR=...` recomputes its
trim and central-difference derivatives from Ch. 5's nonlinear model at the new speed. This test compares the two
ratios (derivative at n over derivative at 1) on the derivatives that set the hover dynamics the records excite:
pitch and roll damping and control power, the flapping's coupling into the moments, heave damping and collective
power, the control rotor's rows, and the main rotor's torque per collective in yaw.

Tolerance: a quarter of |n^2 - 1|, the change in the blades' dynamic pressure. A law off by one power of n errs by
about half of it (n^2 against n), so any such error fails; so does the generator before 64052f6, which scaled the
whole moment per tilt with n^2 (M_q 1.068 at n = 1.0677, where r50 gives 1.027).

Not compared, and why:
  - the speed derivatives and cross couplings (X_u, M_u, Z_p, ...): r50's trim attitude and flapping move with
    Omega and these derivatives follow the trim; the generator keeps Table 5.1's trim;
  - the yaw row and the tail rotor's column: the thesis's tail rotor sits near its fold (docs/validation.md, ninth
    part), where r50's N_coll_tr grows about as n^2.9 and N_r as n^1.8 against the blade elements' n^2 and n.

Usage: rotor_speed_scaling_test.py HELISIM
"""
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import independent_records as ir  # noqa: E402

RPM_MR, RPM_TR = 870.0, 5400.0  # Appendix A (the tail rotor is geared to the main rotor)

# (state row, state column) of F, and (state row, channel) of G.
F_ENTRIES = [("q", "q"), ("p", "p"),
             ("q", "beta_c_cr"), ("q", "beta_s_cr"), ("p", "beta_c_cr"), ("p", "beta_s_cr"),
             ("w", "w"), ("beta_c_cr", "beta_c_cr"), ("beta_s_cr", "beta_s_cr")]
G_ENTRIES = [("q", "b1"), ("q", "a1"), ("p", "b1"), ("p", "a1"), ("w", "coll_mr"),
             ("beta_c_cr", "b1"), ("beta_s_cr", "a1"), ("r", "coll_mr")]


def linearize(tool, n):
    args = [tool, "linearize", "--bare", "--json"]
    if n != 1.0:
        args += ["--set", f"RPM_MR={RPM_MR * n}", "--set", f"RPM_TR={RPM_TR * n}"]
    r = subprocess.run(args, capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise SystemExit(f"helisim linearize at n = {n} failed ({r.returncode}): {r.stderr[-500:]}")
    d = json.loads(r.stdout)
    if d["states"] != ir.STATES or d["inputs"] != ir.CHANNELS:
        raise SystemExit(f"helisim linearize: states {d['states']}, inputs {d['inputs']} (expected {ir.STATES}, "
                         f"{ir.CHANNELS})")
    return np.array(d["F"]), np.array(d["G"])


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    tool = sys.argv[1]
    a, b, _ = ir.thesis_model()
    f1, g1 = linearize(tool, 1.0)
    s, c = ir.STATES.index, ir.CHANNELS.index
    failures = []
    for n in (0.95, 1.0677):
        fn, gn = linearize(tool, n)
        an, bn = ir.rotor_speed_model(a, b, n)
        tol = 0.25 * abs(n * n - 1.0)
        entries = [(f"F[{i},{j}]", fn[s(i), s(j)] / f1[s(i), s(j)], an[s(i), s(j)] / a[s(i), s(j)])
                   for i, j in F_ENTRIES]
        entries += [(f"G[{i},{j}]", gn[s(i), c(j)] / g1[s(i), c(j)], bn[s(i), c(j)] / b[s(i), c(j)])
                    for i, j in G_ENTRIES]
        print(f"n = {n}: ratio at n over ratio at 1, tolerance {tol:.4f}")
        for name, r50, gen in entries:
            ok = abs(gen - r50) <= tol
            print(f"  {name:24s} r50 {r50:7.4f}  generator {gen:7.4f}  {'ok' if ok else 'FAIL'}")
            if not ok:
                failures.append(f"n = {n} {name}: generator {gen:.4f}, r50 {r50:.4f} (tolerance {tol:.4f})")
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("PASSED")
    return 0


if __name__ == "__main__":
    sys.exit(main())

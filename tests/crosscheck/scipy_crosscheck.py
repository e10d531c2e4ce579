"""Cross-check helisim's eigenvalues and frequency responses against SciPy.

Usage: scipy_crosscheck.py [--self-test] PATH_TO_HELISIM

For each configuration, the F and G printed by `helisim linearize --json` are
taken as given; SciPy recomputes the eigenvalues of F and the frequency
responses of (F, G) and compares them with the tool's "modes" and with
`helisim bode --json`. The last line is "N passed, M failed"; the exit status
is 1 if any check failed.

--self-test perturbs F[q][q] before the SciPy side is computed. The comparison
must then report failures in both the eigenvalue and the frequency-response
checks (errors such as a missing tool do not count); the exit status is 0 if
it does, 1 if it does not.
"""

import json
import subprocess
import sys
import warnings

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

CONFIGURATIONS = [
    ("default", []),
    ("no-control-rotor", ["--no-control-rotor"]),
    ("r50-avionics", ["--params", "r50-avionics"]),
]
PAIRS = [("a1", "p"), ("b1", "q"), ("coll_mr", "w"), ("coll_tr", "r")]
DELAYS = [0.0, 0.1]
POINTS = 60
EIG_RTOL = 1e-6
BODE_RTOL = 1e-6
SELF_TEST_STATE = "q"
SELF_TEST_RELATIVE_PERTURBATION = 1e-3


class CheckError(Exception):
    pass


def run_json(helisim, args):
    cmd = [helisim] + args
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise CheckError(f"cannot run {' '.join(cmd)}: {e}")
    if proc.returncode != 0:
        raise CheckError(f"{' '.join(cmd)} exited {proc.returncode}: {proc.stderr.strip()}")
    try:
        return json.loads(proc.stdout)
    except json.JSONDecodeError as e:
        raise CheckError(f"{' '.join(cmd)} printed invalid JSON: {e}")


def linear_model(helisim, flags, perturb):
    lin = run_json(helisim, ["linearize", "--json"] + flags)
    states, inputs = lin["states"], lin["inputs"]
    F = np.array(lin["F"], dtype=float)
    G = np.array(lin["G"], dtype=float)
    n = len(states)
    if F.shape != (n, n) or G.shape != (n, len(inputs)):
        raise CheckError(f"F is {F.shape} and G is {G.shape} for {n} states and {len(inputs)} inputs")
    if perturb:
        i = states.index(SELF_TEST_STATE)
        F[i, i] += SELF_TEST_RELATIVE_PERTURBATION * max(1.0, abs(F[i, i]))
    return lin, states, inputs, F, G


def check_eigenvalues(lin, F):
    reference = scipy.linalg.eigvals(F)
    tool = np.array([complex(m["re"], m["im"]) for m in lin["modes"]])
    if len(tool) != len(reference):
        raise CheckError(f"tool lists {len(tool)} modes, F has {len(reference)} eigenvalues")
    distance = np.abs(reference[:, None] - tool[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(distance)
    scale = np.maximum(1.0, np.abs(reference[rows]))
    ratio = distance[rows, cols] / (EIG_RTOL * scale)
    worst = int(np.argmax(ratio))
    ok = bool(np.all(ratio <= 1.0))
    detail = (f"{len(reference)} eigenvalues, worst |diff| {distance[rows, cols][worst]:.3e} at "
              f"{reference[rows][worst]:.6g} (tolerance {EIG_RTOL * scale[worst]:.3e})")
    return ok, detail


def check_bode(helisim, flags, states, inputs, F, G, inp, out, delay):
    args = ["bode", "--json", "--points", str(POINTS), "--input", inp, "--output", out]
    if delay:
        args += ["--delay", repr(delay)]
    bode = run_json(helisim, args + flags)
    w = np.array(bode["freq_rad_s"], dtype=float)
    gain = np.array(bode["gain_db"], dtype=float)
    phase = np.array(bode["phase_deg"], dtype=float)
    if not len(w) == len(gain) == len(phase) == POINTS:
        raise CheckError(f"expected {POINTS} points, got {len(w)} frequencies, {len(gain)} gains, "
                         f"{len(phase)} phases")
    if float(bode["delay_s"]) != delay:
        raise CheckError(f"tool reports delay {bode['delay_s']} s, asked for {delay} s")

    k = inputs.index(inp)
    C = np.zeros((1, len(states)))
    C[0, states.index(out)] = 1.0
    system = scipy.signal.StateSpace(F, G[:, [k]], C, np.zeros((1, 1)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
        _, H = scipy.signal.freqresp(system, w)
    H = np.asarray(H).ravel() * np.exp(-1j * w * delay)

    ref_gain = 20.0 * np.log10(np.abs(H))
    ref_phase = np.degrees(np.angle(H))
    gain_err = np.abs(ref_gain - gain)
    phase_err = np.abs((phase - ref_phase + 180.0) % 360.0 - 180.0)
    gain_ratio = gain_err / (BODE_RTOL * (1.0 + np.abs(gain)))
    phase_ratio = phase_err / (BODE_RTOL * (1.0 + np.abs(phase)))
    ok = bool(np.all(gain_ratio <= 1.0) and np.all(phase_ratio <= 1.0))
    g, p = int(np.nanargmax(gain_ratio)), int(np.nanargmax(phase_ratio))
    detail = (f"worst gain diff {gain_err[g]:.3e} dB at {w[g]:.4g} rad/s, "
              f"worst phase diff {phase_err[p]:.3e} deg at {w[p]:.4g} rad/s")
    return ok, detail


def main(argv):
    args = argv[1:]
    self_test = "--self-test" in args
    args = [a for a in args if a != "--self-test"]
    if len(args) != 1:
        print("usage: scipy_crosscheck.py [--self-test] PATH_TO_HELISIM", file=sys.stderr)
        return 2
    helisim = args[0]

    results = []

    def record(kind, name, check):
        try:
            ok, detail = check()
            status = "pass" if ok else "fail"
        except (CheckError, KeyError, ValueError, TypeError) as e:
            status, detail = "error", f"error: {type(e).__name__}: {e}"
        results.append((kind, status))
        print(f"{'PASS' if status == 'pass' else 'FAIL'} {name}: {detail}", flush=True)

    if self_test:
        print(f"self-test: F[{SELF_TEST_STATE}][{SELF_TEST_STATE}] perturbed by "
              f"{SELF_TEST_RELATIVE_PERTURBATION:g} * max(1, |F[{SELF_TEST_STATE}][{SELF_TEST_STATE}]|); "
              f"the checks below should FAIL")

    for config, flags in CONFIGURATIONS:
        try:
            lin, states, inputs, F, G = linear_model(helisim, flags, self_test)
        except (CheckError, KeyError, ValueError, TypeError) as e:
            results.append(("eig", "error"))
            print(f"FAIL linearize [{config}]: error: {e}", flush=True)
            continue
        record("eig", f"eigenvalues [{config}]", lambda: check_eigenvalues(lin, F))
        for inp, out in PAIRS:
            for delay in DELAYS:
                record("bode", f"bode {out}/{inp} delay {delay:g} s [{config}]",
                       lambda: check_bode(helisim, flags, states, inputs, F, G, inp, out, delay))

    passed = sum(status == "pass" for _, status in results)
    failed = len(results) - passed
    if self_test:
        errors = sum(status == "error" for _, status in results)
        eig_failed = sum(status == "fail" for kind, status in results if kind == "eig")
        bode_failed = sum(status == "fail" for kind, status in results if kind == "bode")
        detected = errors == 0 and eig_failed > 0 and bode_failed > 0
        print(f"self-test {'OK' if detected else 'FAILED'}: the perturbed comparison failed "
              f"{eig_failed} eigenvalue and {bode_failed} frequency-response checks, {errors} errors")
        print(f"{passed} passed, {failed} failed")
        return 0 if detected else 1
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

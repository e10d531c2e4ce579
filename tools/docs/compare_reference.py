#!/usr/bin/python3
"""Compares helisim's trims, linear models and modes with the thesis's tables (tests/reference/*.csv).

Usage: /usr/bin/python3 tools/docs/compare_reference.py PATH_TO_HELISIM > docs/reference_comparison.md
Prints Markdown: per case, every F and G entry beside the thesis's value with the relative error, and the modes.
"""
import csv
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REF = os.path.join(HERE, "..", "..", "tests", "reference")


def table(name):
    rows = [r for r in csv.reader(open(os.path.join(REF, name))) if r and not r[0].startswith("#")]
    return rows[0], rows[1:]


def matrix(name):
    header, rows = table(name)
    return header[1:], {r[0]: dict(zip(header[1:], map(float, r[1:]))) for r in rows}


def helisim(tool, *args):
    out = subprocess.run([tool, *args, "--json", "--units", "english"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def rel(a, b):
    return abs(a - b) / abs(b) if b != 0 else float("nan")


def compare_matrix(title, ours, states, inputs, ref_name, is_g):
    cols, ref = matrix(ref_name)
    idx = {s: i for i, s in enumerate(states)}
    print(f"\n#### {title} (`{ref_name}`)\n")
    print("| row | column | thesis | helisim | error |")
    print("|---|---|---:|---:|---:|")
    for row, values in ref.items():
        if row not in idx:
            continue
        for col, thesis in values.items():
            key = {"coll_MR": "coll_mr", "B1": "b1", "A1": "a1", "coll_TR": "coll_tr"}.get(col, col)
            j = inputs.index(key) if is_g else idx.get(key)
            if j is None:
                continue
            value = ours[idx[row]][j]
            if thesis == 0 and abs(value) < 1e-3:
                continue
            err = rel(value, thesis)
            mark = "" if thesis == 0 else f"{100 * err:.1f} %"
            print(f"| {row} | {col} | {thesis:.4f} | {value:.4f} | {mark} |")


def compare_modes(ours, ref_name):
    header, rows = table(ref_name)
    print(f"\n#### Modes (`{ref_name}`)\n")
    print("| thesis eigenvalue | thesis name | helisim eigenvalue | helisim name | frequency error |")
    print("|---|---|---|---|---:|")
    used = set()
    for r in rows:
        lam = complex(float(r[0]), float(r[1]))
        candidates = [k for k in range(len(ours)) if k not in used]
        if "control_rotor" in r[4] and not any("control_rotor" in m["name"] for m in ours) and len(ours) < len(rows):
            print(f"| {lam.real:.4f} {lam.imag:+.4f}j | {r[4]} | (no control-rotor states in this model) | | |")
            continue
        best = min(candidates, key=lambda k: abs(complex(ours[k]["re"], ours[k]["im"]) - lam))
        used.add(best)
        m = ours[best]
        err = rel(m["freq"], abs(lam))
        print(f"| {lam.real:.4f} {lam.imag:+.4f}j | {r[4]} | {m['re']:.4f} {m['im']:+.4f}j | {m['name']} | {100 * err:.1f} % |")


def main():
    tool = sys.argv[1]
    cases = [
        ("Hover, no control rotor", ["--no-control-rotor"], "table_5_2_F_hover_no_cr.csv", "table_5_3_G_hover_no_cr.csv",
         "table_5_4_modes_hover_no_cr.csv"),
        ("Hover, control rotor", [], "table_5_5_F_hover_cr.csv", "table_5_6_G_hover_cr.csv", "table_5_7_modes_hover_cr.csv"),
        ("Hover, control rotor, avionics box", ["--params", "r50-avionics"], "appendix_d_F_hover_cr_avionics.csv",
         "appendix_d_G_hover_cr_avionics.csv", "appendix_d_modes_hover_cr_avionics.csv"),
    ]
    for title, args, f_name, g_name, m_name in cases:
        lin = helisim(tool, "linearize", *args)
        print(f"\n### {title}")
        compare_matrix("F", lin["F"], lin["states"], lin["inputs"], f_name, False)
        compare_matrix("G", lin["G"], lin["states"], lin["inputs"], g_name, True)
        compare_modes(lin["modes"], m_name)


if __name__ == "__main__":
    main()

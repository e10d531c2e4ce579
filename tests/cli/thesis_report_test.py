#!/usr/bin/python3
"""helisim thesis end to end: the report exists with every table and figure, and no entry is outside its tolerance.

Usage: thesis_report_test.py PATH_TO_HELISIM. Fails on any report.csv row with status FAIL, on a finding without its
reason, on a missing table, figure or reference value, and on a report whose count of compared values is not the
reference's (so an entry cannot silently drop out).
"""
import csv
import os
import subprocess
import sys
import tempfile

tool = sys.argv[1]
REFERENCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference")  # the thesis's tables
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)


bad = subprocess.run([tool, "thesis", "--out", "/proc/helisim-thesis"], capture_output=True, text=True, timeout=60)
check(bad.returncode == 2 and "--out" in bad.stderr, f"uncreatable --out: exit {bad.returncode}, {bad.stderr[-200:]}")
bad = subprocess.run([tool, "thesis", "--no-such-option"], capture_output=True, text=True, timeout=60)
check(bad.returncode == 2, f"unknown option: exit {bad.returncode}")

with tempfile.TemporaryDirectory() as out:
    r = subprocess.run([tool, "thesis", "--out", out], capture_output=True, text=True, timeout=600)
    check(r.returncode == 0, f"helisim thesis exit {r.returncode}: {r.stderr[-500:]}")
    rows = list(csv.DictReader(open(os.path.join(out, "report.csv"))))
    for row in rows:
        check(row["status"] != "FAIL", f"{row['table']} {row['item']}: printed {row['printed']}, helisim "
              f"{row['helisim']}, error {row['error']} beyond {row['kind']} {row['tolerance']}")
        check(row["status"] != "finding" or "docs/" in row["note"], f"{row['table']} {row['item']}: finding without "
              "its documented reason")
        check(row["status"] in ("ok", "FAIL", "finding", "info"), f"unknown status {row['status']}")
    tables = {row["table"] for row in rows}
    for t in ("table_5_1", "tables_5_2-5_4", "tables_5_5-5_7", "appendix_d", "table_7_1", "table_7_2_bare",
              "table_7_2_flight", "table_7_3", "table_7_4", "eq_7_10", "figure_8_3"):
        check(t in tables, f"table {t} missing from the report")
    for f in ("figure_5_2_poles_no_cr.png", "figure_5_3_poles_cr.png", "figure_5_4_poles_longitudinal.png",
              "figure_5_5_poles_lateral.png", "figure_7_1_trim_table.png", "figure_7_7_bode_pitch.png",
              "figure_8_3_nn_doublets.png", "report.md", "table_7_2_fits.csv", "figure_7_1_trim_table.csv"):
        check(os.path.exists(os.path.join(out, f)) and os.path.getsize(os.path.join(out, f)) > 0, f"{f} missing")
    # Every printed Table 7.3/7.4 parameter and every Table 7.2 and Eq. 7.10 value is in the report.
    count = lambda t: sum(1 for row in rows if row["table"] == t)
    check(count("table_7_3") == 8 + 1 and count("table_7_4") == 9 + 1, "Tables 7.3/7.4 incomplete")
    check(count("table_7_2_flight") == 3 * 4 and count("table_7_2_bare") == 3 * 4, "Table 7.2 incomplete")
    # The judgement again, from the report's own columns and not from its status: the error of the printed and
    # helisim values by the row's kind, against its tolerance.
    for row in rows:
        if row["kind"] not in ("rel", "abs"):
            continue
        printed, ours, tol = float(row["printed"]), float(row["helisim"]), float(row["tolerance"])
        err = abs(ours - printed) / abs(printed) if row["kind"] == "rel" else abs(ours - printed)
        if row["table"] == "figure_8_3":  # a one-sided requirement: the ratio at most 0.5
            err = max(0.0, ours - printed)
        check(err <= tol, f"{row['table']} {row['item']}: printed {printed}, helisim {ours}: {row['kind']} error "
              f"{err:.4g} beyond {tol}")
        # No tolerance wider than the ones docs/flight_test.md states: 15 % relative; absolute 0.02 rad (trims,
        # step fits), 1e-3 (printed zeros), 0.5 (the Figure 8.3 ratio), below 1 for V / V0.
        ceiling = 0.15 if row["kind"] == "rel" else (1.0 if row["item"].startswith("V / V0") else 0.5)
        check(tol <= ceiling, f"{row['table']} {row['item']}: tolerance {tol} wider than {ceiling}")
    # Every printed value of the tables read from ../shared/reference is a number of those files: the report
    # cannot compare against a value of its own making.
    # Two derived kinds: a printed eigenvalue's magnitude, and Table 7.2's steady-state gain b / a.
    reference_numbers = []
    for name in os.listdir(REFERENCE):
        if name.endswith(".csv"):
            lines = [line for line in csv.reader(open(os.path.join(REFERENCE, name)))
                     if line and not line[0].startswith("#")]
            for line in lines:
                for cell in line:
                    try:
                        reference_numbers.append(float(cell))
                    except ValueError:
                        pass
            head = lines[0]
            for line in lines[1:]:
                if "re" in head and "im" in head:
                    reference_numbers.append(abs(complex(float(line[head.index("re")]), float(line[head.index("im")]))))
                if "minus_a" in head and "b" in head:
                    reference_numbers.append(float(line[head.index("b")]) / float(line[head.index("minus_a")]))
    from_reference = ("table_5_1", "tables_5_2-5_4", "tables_5_5-5_7", "appendix_d", "table_7_1", "table_7_2_bare",
                      "table_7_2_flight", "table_7_3", "table_7_4")
    for row in rows:
        if row["table"] in from_reference and not row["item"].startswith("V / V0"):
            printed = float(row["printed"])
            check(any(abs(abs(printed) - abs(x)) <= 1e-9 * max(1.0, abs(x)) for x in reference_numbers),
                  f"{row['table']} {row['item']}: printed {printed} is in no reference table")
    judged = [row for row in rows if row["status"] in ("ok", "FAIL")]
    check(len(judged) > 150, f"only {len(judged)} values judged against a tolerance")
    print(f"{len(rows)} rows, {len(judged)} judged, "
          f"{sum(1 for row in rows if row['status'] == 'finding')} findings")

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)

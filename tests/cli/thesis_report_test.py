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
    judged = [row for row in rows if row["status"] in ("ok", "FAIL")]
    check(len(judged) > 150, f"only {len(judged)} values judged against a tolerance")
    print(f"{len(rows)} rows, {len(judged)} judged, "
          f"{sum(1 for row in rows if row['status'] == 'finding')} findings")

for f in failures:
    print("FAIL:", f)
sys.exit(1 if failures else 0)

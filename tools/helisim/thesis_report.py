#!/usr/bin/python3
"""helisim thesis's report: every value helisim computes for the thesis's Chapters 5, 7 and 8 beside the printed one.

Usage: /usr/bin/python3 thesis_report.py THESIS_DATA.json REFERENCE_DIR OUT_DIR
Writes OUT_DIR/report.md, OUT_DIR/report.csv (one row per compared value: table, item, printed, helisim, error,
tolerance, status), one CSV per table and one PNG per figure. status: ok, FAIL (outside the tolerance), finding (a
value the model does not reach, with its reason, docs/flight_test.md and docs/model.md), info (shown, no tolerance).
Tolerances: docs/flight_test.md ("Tolerances").
"""
import csv
import json
import math
import os
import sys

import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

DATA, REF, OUT = sys.argv[1], sys.argv[2], sys.argv[3]
data = json.load(open(DATA))
rows = []  # table, item, printed, value, error, tolerance, status, note

CTRL = {"coll_MR": 0, "B1": 1, "A1": 2, "coll_TR": 3}
TRIM_COLS = [("theta0", "theta0"), ("phi0", "phi0"), ("B1_SP_long_cyclic", "b1"), ("A1_SP_lat_cyclic", "a1"),
             ("coll_MR", "coll_mr"), ("coll_TR", "coll_tr")]


def table(name):
    lines = [r for r in csv.reader(open(os.path.join(REF, name))) if r and not r[0].startswith("#")]
    return lines[0], lines[1:]


def add(tab, item, printed, value, kind, tol=None, note=""):
    """kind: 'rel' (relative error <= tol), 'abs' (|diff| <= tol), 'finding' (not judged, note says why), 'info'."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        err = float("nan")
    elif kind == "rel":
        err = abs(value - printed) / abs(printed)
    else:
        err = abs(value - printed)
    if kind in ("rel", "abs"):
        status = "ok" if (math.isfinite(err) and err <= tol) else "FAIL"
    else:
        status = kind
    rows.append([tab, item, printed, value, err, tol if tol is not None else "", kind, status, note])


# ---- Chapter 5 and Appendix D: F, G, modes, trims.
# Tolerances of tests/analysis/reference_tables_test.cpp: diagonal stability and control derivatives 10 %, mode
# frequencies 15 % with the same kind, trims 0.01 rad; printed zeros within 1e-3 (F) or 1e-6 (G). Three Appendix D
# control derivatives scale with the trim pitch angle (docs/model.md, "Not reached").
BOX_THETA = "proportional to the trim pitch angle (0.0096 vs 0.0073 rad), docs/model.md Not reached"
UNREACHED = {("appendix_d_G_hover_cr_avionics.csv", "u", "coll_MR"), ("appendix_d_G_hover_cr_avionics.csv", "w", "B1"),
             ("appendix_d_G_hover_cr_avionics.csv", "q", "coll_MR")}


def compare_linear(tab_f, tab_g, tab_m, lin, label):
    idx = {s: i for i, s in enumerate(lin["states"])}
    F, G = np.array(lin["F"]), np.array(lin["G"])
    header, body = table(tab_f)
    for r in body:
        if r[0] not in idx:
            continue
        for col, text in zip(header[1:], r[1:]):
            if col not in idx:
                continue
            printed, value = float(text), F[idx[r[0]], idx[col]]
            item = f"F({r[0]},{col})"
            if r[0] == col:
                if printed == 0:
                    add(label, item, printed, value, "abs", 1e-3)
                else:
                    add(label, item, printed, value, "rel", 0.10)
            elif printed != 0 or abs(value) > 1e-3:
                add(label, item, printed, value, "info")
    header, body = table(tab_g)
    for r in body:
        if r[0] not in idx:
            continue
        for col, text in zip(header[1:], r[1:]):
            printed, value = float(text), G[idx[r[0]], CTRL[col]]
            item = f"G({r[0]},{col})"
            if (tab_g, r[0], col) in UNREACHED:
                add(label, item, printed, value, "finding", note=BOX_THETA)
            elif printed == 0:
                add(label, item, printed, value, "abs", 1e-6)
            else:
                add(label, item, printed, value, "rel", 0.10)
    header, body = table(tab_m)
    ours = [complex(m["re"], m["im"]) for m in lin["modes"]]
    used = set()
    has_cr = "beta_c_cr" in idx
    for r in body:
        lam = complex(float(r[0]), float(r[1]))
        if not has_cr and "control_rotor" in r[4]:
            continue
        best = min((k for k in range(len(ours)) if k not in used), key=lambda k: abs(ours[k] - lam))
        used.add(best)
        same_kind = (abs(lam.imag) > 0) == (abs(ours[best].imag) > 0)
        add(label, f"mode {r[4]} {lam.real:+.4f}{lam.imag:+.4f}j |lambda|", abs(lam),
            abs(ours[best]) if same_kind else float("nan"), "rel", 0.15,
            f"helisim {ours[best].real:+.4f}{ours[best].imag:+.4f}j {lin['modes'][best]['name']}")


def compare_trims(tab, ours, swapped_rows):
    header, body = table(tab)
    for r in body:
        if r[0] not in ours:
            continue
        printed = dict(zip(header[1:], map(float, r[1:])))
        for col, key in TRIM_COLS:
            src = col
            if r[0] in swapped_rows and col.startswith("B1"):
                src = "A1_SP_lat_cyclic"
            elif r[0] in swapped_rows and col.startswith("A1"):
                src = "B1_SP_long_cyclic"
            note = "thesis's B1/A1 columns swapped (docs/model.md Finding 4)" if src != col else ""
            add(tab.split("_trim")[0] if "7_1" in tab else "table_5_1", f"{r[0]} {key}", printed[src], ours[r[0]][key],
                "abs", 0.01, note)


c5, c7, c8 = data["chapter5"], data["chapter7"], data["chapter8"]
compare_trims("table_5_1_trim_hover.csv", c5["table_5_1"], {"hover_with_control_rotor"})
compare_linear("table_5_2_F_hover_no_cr.csv", "table_5_3_G_hover_no_cr.csv", "table_5_4_modes_hover_no_cr.csv",
               c5["table_5_2_5_4"], "tables_5_2-5_4")
compare_linear("table_5_5_F_hover_cr.csv", "table_5_6_G_hover_cr.csv", "table_5_7_modes_hover_cr.csv",
               c5["table_5_5_5_7"], "tables_5_5-5_7")
compare_linear("appendix_d_F_hover_cr_avionics.csv", "appendix_d_G_hover_cr_avionics.csv",
               "appendix_d_modes_hover_cr_avionics.csv", c7["appendix_d"], "appendix_d")
compare_trims("table_7_1_trim.csv", c7["table_7_1"], set(c7["table_7_1"].keys()))

# ---- Eq. 7.10: the decoupled longitudinal model (Appendix D's rows and columns), same rules as the F and G tables.
header, body = table("eq_7_10_longitudinal_model_avionics.csv")
F710, G710 = np.array(c7["eq_7_10"]["F"]), np.array(c7["eq_7_10"]["G"])[:, 0]
names = c7["eq_7_10"]["states"]
for i, r in enumerate(body):
    for j, (col, text) in enumerate(zip(header[1:], r[1:])):
        printed = float(text)
        value = G710[i] if col == "long" else F710[i, names.index(col)]
        item = f"{'G' if col == 'long' else 'F'}({r[0]},{col})"
        if col == "long" and r[0] == "w":
            add("eq_7_10", item, printed, value, "finding", note=BOX_THETA)
        elif col == "long" or r[0] == col:
            add("eq_7_10", item, printed, value, "abs" if printed == 0 else "rel", 1e-3 if printed == 0 else 0.10)
        elif printed != 0 or abs(value) > 1e-3:
            add("eq_7_10", item, printed, value, "info")

# ---- Table 7.2: Eq. 7.3 fitted to sine dwells on the simulation. Goal: a, b within 15 %, Td within 0.02 s.
# Table 7.2 entries the model does not reach, each with its finding (docs/flight_test.md).
NO_LAG = ("the model's rate response has no first-order lag in the band (its poles and zeros near 9 rad/s cancel): "
          "docs/flight_test.md Finding 1")
T72_FINDINGS = {
    ("p", "-a"): NO_LAG, ("q", "-a"): NO_LAG,
    ("p", "b"): "b = (b/a) a follows a: docs/flight_test.md Finding 1",
    ("q", "b"): "b = (b/a) a follows a: docs/flight_test.md Finding 1",
    ("p", "b/a"): "the model's roll is more sensitive than the flight's, as the thesis found (Sec. 7.2.2, Appendix D "
                  "vs Table 7.2): docs/flight_test.md Finding 2",
    ("q", "Td"): "the model's pitch response lags beyond first order (bare airframe alone: Td 0.08 s): "
                 "docs/flight_test.md Finding 1",
    ("r", "b"): "the model's N_collTR (156 1/s^2) is 15x the flight's b_r; the tail-rotor input's zero and gearing "
                "are not known: docs/flight_test.md Finding 3",
    ("r", "b/a"): "as b: docs/flight_test.md Finding 3",
}
header, body = table("table_7_2_identified_first_order.csv")
printed72 = {r[0]: dict(zip(header[1:], map(float, r[1:]))) for r in body}
t72 = []
for case in ("bare", "flight"):
    for ax in c7["table_7_2"][case]:
        name = ax["axis"]
        p = printed72[name]
        a = ax["a"] if ax["a"] is not None else float("inf")
        b = ax["b"] if ax["b"] is not None else float("inf")
        t72.append([case, name, -a, b, ax["td_s"], ax["gain"], p["minus_a"], p["b"], p["Td_s"],
                    p["b"] / -p["minus_a"], ax["rms_phase_deg"], ax["rms_gain_db"]])
        tab = f"table_7_2_{case}"
        if case == "bare":
            for k, pv, v in (("-a", p["minus_a"], -a), ("b", p["b"], b), ("Td", p["Td_s"], ax["td_s"]),
                             ("b/a", p["b"] / -p["minus_a"], ax["gain"])):
                add(tab, f"{name} {k}", pv, v, "info", note="bare airframe, true rates: what the findings add")
            continue
        for k, pv, v, kind, tol in (("-a", p["minus_a"], -a, "rel", 0.15), ("b", p["b"], b, "rel", 0.15),
                                    ("b/a", p["b"] / -p["minus_a"], ax["gain"], "rel", 0.15),
                                    ("Td", p["Td_s"], ax["td_s"], "abs", 0.02)):
            why = T72_FINDINGS.get((name, k))
            add(tab, f"{name} {k}", pv, v, "finding" if why else kind, None if why else tol, why or "")

# ---- Tables 7.3 and 7.4: output-error fits of Eq. 7.17 / 7.18 to simulated steps.
STEP_FINDING = ("the simulation is not the flight: its step response has the model's derivatives (Appendix D), not "
                "the flight's; docs/flight_test.md Finding 4")
header, body = table("table_7_3_7_4_step_response_fits.csv")
for r in body:
    key = "table_7_3" if r[0] == "7.3" else "table_7_4"
    theta = c7[key]["theta"]
    for k, text in enumerate(r[1:]):
        if text == "":
            continue
        add(key, f"a{k + 1}", float(text), theta[k], "finding", None, STEP_FINDING)
    # Eq. 7.11-7.16: Levenberg-Marquardt only accepts steps that lower V, so V / V0 < 1 or the fit did nothing.
    ratio_v = c7[key]["cost"] / c7[key]["initial_cost"]
    add(key, "V / V0 (Eq. 7.11)", 0.0, ratio_v, "abs", 0.999999,
        f"V {c7[key]['initial_cost']:.4g} -> {c7[key]['cost']:.4g} in {c7[key]['iterations']} steps, "
        f"{'converged' if c7[key]['converged'] else 'iteration bound reached'}")

# ---- Figure 8.3: the NN halves the pitch-rate tracking error of the wrong inversion model.
off, on = c8["nn_off"], c8["nn_on"]
ratio = on["tracking_rms_rad_s"][1] / off["tracking_rms_rad_s"][1]
add("figure_8_3", "q tracking RMS ratio NN on / off", 0.5, ratio, "abs", 0.5,
    "requirement: at most 0.5 (docs/nn_control.md); printed figure shows tracking, no number")
rows[-1][4] = max(0.0, ratio - 0.5) if math.isfinite(ratio) else float("nan")
rows[-1][7] = "ok" if ratio <= 0.5 and on["finite"] else "FAIL"

os.makedirs(OUT, exist_ok=True)
with open(os.path.join(OUT, "table_7_2_fits.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["case", "axis", "minus_a", "b", "Td_s", "gain_b_over_a", "printed_minus_a", "printed_b",
                "printed_Td_s", "printed_gain", "rms_phase_deg", "rms_gain_db"])
    w.writerows(t72)
with open(os.path.join(OUT, "figure_7_1_trim_table.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["speed_ft_s", "theta0", "phi0", "b1", "a1", "coll_mr", "coll_tr"])
    for r in c7["figure_7_1"]:
        w.writerow([r["speed_ft_s"], r["theta0"], r["phi0"], r["b1"], r["a1"], r["coll_mr"], r["coll_tr"]])


def poles(ax, lin, pick, label, marker):
    for m in lin["modes"]:
        if pick(m["name"]):
            ax.plot(m["re"], m["im"], marker, label=label)
            label = None


LON = ("pitch", "longitudinal", "heave", "surge")
LAT = ("roll", "lateral", "yaw", "sway", "spiral")
for fig_name, cases in (("figure_5_2_poles_no_cr", [(c5["table_5_2_5_4"], lambda n: True, "no control rotor", "kx")]),
                        ("figure_5_3_poles_cr", [(c5["table_5_5_5_7"], lambda n: True, "control rotor", "bo")]),
                        ("figure_5_4_poles_longitudinal",
                         [(c5["table_5_2_5_4"], lambda n: any(k in n for k in LON), "no control rotor", "kx"),
                          (c5["table_5_5_5_7"], lambda n: any(k in n for k in LON), "control rotor", "bo")]),
                        ("figure_5_5_poles_lateral",
                         [(c5["table_5_2_5_4"], lambda n: any(k in n for k in LAT), "no control rotor", "kx"),
                          (c5["table_5_5_5_7"], lambda n: any(k in n for k in LAT), "control rotor", "bo")])):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for lin, pick, label, marker in cases:
        poles(ax, lin, pick, label, marker)
    ax.axvline(0, color="0.5", lw=0.5)
    ax.set_xlabel("real [1/s]"), ax.set_ylabel("imaginary [rad/s]"), ax.grid(True), ax.legend()
    ax.set_title(fig_name.replace("_", " "))
    fig.savefig(os.path.join(OUT, fig_name + ".png"), dpi=110), plt.close(fig)

fig, ax = plt.subplots(figsize=(7, 4.5))
v = [r["speed_ft_s"] for r in c7["figure_7_1"]]
for key, label in (("coll_mr", "coll. main rotor"), ("b1", "long. cyclic"), ("a1", "lat. cyclic"),
                   ("coll_tr", "coll. tail rotor"), ("theta0", "body pitch"), ("phi0", "body roll")):
    ax.plot(v, [r[key] for r in c7["figure_7_1"]], "o-", label=label)
ax.set_xlabel("forward speed [ft/s]"), ax.set_ylabel("[rad]"), ax.grid(True), ax.legend(fontsize=8)
ax.set_title("Figure 7.1: trim table, r50-avionics")
fig.savefig(os.path.join(OUT, "figure_7_1_trim_table.png"), dpi=110), plt.close(fig)

f77 = c7["figure_7_7"]
w = np.array(f77["freq_rad_s"])
p = printed72["q"]
h_fl = p["b"] * np.exp(-1j * w * p["Td_s"]) / (1j * w - p["minus_a"])
# The delay that best puts helisim's Eq. 7.10 on the flight's phase (Table 7.2's fit) over the pitch dwells' band.
band = (w >= 2 * np.pi * 0.5) & (w <= 2 * np.pi * 2.0)
own = np.radians(f77["model_delay_phase_deg"]) + 0.31 * w
flight_phase = np.unwrap(np.angle(h_fl))
own = own + 2 * np.pi * np.round((flight_phase[band][0] - own[band][0]) / (2 * np.pi))
best_delay = float(np.sum(w[band] * (own[band] - flight_phase[band])) / np.sum(w[band] ** 2))
resid = float(np.degrees(np.sqrt(np.mean((own[band] - w[band] * best_delay - flight_phase[band]) ** 2))))
add("figure_7_7", "delay on Eq. 7.10 best matching the flight phase, 0.5-2 Hz [s]", 0.31, best_delay, "finding",
    note=f"against Table 7.2's fit (the flight's Bode points are not transcribed), rms phase residual {resid:.0f} deg: "
         "docs/flight_test.md Finding 1")
fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
a1.semilogx(w, f77["model_delay_gain_db"], label="Eq. 7.10 + 0.31 s (helisim)")
a1.semilogx(w, f77["r50_flight_gain_db"], label="r50-flight plant")
a1.semilogx(w, 20 * np.log10(np.abs(h_fl)), "--", label="flight, Table 7.2 fit")
a2.semilogx(w, f77["model_delay_phase_deg"])
a2.semilogx(w, f77["r50_flight_phase_deg"])
a2.semilogx(w, np.degrees(np.unwrap(np.angle(h_fl))), "--")
a1.set_ylabel("gain [dB]"), a2.set_ylabel("phase [deg]"), a2.set_xlabel("frequency [rad/s]")
a1.grid(True, which="both"), a2.grid(True, which="both"), a1.legend(fontsize=8)
a1.set_title("Figure 7.7: pitch rate per longitudinal cyclic")
fig.savefig(os.path.join(OUT, "figure_7_7_bode_pitch.png"), dpi=110), plt.close(fig)
with open(os.path.join(OUT, "figure_7_7_bode_pitch.csv"), "w", newline="") as f:
    wr = csv.writer(f)
    wr.writerow(["freq_rad_s", "eq_7_10_delay_gain_db", "eq_7_10_delay_phase_deg", "r50_flight_gain_db",
                 "r50_flight_phase_deg", "table_7_2_gain_db", "table_7_2_phase_deg"])
    ph = np.degrees(np.unwrap(np.angle(h_fl)))
    for k in range(len(w)):
        wr.writerow([w[k], f77["model_delay_gain_db"][k], f77["model_delay_phase_deg"][k], f77["r50_flight_gain_db"][k],
                     f77["r50_flight_phase_deg"][k], 20 * np.log10(abs(h_fl[k])), ph[k]])

for key, cols, labels, title in (("table_7_3", [0, 1, 4], ["v [ft/s]", "p [rad/s]", "phi [rad]"],
                                  "Figure 7.8: lateral step, r50-flight and Eq. 7.17 fit"),
                                 ("table_7_4", [1, 2, 3], ["p [rad/s]", "q [rad/s]", "r [rad/s]"],
                                  "Figure 7.9: longitudinal step, r50-flight and Eq. 7.18 fit")):
    s = c7[key]
    t, x, fit = np.array(s["t"]), np.array(s["x"]), np.array(s["fit"])
    fit_cols = [0, 1, 2] if key == "table_7_3" else [0, 1, 2]
    fig, axes = plt.subplots(len(cols) + 1, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(t, s["u"]), axes[0].set_ylabel("input [rad]")
    for ax, c, fc, lab in zip(axes[1:], cols, fit_cols, labels):
        ax.plot(t, x[:, c], label="simulated flight")
        ax.plot(t, fit[:, fc], "--", label="identified model")
        ax.set_ylabel(lab), ax.grid(True)
    axes[1].legend(fontsize=8), axes[0].set_title(title), axes[-1].set_xlabel("time [s]")
    fig.savefig(os.path.join(OUT, f"{'figure_7_8' if key == 'table_7_3' else 'figure_7_9'}_step.png"), dpi=110)
    plt.close(fig)

fig, ax = plt.subplots(figsize=(8, 4))
ax.plot(off["t"], off["q_cmd"], "k", lw=1, label="command")
ax.plot(off["t"], off["q"], label="NN off")
ax.plot(on["t"], on["q"], label="NN on")
ax.set_xlabel("time [s]"), ax.set_ylabel("q [rad/s]"), ax.grid(True), ax.legend(fontsize=8)
ax.set_title("Figure 8.3: pitch-rate doublets, inversion model diagonal x5")
fig.savefig(os.path.join(OUT, "figure_8_3_nn_doublets.png"), dpi=110), plt.close(fig)


# ---- Files.
os.makedirs(OUT, exist_ok=True)
HEAD = ["table", "item", "printed", "helisim", "error", "tolerance", "kind", "status", "note"]
with open(os.path.join(OUT, "report.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(HEAD)
    w.writerows(rows)
for tab in sorted({r[0] for r in rows}):
    with open(os.path.join(OUT, f"{tab}.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(HEAD)
        w.writerows([r for r in rows if r[0] == tab])

def fmt(x):
    if x == "" or x is None:
        return ""
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "n/a")
    return f"{x:.4g}"


with open(os.path.join(OUT, "report.md"), "w") as f:
    counts = {s: sum(1 for r in rows if r[7] == s) for s in ("ok", "FAIL", "finding", "info")}
    f.write("# helisim thesis: the thesis's tables and figures regenerated\n\n")
    f.write(f"{counts['ok']} within tolerance, {counts['FAIL']} outside, {counts['finding']} not reached "
            f"(each with its finding), {counts['info']} shown without a tolerance. Tolerances: kind `rel` is the "
            "relative error, `abs` the absolute one; docs/flight_test.md explains each.\n\n")
    f.write("Figures: " + ", ".join(f"[{n}]({n})" for n in sorted(os.listdir(OUT)) if n.endswith(".png")) + "\n\n")
    f.write("## Table 7.2 (Eq. 7.3 fitted to sine dwells)\n\n| case | axis | -a | b | Td [s] | b/a | printed -a | printed b"
            " | printed Td | printed b/a | rms phase [deg] |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n")
    for r in t72:
        f.write("| " + " | ".join([r[0], r[1]] + [fmt(v) for v in r[2:11]]) + " |\n")
    for tab in dict.fromkeys(r[0] for r in rows):
        f.write(f"\n## {tab}\n\n| item | printed | helisim | error | tolerance | status | note |\n"
                "|---|---:|---:|---:|---:|---|---|\n")
        for r in rows:
            if r[0] == tab:
                tol = f"{r[6]} {fmt(r[5])}" if r[5] != "" else ""
                f.write(f"| {r[1]} | {fmt(r[2])} | {fmt(r[3])} | {fmt(r[4])} | {tol} | {r[7]} | {r[8]} |\n")
print(f"helisim thesis: {counts['ok']} ok, {counts['FAIL']} outside tolerance, {counts['finding']} findings, "
      f"{counts['info']} shown; {os.path.join(OUT, 'report.md')}")

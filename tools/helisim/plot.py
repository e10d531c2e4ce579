"""Plots for the helisim command-line tool.

Usage: plot.py KIND DATA OUT_FILE

KIND is one of
  poles       DATA is the JSON of `helisim linearize --json`: pole map of F
  bode        DATA is the JSON of `helisim bode --json`: gain and phase
  trim-table  DATA is the JSON of `helisim trim-table --json`: trim vs speed
  timeseries  DATA is the CSV of `helisim simulate --csv`: time history
OUT_FILE ends in .png or .svg. helisim runs this script for `--plot FILE`.
"""

import csv
import json
import math
import os
import sys

USAGE = "usage: plot.py {poles|bode|trim-table|timeseries} DATA OUT_FILE (.png or .svg)"
FORMATS = {".png": "png", ".svg": "svg"}


class PlotError(Exception):
    pass


def load_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        raise PlotError(f"cannot read {path}: {e.strerror}")
    except json.JSONDecodeError as e:
        raise PlotError(f"{path} is not valid JSON: {e}")


def require(obj, key, where):
    if not isinstance(obj, dict) or key not in obj:
        raise PlotError(f"{where}: missing \"{key}\"")
    return obj[key]


def number(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PlotError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def number_list(obj, key, where):
    values = require(obj, key, where)
    if not isinstance(values, list) or not values:
        raise PlotError(f"{where}: \"{key}\" must be a non-empty list")
    return [number(v, f"{where} {key}[{i}]") for i, v in enumerate(values)]


def pretty(name):
    return str(name).replace("_", " ")


def plot_poles(data, plt):
    modes = require(data, "modes", "poles")
    if not isinstance(modes, list) or not modes:
        raise PlotError("poles: \"modes\" must be a non-empty list")
    poles = []
    for i, m in enumerate(modes):
        where = f"poles modes[{i}]"
        poles.append((number(require(m, "re", where), where + " re"),
                      number(require(m, "im", where), where + " im"),
                      str(require(m, "name", where)),
                      number(require(m, "freq", where), where + " freq"),
                      number(require(m, "damping", where), where + " damping")))

    names = list(dict.fromkeys(p[2] for p in poles))
    colours = {n: plt.cm.tab10(i % 10) for i, n in enumerate(names)}
    radius = max(math.hypot(p[0], p[1]) for p in poles)
    slow = [p for p in poles if math.hypot(p[0], p[1]) <= 0.2 * radius]
    zoom = 0 < len(slow) < len(poles)

    fig, axes = plt.subplots(1, 2 if zoom else 1, figsize=(13 if zoom else 8, 7), squeeze=False)
    panels = [(axes[0][0], poles, [p for p in poles if not (zoom and p in slow)], "all poles")]
    if zoom:
        panels.append((axes[0][1], slow, slow, "slow poles (zoom of the dashed box)"))

    limits = []
    for ax, subset, labelled, subtitle in panels:
        for name in names:
            pts = [p for p in subset if p[2] == name]
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "x", color=colours[name], markersize=9,
                        markeredgewidth=2)
        real_count = 0
        for re, im, name, _, _ in labelled:
            if im > 0:
                offset = (7, 5)
            elif im < 0:
                offset = (7, -13)
            else:
                offset = (-10, 9 if real_count % 2 == 0 else -15)
                real_count += 1
            ax.annotate(pretty(name), (re, im), textcoords="offset points", xytext=offset, fontsize=8,
                        color=colours[name])
        ax.axhline(0, color="0.4", linewidth=0.8)
        ax.axvline(0, color="0.4", linewidth=0.8)
        xs = [p[0] for p in subset] + [0.0]
        ys = [p[1] for p in subset] + [0.0]
        xspan = max(max(xs) - min(xs), 1e-3)
        yspan = max(max(ys) - min(ys), 1e-3)
        limits.append((min(xs) - 0.12 * xspan, max(xs) + 0.45 * xspan,
                       min(ys) - 0.12 * yspan, max(ys) + 0.12 * yspan))
        ax.set_xlim(*limits[-1][:2])
        ax.set_ylim(*limits[-1][2:])
        ax.set_xlabel("real part (1/s)")
        ax.set_ylabel("imaginary part (rad/s)")
        ax.set_title(subtitle)
        ax.grid(True, linestyle=":")
    if zoom:
        x0, x1, y0, y1 = limits[1]
        axes[0][0].add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, linestyle="--",
                                           edgecolor="0.3"))

    handles = [plt.Line2D([], [], marker="x", linestyle="none", color=colours[n], markersize=9,
                          markeredgewidth=2) for n in names]
    first = {n: next(p for p in poles if p[2] == n) for n in names}
    labels = [f"{pretty(n)}: \u03c9 = {first[n][3]:.3g} rad/s, \u03b6 = {first[n][4]:.3g}" for n in names]
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)

    states = data.get("states")
    size = f"{len(states)}-state " if isinstance(states, list) else ""
    units = data.get("units")
    fig.suptitle(f"Pole map of the {size}linear model" + (f" ({units} units)" if units else ""))
    fig.tight_layout(rect=(0, 0.035 * ((len(names) + 1) // 2) + 0.01, 1, 1))
    return fig


def plot_bode(data, plt):
    freq = number_list(data, "freq_rad_s", "bode")
    gain = number_list(data, "gain_db", "bode")
    phase = number_list(data, "phase_deg", "bode")
    if not len(freq) == len(gain) == len(phase):
        raise PlotError(f"bode: freq_rad_s, gain_db and phase_deg have lengths "
                        f"{len(freq)}, {len(gain)}, {len(phase)}")
    if min(freq) <= 0:
        raise PlotError("bode: frequencies must be positive for a log axis")
    inp = require(data, "input", "bode")
    out = require(data, "output", "bode")
    delay = number(data.get("delay_s", 0.0), "bode delay_s")

    fig, (ax_gain, ax_phase) = plt.subplots(2, 1, sharex=True, figsize=(8, 7))
    ax_gain.semilogx(freq, gain, color="tab:blue")
    ax_gain.set_ylabel("gain (dB)")
    ax_gain.grid(True, which="both", linestyle=":")
    ax_phase.semilogx(freq, phase, color="tab:red")
    ax_phase.set_ylabel("phase (deg)")
    ax_phase.set_xlabel("frequency (rad/s)")
    ax_phase.grid(True, which="both", linestyle=":")
    units = data.get("units")
    fig.suptitle(f"{out} / {inp}, delay {delay:g} s" + (f" ({units} units)" if units else ""))
    fig.tight_layout()
    return fig


TRIM_QUANTITIES = [
    ("state", "theta", "\u03b8, pitch attitude (rad)"),
    ("state", "phi", "\u03c6, roll attitude (rad)"),
    ("controls", "coll_mr", "main rotor collective (rad)"),
    ("controls", "b1", "b1, longitudinal cyclic (rad)"),
    ("controls", "a1", "a1, lateral cyclic (rad)"),
    ("controls", "coll_tr", "tail rotor collective (rad)"),
]


def plot_trim_table(data, plt):
    rows = require(data, "rows", "trim-table")
    if not isinstance(rows, list) or not rows:
        raise PlotError("trim-table: \"rows\" must be a non-empty list")
    speeds, converged, values = [], [], {q[1]: [] for q in TRIM_QUANTITIES}
    for i, row in enumerate(rows):
        where = f"trim-table rows[{i}]"
        speeds.append(number(require(row, "speed", where), where + " speed"))
        converged.append(bool(row.get("converged", True)))
        for group, key, _ in TRIM_QUANTITIES:
            values[key].append(number(require(require(row, group, where), key, f"{where} {group}"),
                                      f"{where} {group}.{key}"))

    axis = data.get("axis", "forward")
    units = data.get("units", "si")
    speed_unit = {"si": "m/s", "english": "ft/s"}.get(units, units)
    fig, axes = plt.subplots(3, 2, sharex=True, figsize=(10, 9))
    ok = [i for i, c in enumerate(converged) if c]
    bad = [i for i, c in enumerate(converged) if not c]
    for ax, (_, key, label) in zip(axes.flat, TRIM_QUANTITIES):
        ax.plot(speeds, values[key], "-", color="tab:blue", linewidth=1)
        ax.plot([speeds[i] for i in ok], [values[key][i] for i in ok], "o", color="tab:blue",
                markersize=4, label="converged")
        if bad:
            ax.plot([speeds[i] for i in bad], [values[key][i] for i in bad], "o", markerfacecolor="none",
                    markeredgecolor="tab:red", markersize=7, label="not converged")
        ax.set_ylabel(label)
        ax.grid(True, linestyle=":")
    for ax in axes[-1]:
        ax.set_xlabel(f"{axis} speed ({speed_unit}, {units} units)")
    if bad:
        axes[0][0].legend(fontsize=8)
    fig.suptitle(f"R-50 Trim Table: {axis} flight")
    fig.tight_layout()
    return fig


TIMESERIES_GROUPS = [
    ("controls (rad)", ["coll_mr", "b1", "a1", "coll_tr"]),
    ("angular rates (rad/s)", ["p", "q", "r"]),
    ("attitudes (rad)", ["phi", "theta"]),
    ("body velocities (m/s)", ["u", "v", "w"]),
]


def plot_timeseries(path, plt):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            needed = ["t"] + [c for _, cols in TIMESERIES_GROUPS for c in cols]
            missing = [c for c in needed if c not in header]
            if missing:
                raise PlotError(f"{path}: missing CSV column(s) {', '.join(missing)}")
            series = {c: [] for c in needed}
            for line, row in enumerate(reader, start=2):
                for c in needed:
                    try:
                        series[c].append(float(row[c]))
                    except (TypeError, ValueError):
                        raise PlotError(f"{path} line {line}: column {c} is not a number: {row[c]!r}")
    except OSError as e:
        raise PlotError(f"cannot read {path}: {e.strerror}")
    except UnicodeDecodeError:
        raise PlotError(f"{path} is not a text CSV file")
    if not series["t"]:
        raise PlotError(f"{path}: no data rows")

    fig, axes = plt.subplots(len(TIMESERIES_GROUPS), 1, sharex=True, figsize=(9, 10))
    for ax, (label, cols) in zip(axes, TIMESERIES_GROUPS):
        for c in cols:
            ax.plot(series["t"], series[c], label=c)
        ax.set_ylabel(label)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax.grid(True, linestyle=":")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Simulated time history: {os.path.basename(path)}")
    fig.tight_layout()
    return fig


KINDS = {"poles": plot_poles, "bode": plot_bode, "trim-table": plot_trim_table}


def main(argv):
    if len(argv) != 4:
        raise PlotError(USAGE)
    kind, data_path, out_path = argv[1:]
    if kind not in KINDS and kind != "timeseries":
        raise PlotError(f"unknown plot kind \"{kind}\"\n{USAGE}")
    fmt = FORMATS.get(os.path.splitext(out_path)[1].lower())
    if fmt is None:
        raise PlotError(f"output file {out_path} must end in .png or .svg")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if kind == "timeseries":
        fig = plot_timeseries(data_path, plt)
    else:
        data = load_json(data_path)
        if not isinstance(data, dict):
            raise PlotError(f"{data_path}: expected a JSON object")
        fig = KINDS[kind](data, plt)
    try:
        fig.savefig(out_path, format=fmt, dpi=120)
    except OSError as e:
        raise PlotError(f"cannot write {out_path}: {e.strerror}")
    plt.close(fig)


if __name__ == "__main__":
    try:
        main(sys.argv)
    except PlotError as e:
        print(f"plot.py: {e}", file=sys.stderr)
        sys.exit(1)

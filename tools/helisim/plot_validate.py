"""Plots of `helisim validate --report DIR`.

Usage: plot_validate.py PLOT_DATA.json DIR

Writes DIR/time_histories.png (measured, model before and after, per channel), DIR/residuals.png (measured minus
model, before and after) and DIR/bode.png (Welch estimate with coherence beside the model before and after).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        print("usage: plot_validate.py PLOT_DATA.json DIR", file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        d = json.load(f)
    out = sys.argv[2]
    t = d["t"]
    traces = d["traces"]
    n = max(1, len(traces))
    fig, axes = plt.subplots(n, 1, figsize=(11, 2.0 * n), sharex=True, squeeze=False)
    for ax, tr in zip(axes[:, 0], traces):
        ax.plot(t, tr["measured"], "k", lw=0.8, label="measured")
        ax.plot(t, tr["before"], "tab:red", lw=0.8, label="model")
        ax.plot(t, tr["after"], "tab:blue", lw=0.8, label="extended model")
        ax.set_ylabel(tr["channel"])
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("deviations from the record's start (segments re-initialised from the measured states)")
    fig.tight_layout()
    fig.savefig(out + "/time_histories.png", dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(n, 1, figsize=(11, 2.0 * n), sharex=True, squeeze=False)
    for ax, tr in zip(axes[:, 0], traces):
        ax.plot(t, [m - b for m, b in zip(tr["measured"], tr["before"])], "tab:red", lw=0.7, label="before")
        ax.plot(t, [m - a for m, a in zip(tr["measured"], tr["after"])], "tab:blue", lw=0.7, label="after")
        ax.set_ylabel(tr["channel"])
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("residuals, measured minus model")
    fig.tight_layout()
    fig.savefig(out + "/residuals.png", dpi=90)
    plt.close(fig)

    axes_data = d["axes"]
    if axes_data:
        fig, axes = plt.subplots(3, len(axes_data), figsize=(4 * len(axes_data), 8), squeeze=False)
        for i, a in enumerate(axes_data):
            f = a["freq_hz"]
            axes[0, i].semilogx(f, a["gain_db"], "k.", label="measured")
            axes[0, i].semilogx(f, a["model_gain_db"], "tab:red", label="model")
            axes[0, i].semilogx(f, a["final_gain_db"], "tab:blue", label="extended")
            axes[0, i].set_title(f"{a['output']} / {a['input']}")
            axes[1, i].semilogx(f, a["phase_deg"], "k.")
            axes[1, i].semilogx(f, a["model_phase_deg"], "tab:red")
            axes[1, i].semilogx(f, a["final_phase_deg"], "tab:blue")
            axes[2, i].semilogx(f, a["coherence"], "k")
            axes[2, i].set_ylim(0, 1.05)
            axes[2, i].set_xlabel("frequency [Hz]")
        axes[0, 0].set_ylabel("gain [dB]")
        axes[1, 0].set_ylabel("phase [deg]")
        axes[2, 0].set_ylabel("coherence")
        axes[0, 0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out + "/bode.png", dpi=90)
        plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())

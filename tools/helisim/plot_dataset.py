"""`helisim plot`: signals of a run's dataset (the recorder's HDF5, docs/runtime.md) against simulated time.

Usage: plot_dataset.py DATASET.h5 SIGNALS FRAMES OUT.png|.svg
SIGNALS: comma-separated TABLE.NAME, TABLE being a table without its helisim_ prefix (truth, sensors, ranging,
actuators, environment, ...) and NAME a scalar field, an array field's element FIELD[i], or an element's name (truth.p,
sensors.gyro_p, truth.down, ...). FRAMES: A:B (frames A to B, both included) or "" for all. An unknown signal, an empty
frame range or an unreadable file: the message (with the available signals) on stderr and exit status 2.
"""

import os
import sys

# Names of the elements of the array fields (the IDL's comments give their order).
ELEMENTS = {
    "position_ned_m": ["north", "east", "down"],
    "velocity_ned_m_s": ["v_north", "v_east", "v_down"],
    "velocity_body_m_s": ["u", "v", "w"],
    "euler_rad": ["phi", "theta", "psi"],
    "rates_body_rad_s": ["p", "q", "r"],
    "accel_body_m_s2": ["ax", "ay", "az"],
    "quaternion_wxyz": ["qw", "qx", "qy", "qz"],
    "rotor_tilt_rad": ["a1s", "b1s", "beta_c", "beta_s"],
    "controls_applied_rad": ["coll_mr", "b1", "a1", "coll_tr"],
    "gyro_rad_s": ["gyro_p", "gyro_q", "gyro_r"],
    "accel_m_s2": ["accel_x", "accel_y", "accel_z"],
    "gps_position_ned_m": ["gps_north", "gps_east", "gps_down"],
    "gps_velocity_ned_m_s": ["gps_v_north", "gps_v_east", "gps_v_down"],
    "mag_body": ["mag_x", "mag_y", "mag_z"],
    "wind_ned_m_s": ["wind_north", "wind_east", "wind_down"],
    "gust_body_m_s": ["gust_u", "gust_v", "gust_w"],
}
SKIP = {"frame", "sim_time_s", "receive_wall_time_s"}


class Bad(Exception):
    pass


def signals_of(f):
    """Every plottable signal: name -> (table, field, element index or None, unit from the field's name)."""
    found = {}
    for table in sorted(f.keys()):
        if not table.startswith("helisim_"):
            continue
        prefix = table[len("helisim_"):]
        dtype = f[table].dtype
        for field in dtype.names:
            if field in SKIP:
                continue
            shape = dtype[field].shape
            if not shape:
                found[f"{prefix}.{field}"] = (table, field, None)
                continue
            names = ELEMENTS.get(field, [])
            for i in range(shape[0]):
                found[f"{prefix}.{field}[{i}]"] = (table, field, i)
                if i < len(names):
                    found[f"{prefix}.{names[i]}"] = (table, field, i)
    return found


def unit(field):
    for suffix, u in (("_rad_s", "rad/s"), ("_m_s2", "m/s²"), ("_m_s", "m/s"), ("_rad", "rad"), ("_m", "m"),
                      ("_n", "N"), ("_kg_m3", "kg/m³"), ("_s", "s")):
        if field.endswith(suffix):
            return u
    return "-"


def main(argv):
    if len(argv) != 5:
        raise Bad("usage: plot_dataset.py DATASET.h5 SIGNALS FRAMES OUT")
    path, wanted, frames, out = argv[1], [s for s in argv[2].split(",") if s], argv[3], argv[4]
    if os.path.splitext(out)[1].lower() not in (".png", ".svg"):
        raise Bad(f"--out '{out}': a .png or .svg file")
    if not wanted:
        raise Bad("--signals: at least one TABLE.NAME")
    import h5py
    import numpy as np
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise Bad(f"{path}: not a readable HDF5 dataset ({e})")
    with f:
        available = signals_of(f)
        unknown = [s for s in wanted if s not in available]
        if unknown:
            raise Bad(f"{path}: no signal {', '.join(unknown)}; available: {', '.join(sorted(available))}")
        lo, hi = -np.inf, np.inf
        if frames:
            try:
                a, b = frames.split(":")
                lo, hi = int(a), int(b)
            except ValueError:
                raise Bad(f"--frames '{frames}': A:B, two frame numbers")
            if lo > hi or lo < 0:
                raise Bad(f"--frames '{frames}': 0 <= A <= B")
        import matplotlib
        matplotlib.use("Agg")
        matplotlib.rcParams["path.simplify"] = False  # every sample drawn
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(len(wanted), 1, sharex=True, figsize=(8, 2.2 * len(wanted) + 0.6), squeeze=False)
        for ax, name in zip(axes[:, 0], wanted):
            table, field, index = available[name]
            rows = f[table][:]
            keep = (rows["frame"] >= lo) & (rows["frame"] <= hi)
            if not keep.any():
                raise Bad(f"--frames '{frames}': no rows of {table} there (frames {rows['frame'].min()} to "
                          f"{rows['frame'].max()})")
            y = rows[field][keep] if index is None else rows[field][keep][:, index]
            ax.plot(rows["sim_time_s"][keep], y, lw=1.0)
            ax.set_ylabel(f"{name}\n[{unit(field)}]", fontsize=8)
            ax.grid(True, lw=0.3)
        axes[-1, 0].set_xlabel("simulated time [s]")
        fig.suptitle(os.path.basename(path) + (f", frames {frames}" if frames else ""), fontsize=9)
        fig.tight_layout()
        fig.savefig(out, dpi=110)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except Bad as e:
        print(f"helisim plot: {e}", file=sys.stderr)
        sys.exit(2)

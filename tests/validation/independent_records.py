"""Flight records made outside the project: an independent generator for `helisim validate` (issue 13).

It shares no code path with the fit. The aircraft is the thesis's printed linear hover model with the control rotor
(Table 5.5 F, Table 5.6 G, 10 states, English units converted here to SI) about the printed hover trim (Table 5.1,
its swapped cyclic columns put back: docs/model.md Finding 4), plus the heading (psi' = r); the tables' climb-power
erratum (Finding 7) is taken out of N_u, N_v, N_w with Appendix A's m g, Omega and I_z (--printed-climb-power keeps
it). Around it, written here from their definitions:
  - the linkage: the cyclic commands rotated by `control_phase_deg` (b1' = b1 cos - a1 sin, a1' = b1 sin + a1 cos)
    and each channel times `input_scale`, on the whole command (the recorded trim is the linkage's inverse of the
    hover trim);
  - second-order servos (natural frequency 40 rad/s, damping 0.7) with a rate limit of 3 rad/s, and pure delays
    (a buffer of 0.01 s steps);
  - Dryden-like turbulence: first-order Gauss-Markov gusts (0.1 m/s, L/V = 1 s) that the airframe's velocity
    derivatives see as air-relative velocity;
  - the pilot: a discrete LQR on the same linear model (scipy), through a 0.05 s first-order lag of the hands, with
    a doublet and a sine dwell per axis added to its command;
  - the rotor speed off nominal (`rotor_speed`, n = Omega/Omega_0): the model's rotor terms rescaled by blade-element
    momentum theory in hover (Appendix A's W, R, a, b, c; below, rotor_speed_model) and the trim collective moved to
    the BEMT hover collective at n Omega_0;
  - the gyros: (1 + scale) * rate + bias + coloured noise (a first-order Gauss-Markov process, 0.001 rad/s, 0.3 s, beside white
    noise); attitude and velocity noise white; an optional vibration pickup (a sine on p and q) outside the fit's
    vocabulary.
Zero-order hold at 100 Hz (scipy.linalg.expm of the augmented matrix); the record sampled at 100 Hz, or every
(100 / --sample-hz)-th sample of it.

Usage: independent_records.py OUT.csv --seed N [--effect NAME] [--duration S] [--truth-json FILE]
       [--flight K] [--no-excitation] [--extra-input doublet:CH:AMP:START:WIDTH ...]
--flight, --no-excitation and --extra-input fly a follow-up test of the same vehicle: the doublet validate
--suggest-test names, flown by the same pilot.
NAME: none, time_delay, control_phase, input_scale, sensor_scale, sensor_bias, rotor_speed, vibration (outside the vocabulary).
The drawn truth is written as JSON (--truth-json) for the batch to compare with.
"""
import argparse
import json
import math
import os
import sys

import numpy as np
import scipy.linalg

FT = 0.3048
REF = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference")
STATES = ["u", "w", "q", "theta", "beta_c_cr", "v", "p", "phi", "r", "beta_s_cr"]
VELOCITIES = [0, 1, 5]  # u, w, v rows/columns in ft/s
CHANNELS = ["coll_mr", "b1", "a1", "coll_tr"]
EFFECTS = ["none", "time_delay", "control_phase", "input_scale", "sensor_scale", "sensor_bias", "rotor_speed", "vibration"]
# Appendix A (thesis listing): weight [lb], main-rotor radius [ft], lift slope [1/rad], blades, chord [ft], speed [rpm].
WT_LB, R_FT, A_MR, B_MR, C_FT, RPM_MR = 97.85, 5.05, 6.0, 2.0, 0.354, 870.0
RHO_SLUG_FT3 = 0.002377  # sea level
IZ_SLUG_FT2 = 0.6 * 7.345  # Appendix A IZ
CDO = 0.010  # Appendix A: profile drag of the main-rotor blades
# The hub moment per flap tilt (the rotor_speed rescaling): the hub's height above the CG (Appendix A WL_HUB - WL_CG)
# [ft], the blade's flap inertia [slug ft^2] and the hinge offset the printed tables were made with (2.25 in; the
# listing prints E_MR = 0, docs/model.md).
H_HUB_FT, I_B_SLUG_FT2, E_HINGE_FT = (42.25 - 20.154) / 12.0, 0.86754, 2.25 / 12.0
# Appendix A's tail rotor: radius [ft], lift slope, solidity, speed [rpm]; its arm FS_TR - FS_CG [ft].
R_TR_FT, A_TR, SOL_TR, RPM_TR, D_TR_FT = 0.853, 3.0, 0.10807, 5400.0, (97.5 - 24.99) / 12.0



def read_table(name):
    rows = []
    with open(os.path.join(REF, name)) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            rows.append(line.strip().split(","))
    header, body = rows[0], rows[1:]
    return header[1:], [r[0] for r in body], np.array([[float(v) for v in r[1:]] for r in body])


def thesis_model(printed_climb_power=False):
    """Table 5.5/5.6 in SI, with psi appended: x = [u w q theta bc v p phi r bs psi]; the trim of Table 5.1 with its
    cyclic columns put back, and the climb-power erratum removed unless `printed_climb_power`."""
    _, _, f = read_table("table_5_5_F_hover_cr.csv")
    _, _, g = read_table("table_5_6_G_hover_cr.csv")
    s = np.ones(10)
    s[VELOCITIES] = FT
    f = (s[:, None] * f) / s[None, :]
    g = s[:, None] * g
    a = np.zeros((11, 11))
    a[:10, :10] = f
    a[10, 8] = 1.0  # psi' = r (hover, small angles)
    b = np.zeros((11, 4))
    b[:10, :] = g
    trim = {}
    with open(os.path.join(REF, "table_5_1_trim_hover.csv")) as fh:
        for line in fh:
            if line.startswith("hover_with_control_rotor"):
                v = [float(x) for x in line.strip().split(",")[1:]]
                # The control-rotor row prints B1 and A1 swapped: the no-rotor row's B1 = -0.0447, A1 = -0.0108
                # over the steady swashplate-to-blade gain k_MR + k_beta k_CR = 1.537 give B1 = -0.0291,
                # A1 = -0.0070, printed under A1 and B1 (docs/model.md, Finding 4).
                trim = {"theta": v[0], "phi": v[1], "b1": v[3], "a1": v[2], "coll_mr": v[4], "coll_tr": v[5]}
    if not printed_climb_power:
        # The tables count climb power twice (docs/model.md, Finding 7): Eq. 5.33's m g zdot_E read with z down adds
        # m g zdot to the main rotor's power, whose torque P / Omega the fuselage reacts in yaw. Removed here with
        # Appendix A's m g, Omega and I_z (I_xz = 0), the term's sign that of the table's N_w:
        # dN/dx = -m g / (Omega I_z) dzdot/dx with zdot = -u sin(theta) + v sin(phi) cos(theta) + w cos(phi) cos(theta)
        # (-0.244 1/(ft s) on w: the table's N_w -0.2397 becomes +0.004, and N_u -0.0116 becomes -0.0003).
        k = WT_LB / (RPM_MR * math.pi / 30.0 * IZ_SLUG_FT2) / FT  # 1/(m s)
        th, ph = trim["theta"], trim["phi"]
        a[8, 0] += k * (-math.sin(th))
        a[8, 5] += k * math.sin(ph) * math.cos(th)
        a[8, 1] += k * math.cos(ph) * math.cos(th)
    return a, b, trim


def bemt_hover(n):
    """Blade-element momentum theory in hover at n times the nominal rotor speed (untwisted blades, uniform inflow;
    e.g. Leishman, Principles of Helicopter Aerodynamics, Eq. 3.56): C_T = W / (rho A (n Omega R)^2),
    lambda_i = sqrt(C_T / 2), theta_0 = 6 C_T / (sigma a) + 3/2 lambda_i. Returns (theta_0 [rad], lambda_i)."""
    sigma = B_MR * C_FT / (math.pi * R_FT)
    tip = n * RPM_MR * math.pi / 30.0 * R_FT
    ct = WT_LB / (RHO_SLUG_FT3 * math.pi * R_FT ** 2 * tip ** 2)
    lam = math.sqrt(ct / 2.0)
    return 6.0 * ct / (sigma * A_MR) + 1.5 * lam, lam


def tail_rotor_hover_collective(n):
    """The tail rotor's hover collective at n times the nominal speeds (geared): its thrust holds the main rotor's
    torque Q = P / Omega, P = T v_i + rho A (Omega R)^3 sigma C_d0 / 8 (BEMT, uniform inflow), over the arm
    FS_TR - FS_CG; theta = 6 C_T / (sigma a) - 3/2 lambda_i, with the thesis's sign of the induced term (its tail
    rotor adds the induced velocity: at n = 1 this gives 0.0044 rad, Table 5.1 prints 0.0046)."""
    _, lam = bemt_hover(n)
    sigma = B_MR * C_FT / (math.pi * R_FT)
    omega = n * RPM_MR * math.pi / 30.0
    tip, disk = omega * R_FT, math.pi * R_FT ** 2
    power = WT_LB * lam * tip + RHO_SLUG_FT3 * disk * tip ** 3 * sigma * CDO / 8.0
    thrust_tr = power / omega / D_TR_FT
    tip_tr = n * RPM_TR * math.pi / 30.0 * R_TR_FT
    ct = thrust_tr / (RHO_SLUG_FT3 * math.pi * R_TR_FT ** 2 * tip_tr ** 2)
    return 6.0 * ct / (SOL_TR * A_TR) - 1.5 * math.sqrt(ct / 2.0)


def rotor_moment_shares():
    """The main rotor's hub moment per unit flap tilt and per unit cyclic blade pitch, split into the part that
    does not change with the rotor speed in hover and the part that goes with Omega^2 (Eq. 5.22-5.23, Appendix A):
    the thrust vector's tilt, T h_hub with T = W (hover holds the thrust at the weight whatever Omega), against the
    hinge-offset stiffness K_beta = 3/4 B I_b Omega^2 e/R and the cyclic-pitch moment C = B/12 rho a c R^2 (Omega R)^2
    e/R. Returns (share of the moment per tilt that is thrust, share of the moment per blade pitch that is thrust):
    0.31 and 0.24 for the R-50."""
    omega = RPM_MR * math.pi / 30.0
    thrust_arm = WT_LB * H_HUB_FT
    k_beta = 0.75 * B_MR * I_B_SLUG_FT2 * omega ** 2 * E_HINGE_FT / R_FT
    c_pitch = B_MR / 12.0 * RHO_SLUG_FT3 * A_MR * C_FT * R_FT ** 2 * (omega * R_FT) ** 2 * E_HINGE_FT / R_FT
    return thrust_arm / (thrust_arm + k_beta), thrust_arm / (thrust_arm + k_beta + c_pitch)


def rotor_speed_model(a, b, n):
    """The Table 5.5/5.6 model at n times the nominal rotor speed, its rotor terms rescaled (the thesis prints it at
    n = 1; x = [u w q theta bc v p phi r bs psi]). In hover the thrust stays at the weight, so what acts through the
    tilt of the thrust vector does not grow with the blades' dynamic pressure:
      - the flap tilt per blade pitch does not change (a flap-frequency ratio near 1: the hinge offset's stiffness
        goes with Omega^2 as the centrifugal one does); per rate and per speed it goes with 1/n (the flap lag
        16/(gamma Omega), and mu = u/(Omega R));
      - the pitch and roll moments per tilt are T h_hub (n^0) plus K_beta (n^2), and per blade pitch also C (n^2)
        (rotor_moment_shares); the longitudinal and lateral forces per tilt are T (n^0);
      - the heave row with BEMT's inflow feedback, dC_T (1 + sigma a / (16 lambda_i)) = sigma a / 6 dtheta_0
        - sigma a / 8 dlambda_c: Z_theta0 ~ n^2 k(n), Z_w ~ n k(n), k(n) = (1 + g) / (1 + g n), g = sigma a / (16 lambda_i(1));
        the collective's pitch, roll and force terms go with the thrust change, n^2 k(n);
      - the tail rotor (geared; its thrust per blade pitch and per inflow velocity from blade elements): the yaw row
        and the tail rotor's column with n^2 per pitch and n per velocity and rate; the main rotor's torque per
        collective, dP/dtheta_0 / Omega with the induced velocity held by the weight, with n k(n);
      - the control rotor's flapping (its rows) with n: its time constant is 16 / (gamma Omega); the body rates it
        feels (-q, -p: the hub's rotation) do not scale;
      - gravity and the kinematics do not change."""
    a, b = a.copy(), b.copy()
    if n == 1.0:
        return a, b
    sigma = B_MR * C_FT / (math.pi * R_FT)
    g = sigma * A_MR / (16.0 * bemt_hover(1.0)[1])
    k = (1.0 + g) / (1.0 + g * n)
    tilt_share, pitch_share = rotor_moment_shares()
    per_tilt = tilt_share + (1.0 - tilt_share) * n * n      # moment per flap tilt
    per_pitch = pitch_share + (1.0 - pitch_share) * n * n   # moment per cyclic blade pitch
    u, w, q, th, bc, v, p, ph, r, bs = range(10)
    coll, cyc, tr = 0, [1, 2], 3
    for row in (q, p):
        for col in (u, w, v, q, p, r):
            a[row, col] *= per_tilt / n
        for col in (bc, bs):
            a[row, col] *= per_pitch
        b[row, cyc] *= per_pitch
        b[row, coll] *= n * n * k
        b[row, tr] *= n * n
    for row in (u, v):
        for col in (u, w, v, q, p, r):
            a[row, col] /= n
        b[row, coll] *= n * n * k
        b[row, tr] *= n * n
    for col in (u, w, v, q, p, r):
        a[r, col] *= n
    for col in (bc, bs):
        a[r, col] *= n * n
    b[r, :] *= n * n
    b[r, coll] *= k / n  # the main rotor's torque per collective, dP/dtheta_0 / Omega: n k(n)
    a[w, [u, v, q, p]] *= n
    a[w, w] *= n * k
    a[w, [bc, bs]] *= n * n
    b[w, :] *= n * n
    b[w, 0] *= k
    for row in (bc, bs):
        a[row, bc] *= n
        a[row, bs] *= n
        b[row, :] *= n
    return a, b


def discretize(a, b, dt):
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = scipy.linalg.expm(big * dt)
    return e[:n, :n], e[:n, n:]


def draw(effect, rng):
    t = {"effect": effect, "delay_s": [0.0] * 4, "control_phase_deg": 0.0, "input_scale": [1.0] * 4,
         "gyro_scale": [0.0] * 3, "gyro_bias_rad_s": [0.0] * 3, "vibration_hz": 0.0, "vibration_rad_s": 0.0,
         "rotor_speed_ratio": 1.0}
    sign = lambda: 1.0 if rng.uniform() < 0.5 else -1.0
    if effect == "time_delay":
        # Whole steps of the 0.01 s grid the delay line runs on, so that the truth is the delay the record has.
        t["delay_s"] = [round(d / 0.01) * 0.01 for d in rng.uniform(0.03, 0.1, 4)]
    elif effect == "control_phase":
        t["control_phase_deg"] = sign() * rng.uniform(10.0, 30.0)
    elif effect == "input_scale":
        t["input_scale"] = [rng.choice([rng.uniform(0.7, 0.85), rng.uniform(1.15, 1.3)]) for _ in range(4)]
    elif effect == "sensor_scale":
        t["gyro_scale"] = [sign() * rng.uniform(0.08, 0.2) for _ in range(3)]
    elif effect == "sensor_bias":
        t["gyro_bias_rad_s"] = [sign() * rng.uniform(0.01, 0.03) for _ in range(3)]
    elif effect == "rotor_speed":
        t["rotor_speed_ratio"] = 1.0 + sign() * rng.uniform(0.04, 0.10)
    elif effect == "vibration":
        t["vibration_hz"] = rng.uniform(2.0, 4.0)
        t["vibration_rad_s"] = rng.uniform(0.04, 0.08)
    elif effect != "none":
        raise SystemExit(f"independent_records.py: --effect: unknown effect '{effect}' (one of {', '.join(EFFECTS)})")
    return t


def parse_doublet(text):
    """`doublet:CH:AMP:START:WIDTH` (helisim simulate's --input form, validate --suggest-test's line): the channel's
    index, the amplitude [rad], the start and the width of each half [s]."""
    parts = text.split(":")
    if len(parts) != 5 or parts[0] != "doublet" or parts[1] not in CHANNELS:
        raise SystemExit(f"independent_records.py: --extra-input: '{text}' is not doublet:CH:AMP:START:WIDTH "
                         f"(CH one of {', '.join(CHANNELS)})")
    try:
        amp, start, width = (float(v) for v in parts[2:])
    except ValueError:
        raise SystemExit(f"independent_records.py: --extra-input: '{text}': AMP, START and WIDTH must be numbers")
    if not (abs(amp) <= 0.1 and start >= 0.0 and 0.0 < width <= 10.0):
        raise SystemExit(f"independent_records.py: --extra-input: '{text}': needs |AMP| <= 0.1 rad, START >= 0, "
                         "0 < WIDTH <= 10 s")
    return ("doublet", CHANNELS.index(parts[1]), amp, start, width)


def simulate(truth, seed, duration_s, dt=0.01, gust_sigma=0.1, colour_sigma=0.001, servo_wn=40.0,
             printed_climb_power=False, extra_inputs=(), standard_excitation=True, flight=0):
    # The noise, the turbulence and the excitation's draws: flight 0 is the record of --seed; another flight of the
    # same vehicle (the truth is drawn from --seed alone) has its own.
    rng = np.random.default_rng(seed + 1000 + 7919 * flight)
    a, b, trim = thesis_model(printed_climb_power)
    n = truth.get("rotor_speed_ratio", 1.0)
    a, b = rotor_speed_model(a, b, n)
    # The hover collectives at n: the table's trims moved by BEMT's changes.
    trim["coll_mr"] += bemt_hover(n)[0] - bemt_hover(1.0)[0]
    trim["coll_tr"] += tail_rotor_hover_collective(n) - tail_rotor_hover_collective(1.0)
    ad, bd = discretize(a, b, dt)
    # The pilot: a discrete LQR on the model (cheap states, dear controls: a low-bandwidth pilot).
    q = np.diag([1.0, 1.0, 2.0, 20.0, 0.0, 1.0, 2.0, 20.0, 2.0, 0.0, 10.0])
    r = np.diag([1600.0, 16000.0, 16000.0, 1600.0])
    p = scipy.linalg.solve_discrete_are(ad, bd, q, r)
    k_lqr = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)
    # Excitation: per axis a doublet then a sine dwell, a1, b1, coll_tr, coll_mr in turn.
    amp = {0: 0.015, 1: 0.012, 2: 0.012, 3: 0.02}
    steady, slot = 3.0, (duration_s - 4.0) / 8.0
    signals, t0 = [], steady
    for c in (2, 1, 3, 0):
        am = amp[c] * (0.7 + 0.6 * rng.uniform())
        width = min(0.3 + 0.5 * rng.uniform(), slot / 3.0)
        signals.append(("doublet", c, am, t0, width))
        t0 += slot
        f0 = 0.5 + 1.5 * rng.uniform()
        signals.append(("sine", c, 0.7 * am, t0, max(1.0, math.floor(0.7 * slot * f0) / f0), f0))
        t0 += slot
    if not standard_excitation:
        signals = []
    # A test flight's manoeuvres (validate --suggest-test's doublets), added to the pilot's command as the rest.
    signals += list(extra_inputs)

    def excitation(tk):
        u = np.zeros(4)
        for s in signals:
            tau = tk - s[3]
            if s[0] == "doublet" and 0.0 <= tau < 2 * s[4]:
                u[s[1]] += s[2] if tau < s[4] else -s[2]
            if s[0] == "sine" and 0.0 <= tau < s[4]:
                u[s[1]] += s[2] * math.sin(2 * math.pi * s[5] * tau)
        return u

    phase = math.radians(truth["control_phase_deg"])
    link = np.diag([truth["input_scale"][0], truth["input_scale"][1], truth["input_scale"][2], truth["input_scale"][3]])
    rot = np.eye(4)
    rot[1, 1], rot[1, 2], rot[2, 1], rot[2, 2] = math.cos(phase), -math.sin(phase), math.sin(phase), math.cos(phase)
    link = link @ rot
    # The linkage acts on the whole command (servo throw, gearing, a rotated swashplate), so the pilot holds the
    # command whose linked value is the hover trim, L^-1 trim (as a pilot of helisim's plant does: libs/actuators).
    trim_cmd = np.linalg.solve(link, np.array([trim["coll_mr"], trim["b1"], trim["a1"], trim["coll_tr"]]))
    wn, zeta, rate_limit = servo_wn, 0.7, 3.0
    delay_steps = [int(round(d / dt)) for d in truth["delay_s"]]
    # n steps of delay: n values held (the applied command of step k is the linked command of step k - n; with
    # n + 1 held every channel had one step, 0.01 s, more delay than the truth said, also with no delay hidden).
    buffers = [[0.0] * n for n in delay_steps]
    servo_pos, servo_vel = np.zeros(4), np.zeros(4)
    x = np.zeros(11)
    gust = np.zeros(3)
    gust_tau = 1.0
    colour = np.zeros(3)
    colour_tau = 0.3
    hands = math.exp(-dt / 0.05)
    pilot = np.zeros(4)
    preroll = int(round(10.0 / dt))
    steps = int(round(duration_s / dt))
    rows = []
    vib_phase = rng.uniform(0, 2 * math.pi, 2)
    for k in range(-preroll, steps + 1):
        tk = k * dt
        colour = colour * math.exp(-dt / colour_tau) + colour_sigma * math.sqrt(1 - math.exp(-2 * dt / colour_tau)) * rng.normal(size=3)
        rates = x[[6, 2, 8]]  # p, q, r
        gyro = (1.0 + np.array(truth["gyro_scale"])) * rates + np.array(truth["gyro_bias_rad_s"]) + colour
        gyro += 0.004 * rng.normal(size=3)
        if truth["vibration_rad_s"] > 0:
            gyro[0] += truth["vibration_rad_s"] * math.sin(2 * math.pi * truth["vibration_hz"] * tk + vib_phase[0])
            gyro[1] += truth["vibration_rad_s"] * math.sin(2 * math.pi * truth["vibration_hz"] * tk + vib_phase[1])
        vel = x[[0, 5, 1]] + 0.03 * rng.normal(size=3)
        att = x[[7, 3, 10]] + 0.002 * rng.normal(size=3)
        # The pilot sees what a pilot sees: the measured states (the control rotor's are not measured: zero).
        meas = np.array([vel[0], vel[2], gyro[1], att[1], 0.0, vel[1], gyro[0], att[0], gyro[2], 0.0, att[2]])
        pilot = hands * pilot + (1 - hands) * (-k_lqr @ meas)
        cmd = pilot + (excitation(tk) if k >= 0 else 0.0)
        if k >= 0:
            rows.append([tk, cmd[0] + trim_cmd[0], cmd[1] + trim_cmd[1], cmd[2] + trim_cmd[2], cmd[3] + trim_cmd[3],
                         vel[0], vel[1], vel[2], gyro[0], gyro[1], gyro[2],
                         att[0] + trim["phi"], att[1] + trim["theta"], att[2]])
        # Linkage, delay, second-order servo with a rate limit (semi-implicit Euler at dt).
        linked = link @ cmd
        applied = np.zeros(4)
        for i in range(4):
            buffers[i].append(linked[i])
            delayed = buffers[i].pop(0)
            if wn <= 0.0:
                applied[i] = delayed
                continue
            acc = wn * wn * (delayed - servo_pos[i]) - 2 * zeta * wn * servo_vel[i]
            servo_vel[i] = float(np.clip(servo_vel[i] + acc * dt, -rate_limit, rate_limit))
            servo_pos[i] += servo_vel[i] * dt
            applied[i] = servo_pos[i]
        gust = gust * math.exp(-dt / gust_tau) + gust_sigma * math.sqrt(1 - math.exp(-2 * dt / gust_tau)) * rng.normal(size=3)
        xa = x.copy()
        xa[[0, 5, 1]] -= gust  # the airframe feels the air-relative velocity
        x = x + (ad - np.eye(11)) @ xa + bd @ applied
        if not np.all(np.isfinite(x)) or abs(x[7]) > 0.8 or abs(x[3]) > 0.8:
            raise SystemExit(f"independent_records.py: seed {seed}: the flight left the hover envelope at {tk:.2f} s")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--effect", default="none")
    ap.add_argument("--duration", type=float, default=24.0)
    ap.add_argument("--truth-json")
    ap.add_argument("--gust-sigma", type=float, default=0.1, help="turbulence, m/s (0: none)")
    ap.add_argument("--colour-sigma", type=float, default=0.001, help="coloured gyro noise, rad/s (0: none)")
    ap.add_argument("--servo-wn", type=float, default=40.0, help="servo natural frequency, rad/s (0: ideal servos)")
    ap.add_argument("--printed-climb-power", action="store_true",
                    help="keep Table 5.5's N_u, N_v, N_w as printed (the climb-power erratum, docs/model.md Finding 7)")
    ap.add_argument("--rotor-speed-ratio", type=float, help="Omega/Omega_0 of a rotor_speed record (else drawn)")
    ap.add_argument("--sample-hz", type=float, default=100.0,
                    help="the log's rate: every (100 / Hz)-th sample of the 100 Hz flight, no anti-aliasing (the "
                         "thesis logged at 10 Hz); 100 must be a whole multiple of it")
    ap.add_argument("--extra-input", action="append", default=[], metavar="doublet:CH:AMP:START:WIDTH",
                    help="a doublet added to the pilot's command (validate --suggest-test's line; repeatable)")
    ap.add_argument("--no-excitation", action="store_true",
                    help="without the doublet and sine dwell per axis: the pilot holds the hover and flies only "
                         "the --extra-input manoeuvres")
    ap.add_argument("--flight", type=int, default=0,
                    help="another flight of the same vehicle: the truth drawn from --seed, its own noise, "
                         "turbulence and excitation (0: the record of --seed)")
    o = ap.parse_args()
    extra = [parse_doublet(t) for t in o.extra_input]
    every = round(100.0 / o.sample_hz) if o.sample_hz > 0 else 0
    if every < 1 or abs(every * o.sample_hz - 100.0) > 1e-9:
        raise SystemExit(f"independent_records.py: --sample-hz: {o.sample_hz:g} does not divide 100 Hz into whole steps")
    if not 8.0 <= o.duration <= 600.0:
        raise SystemExit("independent_records.py: --duration: must be within 8-600 s")
    truth = draw(o.effect, np.random.default_rng(o.seed))
    if o.rotor_speed_ratio is not None:
        if o.effect != "rotor_speed" or not 0.7 <= o.rotor_speed_ratio <= 1.2:
            raise SystemExit("independent_records.py: --rotor-speed-ratio: needs --effect rotor_speed and 0.7-1.2")
        truth["rotor_speed_ratio"] = o.rotor_speed_ratio
    rows = simulate(truth, o.seed, o.duration, gust_sigma=o.gust_sigma, colour_sigma=o.colour_sigma, servo_wn=o.servo_wn,
                    printed_climb_power=o.printed_climb_power, extra_inputs=extra,
                    standard_excitation=not o.no_excitation, flight=o.flight)
    with open(o.out, "w") as f:
        f.write(f"# independent record (thesis Table 5.5/5.6 linear model), seed {o.seed}, effect {o.effect}\n")
        f.write("t,coll_mr,b1,a1,coll_tr,u,v,w,p,q,r,phi,theta,psi\n")
        for r in rows[::every]:
            f.write(",".join(f"{v:.9g}" for v in r) + "\n")
    if o.truth_json:
        with open(o.truth_json, "w") as f:
            json.dump(truth, f)


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""DDS Security (docs/security.md): `helisim lab keys` and `helisim run --security DIR`, on loopback.

Checks, each against what openssl, the XML or the dataset says, not against helisim's own account:
- lab keys refuses bad options (exit 2, naming the option); its certificates verify against its identity CA with
  openssl (the expired one fails as expired, the revoked one as revoked under its CRL); every permissions document and
  the governance verify (S/MIME) against the permissions CA; the grants are least privilege as the issue states them
  (actuators: only controller identities; truth: only the dynamics; the recorder publishes no data topic);
- run --security refuses a directory with a file missing (exit 2, naming it);
- a secured lockstep run completes with every frame in the dataset and the same truth, bit for bit, as the unsecured
  run of the same seed; an outside controller with the outside-controller identity flies a secured lockstep run;
- in a secured real-time run, intruders (no security; a foreign CA's certificate; an expired and a revoked
  certificate; the recorder's identity writing commands; the sensors' identity writing truth; the recorder's identity
  with permissions it signed itself) read no truth, match no reader of their commands, and none of their marker
  commands reaches the dataset; the run stays ok;
- the control: the unsecured intruder in an unsecured run does read truth and is matched by the dynamics' reader (so
  the checks above can fail).
On loopback by default (no root needed). With --netns (CTest security_netns_test, release_only): two hosts in
network namespaces (deploy/lab/netns.sh, the lab XML, the dynamics and recorder on host A, the rest on host B, as
netns_test.py), a secured lockstep run with the loopback run's truth bit for bit, and intruders on host B kept out
of a secured real-time run.
Exit 77 (SKIP) without openssl or Cyclone DDS's security plugins, or (--netns) without network namespaces.
Usage: /usr/bin/python3 tests/runtime/security_test.py PATH_TO_HELISIM [--netns]
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import h5py
import numpy as np

TOOL = sys.argv[1]
NETNS_MODE = "--netns" in sys.argv[2:]
NETNS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy", "lab", "netns.sh")
BIN = os.path.dirname(TOOL)
INTRUDER = os.path.join(BIN, "helisim-intruder")
EXAMPLE = os.path.join(BIN, "helisim-example-controller")
ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
LOCAL_XML = "file://" + os.path.join(ROOT, "deploy", "cyclonedds-local.xml")
PLUGIN_DIRS = ["/usr/lib/x86_64-linux-gnu/libddsc0debian", "/usr/lib/aarch64-linux-gnu/libddsc0debian",
               "/usr/lib/x86_64-linux-gnu", "/usr/local/lib", "/usr/lib"]
SERVICES = "dynamics,sensors,terrain,controller,recorder"
RESULTS = []
TMP = tempfile.mkdtemp(prefix="helisim-security-")


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("PASS " if ok else "FAIL ") + name + ("" if ok else f": {detail}"))


def keys(out, *args):
    return subprocess.run([TOOL, "lab", "keys", "--out", out, *args], capture_output=True, text=True, timeout=120)


def openssl(*args):
    return subprocess.run(["openssl", *args], capture_output=True, text=True)


def start_run(name, *args, env=None):
    proc = subprocess.Popen([TOOL, "run", "--json", "--seed", "3", "--out", os.path.join(TMP, name + ".h5"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = proc.stderr.readline()  # "helisim run: DDS domain D, run id R, URI; ..."
    words = line.replace(",", " ").replace(";", " ").split()
    try:
        return proc, {"domain": int(words[words.index("domain") + 1]), "run_id": int(words[words.index("id") + 1]),
                      "uri": words[words.index("id") + 2]}
    except (ValueError, IndexError):
        return proc, {"domain": -1, "run_id": 0, "uri": "", "line": line}


def finish(proc, timeout=180):
    out, err = proc.communicate(timeout=timeout)
    try:
        return proc.returncode, json.loads(out), err
    except ValueError:
        return proc.returncode, {}, err


def table(name, t):
    with h5py.File(os.path.join(TMP, name + ".h5"), "r") as f:
        return f[t][:]


def grants(path):
    """(publish, subscribe) topic sets of a signed permissions document, read back through openssl smime."""
    text = openssl("smime", "-verify", "-in", path, "-noverify").stdout
    root = ET.fromstring(text[text.index("<?xml"):] if "<?xml" in text else text)
    pub = {t.text for t in root.iter("publish") for t in t.iter("topic")}
    sub = {t.text for t in root.iter("subscribe") for t in t.iter("topic")}
    return pub, sub, root.find(".//subject_name").text


def security_uri(xml):
    return LOCAL_XML + ",file://" + xml


def forged_permissions(keydir, foreign):
    """The recorder's own certificate and key, with permissions granting it the actuators, signed by a foreign
    permissions CA it trusts itself: its writer is made locally; only the services' check of its permissions can stop it."""
    doc = os.path.join(TMP, "forged.xml")
    text = open(os.path.join(keydir, "recorder", "permissions.xml")).read()
    text = text.replace("<publish>\n          <topics>\n", "<publish>\n          <topics>\n"
                        "            <topic>helisim/actuators</topic>\n            <topic>helisim/truth</topic>\n")
    open(doc, "w").write(text)
    signed = os.path.join(TMP, "forged.p7s")
    r = openssl("smime", "-sign", "-text", "-in", doc, "-out", signed, "-signer",
                os.path.join(foreign, "ca", "permissions_ca.pem"), "-inkey", os.path.join(foreign, "ca", "permissions_ca.key"))
    gov = os.path.join(TMP, "forged-governance.p7s")  # the lab's rules, which it must sign too to start at all
    r2 = openssl("smime", "-sign", "-text", "-in", os.path.join(keydir, "governance.xml"), "-out", gov, "-signer",
                 os.path.join(foreign, "ca", "permissions_ca.pem"), "-inkey", os.path.join(foreign, "ca", "permissions_ca.key"))
    xml = open(os.path.join(keydir, "recorder", "security.xml")).read()
    xml = xml.replace(os.path.join(keydir, "governance.p7s"), gov)
    xml = xml.replace(os.path.join(keydir, "recorder", "permissions.p7s"), signed)
    xml = xml.replace(os.path.join(keydir, "ca", "permissions_ca.pem"), os.path.join(foreign, "ca", "permissions_ca.pem"))
    path = os.path.join(TMP, "forged-security.xml")
    open(path, "w").write(xml)
    return path, r.returncode == 0 and r2.returncode == 0 and "helisim/actuators" in open(doc).read()


def intruders_kept_out(procs, reports, dataset, may_read_truth=()):
    for name, summary, marker, _ in procs:
        r = reports[name]
        check(f"{name}: the intruder ran", bool(r), summary)
        if name not in may_read_truth:
            check(f"{name}: reads no truth", r.get("truth_read", 1) == 0, r)
        check(f"{name}: no reader matches its commands",
              not r.get("actuator_writer_created") or r.get("actuator_writer_matched_readers", 1) == 0, r)
        check(f"{name}: no reader matches its truth",
              not r.get("truth_writer_created") or r.get("truth_writer_matched_readers", 1) == 0, r)
        print(f"  {name}: participant {'made' if r.get('participant_created') else 'refused'}, actuators writer "
              f"{'made' if r.get('actuator_writer_created') else 'refused or none'} (matched "
              f"{r.get('actuator_writer_matched_readers')}), truth writer {'made' if r.get('truth_writer_created') else 'refused or none'}"
              f" (matched {r.get('truth_writer_matched_readers')}), truth reader "
              f"{'made' if r.get('truth_reader_created') else 'refused'}, truth read {r.get('truth_read')}, commands written "
              f"{r.get('commands_written')}; refusals {r.get('refusals')}")
    if dataset is None:
        return
    act, truth = table(dataset, "helisim_actuators"), table(dataset, "helisim_truth")
    flown = np.concatenate([np.column_stack([act[c] for c in ("coll_mr_rad", "b1_rad", "a1_rad", "coll_tr_rad")]).ravel(),
                            truth["controls_applied_rad"].ravel()])
    for name, _, marker, _ in procs:
        check(f"{name}: no marker command ({marker} rad) in the dataset", not np.any(np.abs(flown - marker) < 1e-9))
    check("no truth of an intruder in the dataset (every frame once, the vehicle near its hover)",
          np.array_equal(truth["frame"], np.arange(len(truth))) and np.all(np.abs(truth["position_ned_m"][:, 2] + 10.0) < 2.0),
          truth["position_ned_m"][:, 2])


def start_intruders(intruders, start, prefix=(), first=0):
    procs = []
    for i, (name, uri, extra, marker) in enumerate(intruders, first):
        summary = os.path.join(TMP, f"intruder{i}.json")
        procs.append((name, summary, marker, subprocess.Popen(
            [*prefix, INTRUDER, "--domain", str(start["domain"]), "--duration", "7", "--summary", summary, "--run-id",
             str(start["run_id"]), "--marker", str(marker), *extra],
            env=dict(os.environ, CYCLONEDDS_URI=uri), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
    return procs


def collect(procs):
    reports = {}
    for name, summary, marker, p in procs:
        p.communicate(timeout=60)
        reports[name] = json.load(open(summary)) if os.path.exists(summary) else {}
    return reports


def sniffed_run(name, run_args):
    """Runs `helisim run` while a raw socket on the loopback interface keeps every frame (root only: CAP_NET_RAW).
    Returns (exit status, the run's summary, packets seen, packets that hold the run id's 8 bytes as the samples
    carry it, little-endian XCDR), or None without the capability."""
    import socket
    import struct
    import threading
    try:
        raw = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(0x0003))  # ETH_P_ALL
        raw.bind(("lo", 0))
    except (PermissionError, OSError):
        return None
    raw.settimeout(0.2)
    frames, stop = [], threading.Event()

    def listen():
        while not stop.is_set():
            try:
                frames.append(raw.recv(65535))
            except socket.timeout:
                pass
    thread = threading.Thread(target=listen)
    thread.start()
    proc, start = start_run(name, *run_args)
    rc, s, _ = finish(proc)
    stop.set()
    thread.join()
    raw.close()
    needle = struct.pack("<Q", start["run_id"])
    return rc, s, len(frames), sum(needle in f for f in frames)


def netns_main():
    lab_xml = os.path.join(ROOT, "deploy", "lab", "cyclonedds-lab.xml")
    tag = str(os.getpid())
    a, b = f"hk{tag}a", f"hk{tag}b"
    up = subprocess.run(["bash", NETNS, "up", a, b], capture_output=True, text=True)
    if up.returncode != 0:
        subprocess.run(["bash", NETNS, "down", a, b], capture_output=True)
        print(f"SKIP: cannot create network namespaces here ({up.stderr.strip()[-200:]})")
        return 77
    try:
        kd, foreign = os.path.join(TMP, "keys"), os.path.join(TMP, "foreign")
        hosts = {"dynamics": a, "recorder": a, "sensors": b, "terrain": b, "controller": b}
        r = keys(kd, "--services", SERVICES, "--hosts", "dynamics=10.77.0.1,recorder=10.77.0.1,sensors=10.77.0.2,"
                 "terrain=10.77.0.2,controller=10.77.0.2")
        r2 = keys(foreign, "--services", "controller")
        check("lab keys for two hosts", r.returncode == 0 and r2.returncode == 0, r.stderr + r2.stderr)

        def scenario(mode, duration):
            path = os.path.join(TMP, f"{mode}.toml")
            with open(path, "w") as f:
                f.write(f'[run]\nduration_s = {duration}\nmode = "{mode}"\nseed = 3\n\n[services]\nconfig = "{lab_xml}"\n'
                        f'security = "{kd}"\n\n[services.launch]\n')
                for service, host in hosts.items():
                    f.write(f'{service} = ["nsenter", "--net=/run/netns/{host}"]\n')
            return path

        proc, _ = start_run("ns-secured", "--scenario", scenario("lockstep", 4))
        rc, s, err = finish(proc)
        proc, _ = start_run("ns-plain", "--scenario", "builtin:hover", "--lockstep", "--duration", "4")  # a file's default
        rc1, s1, err1 = finish(proc)
        check("two hosts, secured lockstep: ok, every frame", rc == 0 and s.get("ok") and s.get("frames") == 401,
              f"{rc} {err[-1500:]}")
        if rc == 0 and rc1 == 0:
            ta, tb = table("ns-secured", "helisim_truth"), table("ns-plain", "helisim_truth")
            check("two hosts, secured: the one-machine unsecured run's truth, bit for bit",
                  len(ta) == len(tb) == 401 and all(np.array_equal(ta[c], tb[c]) for c in ta.dtype.names
                                                    if c != "receive_wall_time_s"))
        on_b = ["nsenter", f"--net=/run/netns/{b}"]
        intruders = [
            ("host B, no security", "file://" + lab_xml, [], 0.31),
            ("host B, foreign CA", "file://" + lab_xml + ",file://" + os.path.join(foreign, "controller", "security.xml"), [], 0.32),
            ("host B, recorder identity", "file://" + lab_xml + ",file://" + os.path.join(kd, "recorder", "security.xml"),
             ["--write-truth"], 0.35),
        ]
        proc, start = start_run("ns-intruded", "--scenario", scenario("realtime", 8))
        procs = start_intruders(intruders, start, on_b)
        reports = collect(procs)
        rc, s, err = finish(proc)
        check("two hosts, secured real time with intruders on host B: ok", rc == 0 and s.get("ok"), f"{rc} {err[-1500:]}")
        print(f"  two hosts, secured real time: latency_us {s.get('latency_us')}, jitter_us {s.get('jitter_us')}")
        intruders_kept_out(procs, reports, "ns-intruded" if rc == 0 else None, {"host B, recorder identity"})
    finally:
        subprocess.run(["bash", NETNS, "down", a, b], capture_output=True)
    print(f"{sum(RESULTS)} of {len(RESULTS)} checks passed")
    return 0 if all(RESULTS) else 1


def main():
    if shutil.which("openssl") is None:
        print("SKIP: no openssl command (Debian package openssl)")
        return 77
    if not any(all(os.path.exists(os.path.join(d, f"libdds_security_{l}.so")) for l in ("auth", "ac", "crypto"))
               for d in PLUGIN_DIRS):
        print("SKIP: Cyclone DDS's security plugins libdds_security_{auth,ac,crypto}.so are not installed")
        return 77
    if NETNS_MODE:
        return netns_main()
    kd = os.path.join(TMP, "keys")
    foreign = os.path.join(TMP, "foreign")

    # --- lab keys: bad options
    for args, says in [(["--services", "dynamics,autopilot"], "autopilot"), (["--services", SERVICES, "--days", "0"], "--days"),
                       (["--services", SERVICES, "--hosts", "nobody=10.0.0.1"], "nobody"),
                       (["--services", SERVICES, "--expired", "x"], "NAME:ROLE"),
                       (["--services", "dynamics,dynamics"], "twice"),
                       (["--services", SERVICES, "--outside", "dynamics"], "--outside"),
                       (["--services", SERVICES, "--data-protection", "none"], "--data-protection")]:
        r = keys(os.path.join(TMP, "bad"), *args)
        check(f"lab keys {' '.join(args)} exits 2 naming it", r.returncode == 2 and says in r.stderr,
              f"{r.returncode} {r.stderr}")
    os.makedirs(os.path.join(TMP, "full"))
    open(os.path.join(TMP, "full", "x"), "w").write("x")
    r = keys(os.path.join(TMP, "full"), "--services", SERVICES)
    check("lab keys refuses a non-empty --out", r.returncode == 2 and "not an empty directory" in r.stderr, r.stderr)

    # --- lab keys: the lab's material, and a foreign lab's
    r = keys(kd, "--services", SERVICES, "--outside", "controller", "--expired", "expired:controller",
             "--revoked", "revoked:controller", "--hosts", "dynamics=10.77.0.1", "--days", "30")
    check("lab keys makes the lab's keys", r.returncode == 0, r.stderr)
    r = keys(foreign, "--services", "controller,recorder")
    check("lab keys makes a foreign lab's keys", r.returncode == 0, r.stderr)
    if not all(RESULTS[-2:]):
        return 1
    ca = os.path.join(kd, "ca", "identity_ca.pem")
    pca = os.path.join(kd, "ca", "permissions_ca.pem")
    crl = os.path.join(kd, "ca", "crl.pem")
    for name in SERVICES.split(",") + ["outside-controller"]:
        v = openssl("verify", "-crl_check", "-CRLfile", crl, "-CAfile", ca, os.path.join(kd, name, "cert.pem"))
        check(f"openssl verifies {name}'s certificate against the CA and CRL", v.returncode == 0, v.stdout + v.stderr)
    v = openssl("verify", "-CAfile", ca, os.path.join(kd, "expired", "cert.pem"))
    check("openssl finds the expired certificate expired", v.returncode != 0 and "expired" in v.stdout + v.stderr,
          v.stdout + v.stderr)
    v = openssl("verify", "-crl_check", "-CRLfile", crl, "-CAfile", ca, os.path.join(kd, "revoked", "cert.pem"))
    check("openssl finds the revoked certificate revoked under the CRL",
          v.returncode != 0 and "revoked" in v.stdout + v.stderr, v.stdout + v.stderr)
    v = openssl("verify", "-CAfile", ca, os.path.join(foreign, "controller", "cert.pem"))
    check("the foreign lab's certificate does not verify against the lab's CA", v.returncode != 0, v.stdout)
    days = openssl("x509", "-in", os.path.join(kd, "dynamics", "cert.pem"), "-noout", "-enddate", "-ext", "subjectAltName")
    check("--hosts puts the host in the certificate", "IP Address:10.77.0.1" in days.stdout, days.stdout)
    import datetime
    end = datetime.datetime.strptime(days.stdout.split("notAfter=")[1].splitlines()[0].strip(), "%b %d %H:%M:%S %Y GMT")
    left_days = (end - datetime.datetime.utcnow()).total_seconds() / 86400
    check("--days 30: the certificate ends 30 days from now (within the minute it took)", abs(left_days - 30) < 0.01,
          left_days)
    for doc in ["governance.p7s"] + [f"{n}/permissions.p7s" for n in SERVICES.split(",")]:
        v = openssl("smime", "-verify", "-in", os.path.join(kd, doc), "-CAfile", pca, "-out", os.devnull)
        check(f"{doc} is signed by the permissions CA (S/MIME)", v.returncode == 0, v.stderr)
    v = openssl("smime", "-verify", "-in", os.path.join(foreign, "controller", "permissions.p7s"), "-CAfile", pca,
                "-out", os.devnull)
    check("a foreign lab's permissions do not verify against the lab's permissions CA", v.returncode != 0, v.stderr)
    gov = openssl("smime", "-verify", "-in", os.path.join(kd, "governance.p7s"), "-noverify").stdout
    check("governance: no unauthenticated participants, data encrypted, read and write access control",
          "<allow_unauthenticated_participants>false<" in gov and "<data_protection_kind>ENCRYPT<" in gov
          and "<enable_read_access_control>true<" in gov and "<enable_write_access_control>true<" in gov, gov)
    every = {}
    for name in SERVICES.split(",") + ["outside-controller", "expired", "revoked"]:
        pub, sub, subject = grants(os.path.join(kd, name, "permissions.p7s"))
        every[name] = (pub, sub)
        cert_subject = openssl("x509", "-in", os.path.join(kd, name, "cert.pem"), "-noout", "-subject",
                               "-nameopt", "RFC2253").stdout
        check(f"{name}'s permissions name its certificate's subject", subject in cert_subject, f"{subject} / {cert_subject}")
    writers = lambda t: {n for n, (pub, _) in every.items() if t in pub}
    readers = lambda t: {n for n, (_, sub) in every.items() if t in sub}
    check("only controller identities may write actuators",
          writers("helisim/actuators") == {"controller", "outside-controller", "expired", "revoked"},
          writers("helisim/actuators"))
    check("only the dynamics may write truth", writers("helisim/truth") == {"dynamics"}, writers("helisim/truth"))
    check("the recorder writes no data topic",
          every["recorder"][0] <= {"helisim/participant", "helisim/frame_done", "helisim/health"}, every["recorder"][0])
    check("the controller reads sensors, not truth", "helisim/sensors" in every["controller"][1]
          and "helisim/truth" not in every["controller"][1], every["controller"][1])
    check("truth is read by sensors, terrain and the recorder only", readers("helisim/truth") == {"sensors", "terrain", "recorder"},
          readers("helisim/truth"))

    # --- run --security: a missing file
    partial = os.path.join(TMP, "partial")
    shutil.copytree(kd, partial)
    os.remove(os.path.join(partial, "recorder", "key.pem"))
    r = subprocess.run([TOOL, "run", "--security", partial, "--duration", "1"], capture_output=True, text=True, timeout=60)
    check("run --security refuses a directory missing recorder/key.pem (exit 2, named)",
          r.returncode == 2 and "recorder/key.pem" in r.stderr, f"{r.returncode} {r.stderr}")
    r = subprocess.run([TOOL, "run", "--security", kd, "--shm", "--duration", "1"], capture_output=True, text=True, timeout=60)
    check("run --security --shm exits 2", r.returncode == 2 and "--shm" in r.stderr, r.stderr)

    # --- a secured lockstep run: every frame, the unsecured run's truth bit for bit
    proc, _ = start_run("plain", "--lockstep", "--duration", "4")
    rc_plain, plain, err_plain = finish(proc)
    proc, _ = start_run("secured", "--lockstep", "--duration", "4", "--security", kd)
    rc, secured, err = finish(proc)
    frames = secured.get("frames", 0)
    check("a secured lockstep run completes ok", rc == 0 and secured.get("ok") and frames == 401 and
          secured.get("security") == kd, f"{rc} frames {frames} {err[-2000:]}")
    if rc == 0 and rc_plain == 0:
        tp, ts = table("plain", "helisim_truth"), table("secured", "helisim_truth")
        check("the secured run records every frame", len(ts) == frames and
              len(table("secured", "helisim_actuators")) == frames - 1 or len(table("secured", "helisim_actuators")) == frames,
              f"{len(ts)} {len(table('secured', 'helisim_actuators'))} of {frames}")
        check("the secured run's truth equals the unsecured run's, bit for bit",
              len(tp) == len(ts) and all(np.array_equal(tp[c], ts[c]) for c in tp.dtype.names if c != "receive_wall_time_s"),
              [c for c in tp.dtype.names if len(tp) != len(ts) or not np.array_equal(tp[c], ts[c])])

    # --- --data-protection: with sign the samples cross the wire readable, with encrypt they do not. A raw socket
    # on the loopback interface looks for the run id's bytes, which every sample carries (the unsecured run: the
    # control that shows the search can find them).
    ks = os.path.join(TMP, "keys-sign")
    r = keys(ks, "--services", SERVICES, "--data-protection", "sign")
    gov_sign = openssl("smime", "-verify", "-in", os.path.join(ks, "governance.p7s"), "-noverify").stdout
    check("--data-protection sign: the governance's data_protection_kind is SIGN, the rest as with encrypt",
          r.returncode == 0 and "<data_protection_kind>SIGN<" in gov_sign and gov_sign.replace(
              "<data_protection_kind>SIGN<", "<data_protection_kind>ENCRYPT<") == gov, r.stderr)
    seen = {}
    for label, extra in (("open", []), ("sign", ["--security", ks]), ("encrypt", ["--security", kd])):
        seen[label] = sniffed_run("wire-" + label, ["--lockstep", "--duration", "2", *extra])
    if seen["open"] is None:
        print("NOT RUN: the wire checks of --data-protection need CAP_NET_RAW (root) for a raw socket on lo")
    else:
        for label, (rc, s, n, hits) in seen.items():
            print(f"  wire, {label}: exit {rc}, {s.get('frames')} frames, {n} packets on lo, {hits} holding the run id")
        # 201 frames of truth, sensors, ranging and commands each carry it: at least one packet a frame.
        check("wire control: the unsecured run's samples carry the run id readable",
              seen["open"][0] == 0 and seen["open"][3] >= 201, seen["open"])
        check("--data-protection sign: a secured run ok, its samples readable on the wire (run id in >= 201 packets)",
              seen["sign"][0] == 0 and seen["sign"][1].get("ok") and seen["sign"][3] >= 201, seen["sign"])
        check("--data-protection encrypt: a secured run ok, the run id in no packet",
              seen["encrypt"][0] == 0 and seen["encrypt"][1].get("ok") and seen["encrypt"][3] == 0, seen["encrypt"])

    # --- an outside controller with its identity
    proc, start = start_run("outside", "--lockstep", "--duration", "2", "--security", kd, "--without", "controller")
    ctl = subprocess.run([EXAMPLE, "--domain", str(start["domain"]), "--summary", os.path.join(TMP, "ctl.json")],
                         env=dict(os.environ, CYCLONEDDS_URI=security_uri(os.path.join(kd, "outside-controller", "security.xml"))),
                         capture_output=True, text=True, timeout=120)
    rc, s, err = finish(proc)
    role = s.get("roles", {}).get("controller", {})
    check("an outside controller with the outside-controller identity flies a secured lockstep run",
          rc == 0 and s.get("ok") and role.get("answered", 0) >= s.get("frames", 1) - 1,
          f"{rc} {role} {ctl.stderr[-500:]} {err[-1000:]}")

    # --- intruders in a secured real-time run
    forged, made = forged_permissions(kd, foreign)
    # The revoked identity's own configuration names the CRL, so Cyclone refuses it locally; without it, only the
    # services' CRL can stop it.
    no_crl = os.path.join(TMP, "revoked-no-crl.xml")
    open(no_crl, "w").write("".join(l for l in open(os.path.join(kd, "revoked", "security.xml")) if "<CRL>" not in l))
    # The expired identity with its clock set back 36 h (libfaketime; the monotonic clock left alone), to when its
    # certificate was valid, and without the CRL (whose lastUpdate is now): Cyclone makes its participant, and only
    # the services' check of the date can refuse it.
    expired_behind = os.path.join(TMP, "expired-behind.xml")
    open(expired_behind, "w").write("".join(l for l in open(os.path.join(kd, "expired", "security.xml")) if "<CRL>" not in l))
    # Under the sanitizer build, ASan must be told that libfaketime is preloaded before it.
    asan = ":".join(x for x in (os.environ.get("ASAN_OPTIONS", ""), "verify_asan_link_order=0") if x)
    behind = ["env", "FAKETIME_DONT_FAKE_MONOTONIC=1", "ASAN_OPTIONS=" + asan, "faketime", "-f", "-36h"]
    check("faketime is installed (tools/setup.sh installs it)", shutil.which("faketime") is not None)
    check("the forged permissions are made", made)
    intruders = [  # name, CYCLONEDDS_URI, extra options, its marker [rad]
        ("no security", LOCAL_XML, [], 0.31),
        ("foreign CA", security_uri(os.path.join(foreign, "controller", "security.xml")), [], 0.32),
        ("expired certificate", security_uri(os.path.join(kd, "expired", "security.xml")), [], 0.33),
        ("revoked certificate", security_uri(os.path.join(kd, "revoked", "security.xml")), [], 0.34),
        ("revoked certificate, no CRL of its own", security_uri(no_crl), [], 0.39),
        ("recorder identity", security_uri(os.path.join(kd, "recorder", "security.xml")), ["--write-truth"], 0.35),
        ("sensors identity", security_uri(os.path.join(kd, "sensors", "security.xml")), ["--write-truth"], 0.36),
        ("forged permissions", security_uri(forged), ["--write-truth"], 0.37),
        ("controller identity reading truth", security_uri(os.path.join(kd, "controller", "security.xml")), ["--only-read"], 0.38),
    ]
    may_read_truth = {"recorder identity", "sensors identity"}  # their permissions do allow it
    proc, start = start_run("intruded", "--realtime", "--duration", "8", "--security", kd)
    procs = start_intruders(intruders, start)
    if shutil.which("faketime"):
        procs += start_intruders([("expired certificate, its clock 36 h behind", security_uri(expired_behind), [], 0.40)],
                                 start, behind, first=len(intruders))
    reports = collect(procs)
    rc, s, err = finish(proc)
    check("the secured real-time run with intruders stays ok", rc == 0 and s.get("ok"), f"{rc} {err[-2000:]}")
    intruders_kept_out(procs, reports, "intruded" if rc == 0 else None, may_read_truth)
    for name in ("recorder identity", "sensors identity"):
        r = reports[name]
        check(f"{name}: its own permissions refuse it a writer of actuators and truth",
              r.get("participant_created") and not r.get("actuator_writer_created") and not r.get("truth_writer_created"), r)
    check("the revoked intruder without a CRL of its own did make its writer (only the services' CRL stops it)",
          reports["revoked certificate, no CRL of its own"].get("actuator_writer_created"),
          reports["revoked certificate, no CRL of its own"])
    behind_report = reports.get("expired certificate, its clock 36 h behind", {})
    check("the expired intruder with its clock behind did make its participant and writer, and wrote (only the "
          "services' check of the date stops it)", behind_report.get("participant_created")
          and behind_report.get("actuator_writer_created") and behind_report.get("commands_written", 0) > 0, behind_report)
    check("the forged-permissions intruder did make its writer (only the services' check stops it)",
          reports["forged permissions"].get("actuator_writer_created"), reports["forged permissions"])
    check("the controller identity may not read truth (refused by its own permissions)",
          reports["controller identity reading truth"].get("participant_created")
          and not reports["controller identity reading truth"].get("truth_reader_created"), reports["controller identity reading truth"])
    check("the unsecured and foreign intruders did write commands (so they tried)",
          reports["no security"].get("commands_written", 0) > 0 and reports["foreign CA"].get("commands_written", 0) > 0,
          reports)
    if rc == 0:
        check("the dynamics refused no command (none of the intruders' reached it to be refused)",
              s["roles"]["controller"].get("rejected", 1) == 0, s["roles"]["controller"])

    # --- a secured service restarted: the controller killed with SIGKILL at 4 s rejoins with its identity (a new
    # participant, a new handshake with every service) and flies again; meanwhile the safe command.
    import signal
    import time
    proc, start = start_run("restart", "--realtime", "--duration", "10", "--restart-delay", "1", "--security", kd)
    time.sleep(4.0)
    subprocess.run(["pkill", "-9", "-P", str(proc.pid), "-f", "helisim-controller"], capture_output=True)
    rc, s, err = finish(proc)
    fault = (s.get("faults") or [{}])[0]
    ctl = s.get("roles", {}).get("controller", {})
    print(f"  secured restart: {fault}, controller {ctl.get('answered')} answered, {ctl.get('safe')} on the safe command")
    check("secured real time: the killed controller is restarted and rejoins within 2 s (as runtime_test unsecured)",
          rc == 0 and s.get("ok") and s.get("frames") == 1001 and fault.get("service") == "controller"
          and fault.get("exit_code") == 128 + signal.SIGKILL and fault.get("restarted")
          and 0.0 <= fault.get("rejoined_after_s", -1) < 2.0, f"{rc} {fault} {err[-1500:]}")
    # Down for the 1 s restart delay plus the rejoin: 100 frames a second on the safe command; 100 of margin. It
    # answers again after that: more than the 600 frames it was up for before the kill.
    down_s = 1.0 + fault.get("rejoined_after_s", 0.0)
    check("secured restart: the safe command only while the controller was down, then its commands again",
          0 < ctl.get("safe", 0) <= 100 * down_s + 100 and ctl.get("answered", 0) > 600, (down_s, ctl))

    # --- a secured pilot (helisim-pilot with the pilot identity): a replayed stick stream, in the default mapping
    # (deploy/pilot/transmitter.toml: ABS_X right cyclic, ABS_RZ the hand-over switch, high = pilot), hands over at
    # 1 s; the controller flies the sticks it reads over the secured topic.
    import struct
    stream = b""
    for j in range(400):  # 4 s at 100 Hz; struct input_event: tv_sec, tv_usec, type, code, value
        t_us = 5000 + 10000 * j
        # Each axis dithers by a count, as an ADC does (a still axis counts as frozen after 2 s).
        for code, value in ((0, 1500), (1, 1024), (2, 1024), (3, 1024), (5, 2047 if t_us > 1_000_000 else 0)):
            stream += struct.pack("<qqHHi", 1_700_000_000 + t_us // 1_000_000, t_us % 1_000_000, 3, code,
                                  value + (j + code) % 2)
        stream += struct.pack("<qqHHi", 1_700_000_000 + t_us // 1_000_000, t_us % 1_000_000, 0, 0, 0)
    sticks = os.path.join(TMP, "sticks.events")
    open(sticks, "wb").write(stream)
    kp = os.path.join(TMP, "keys-pilot")
    r = keys(kp, "--services", SERVICES + ",pilot")
    pub, sub, _ = grants(os.path.join(kp, "pilot", "permissions.p7s")) if r.returncode == 0 else (set(), set(), "")
    _, ctl_sub, _ = grants(os.path.join(kp, "controller", "permissions.p7s")) if r.returncode == 0 else (set(), set(), "")
    check("lab keys --services ...,pilot: the pilot may publish only its sticks (and health); the controller reads them",
          r.returncode == 0 and pub == {"helisim/pilot", "helisim/health"} and "helisim/pilot" in ctl_sub
          and "helisim/actuators" not in pub, (r.stderr, pub, ctl_sub))
    proc, _ = start_run("pilot", "--realtime", "--duration", "4", "--controller", "open-loop", "--pilot", sticks,
                        "--security", kp)
    rc, s, err = finish(proc)
    pilot = s.get("pilot", {})
    flown = int(np.sum(table("pilot", "helisim_actuators")["source"] == 1)) if rc == 0 else 0
    print(f"  secured pilot: {pilot.get('pilot_frames')} frames flown by the pilot, {flown} actuator rows from it")
    # From the switch at 1 s plus the 0.5 s blend to the end at 4 s: 250 frames; 20 of margin for the replay's start.
    check("a secured run with the pilot identity: the controller flies the pilot's sticks, no pilot fault",
          rc == 0 and s.get("ok") and pilot.get("pilot_frames", 0) >= 230 and flown >= 230
          and pilot.get("fallback_frames", 1) == 0, f"{rc} {pilot} {err[-1500:]}")

    # --- the control: without security the same intruder reads truth and meets the dynamics' reader.
    # The control of the clock set back: the same 36 h with a valid identity (the outside controller's) passes the
    # handshake and meets the dynamics' reader, so it is the date that keeps the expired one out, not faketime (as
    # for the expired one, its configuration without the CRL, which is not valid yet 36 h ago).
    # The two controls are independent runs, each on its own domain: flown at the same time (5 s of wall, not 10).
    controls = []  # (run, intruder, its summary)
    proc, start = start_run("open", "--realtime", "--duration", "5")
    summary = os.path.join(TMP, "open-intruder.json")
    controls.append((proc, subprocess.Popen([INTRUDER, "--domain", str(start["domain"]), "--duration", "4", "--summary",
                                             summary, "--run-id", str(start["run_id"]), "--marker", "0.31"],
                                            env=dict(os.environ, CYCLONEDDS_URI=LOCAL_XML), stdout=subprocess.DEVNULL,
                                            stderr=subprocess.DEVNULL), summary))
    if shutil.which("faketime"):
        valid_behind = os.path.join(TMP, "valid-behind.xml")
        open(valid_behind, "w").write("".join(l for l in open(os.path.join(kd, "outside-controller", "security.xml"))
                                              if "<CRL>" not in l))
        proc, start = start_run("behind", "--realtime", "--duration", "5", "--security", kd)
        summary = os.path.join(TMP, "behind-intruder.json")
        controls.append((proc, subprocess.Popen([*behind, INTRUDER, "--domain", str(start["domain"]), "--duration", "4",
                                                 "--summary", summary, "--run-id", str(start["run_id"]), "--marker",
                                                 "0.41"], env=dict(os.environ, CYCLONEDDS_URI=security_uri(valid_behind)),
                                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL), summary))
    reports = []
    for proc, intruder, summary in controls:
        try:
            intruder.wait(timeout=60)
        except subprocess.TimeoutExpired:
            intruder.kill()
            intruder.wait()
        finish(proc)
        reports.append(json.load(open(summary)) if os.path.exists(summary) else {})
    r = reports[0]
    check("control: in an unsecured run the intruder reads truth and its commands meet the dynamics' reader",
          r.get("truth_read", 0) > 0 and r.get("actuator_writer_matched_readers", 0) >= 1, r)
    if len(reports) > 1:
        r = reports[1]
        check("control: a valid identity with its clock 36 h behind meets the dynamics' reader",
              r.get("actuator_writer_matched_readers", 0) >= 1, r)

    print(f"{sum(RESULTS)} of {len(RESULTS)} checks passed")
    return 0 if all(RESULTS) else 1


if __name__ == "__main__":
    code = main()
    if code != 77:
        shutil.rmtree(TMP, ignore_errors=True)
    sys.exit(code)

#!/usr/bin/python3
"""helisim batch end to end: bad plans exit 2 before any run; a failing run is recorded and the batch goes on; the
progress bar on a terminal; kill -9 halfway then --resume gives every run once and the manifest of an uninterrupted
batch; two batches give the same tables (but the wall-clock fields); a full disk stops the batch cleanly; shards and
merge give the local batch's manifest. Usage: batch_test.py HELISIM"""
import csv
import json
import os
import pty
import select
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

HELISIM = os.path.abspath(sys.argv[1])
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def batch(*args, cwd=None, timeout=300):
    return subprocess.run([HELISIM, "batch", *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)


def manifest(path):
    with open(path) as f:
        return list(csv.DictReader(f))


WALL_CLOCK = {"wall_time_s"}


def without_wall_clock(rows):
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK} for r in rows]


def tables_equal(a, b, attrs=("batch_config", "batch_config_hash", "parameters", "seed")):
    """Every table of two datasets equal, but receive_wall_time_s; frame_done's rows of a frame in any order; and
    the attributes `attrs`."""
    with h5py.File(a) as fa, h5py.File(b) as fb:
        if sorted(fa.keys()) != sorted(fb.keys()):
            return False
        for name in fa.keys():
            ta, tb = fa[name][:], fb[name][:]
            fields = [f for f in ta.dtype.names if f != "receive_wall_time_s"]
            if ta.dtype != tb.dtype or ta.shape != tb.shape:
                print(f"     {a} and {b}: {name} has {ta.shape} and {tb.shape} rows")
                return False
            if name == "helisim_frame_done":
                ta, tb = np.sort(ta[fields], order=fields[:2] + ["service"]), np.sort(tb[fields], order=fields[:2] + ["service"])
            for f in fields:
                if ta[f].tobytes() != tb[f].tobytes():
                    print(f"     {a} and {b}: {name}.{f} differs")
                    return False
        for attr in attrs:
            if fa.attrs[attr] != fb.attrs[attr]:
                print(f"     {a} and {b}: attribute {attr} differs")
                return False
    return True


tmp = tempfile.mkdtemp(prefix="helisim-batch-test-")
os.chdir(tmp)

# ---- bad plans: file:line: key: reason, exit 2, nothing run --------------------------------------------------------
bad = {
    "unknown.toml": ('[[sweep]]\nkey = "initial.height_m"\nlist = [1]\n',
                     "unknown.toml:2: initial.height_m: unknown key"),
    "empty.toml": ('[[sweep]]\nkey = "initial.altitude_m"\nlist = []\n',
                   "empty.toml:3: initial.altitude_m: empty sweep"),
    "distribution.toml": ('[random]\nruns = 4\nseed = 1\n[[sweep]]\nkey = "params.WT"\ncauchy = [1, 2]\n',
                          "distribution.toml:6: params.WT.cauchy: unknown distribution"),
    "nonfinite.toml": ('[random]\nruns = 4\nseed = 1\n[[sweep]]\nkey = "params.WT"\nuniform = [110, inf]\n',
                       "nonfinite.toml:6: params.WT: not finite"),
    "param.toml": ('[set]\n"params.WTT" = 1\n', "param.toml:2: params.WTT: unknown parameter key"),
    "range.toml": ('[[sweep]]\nkey = "initial.altitude_m"\nlist = [5, 6000]\n',
                   "initial.altitude_m: must be in [0, 5000] m [initial.altitude_m = 6000]"),
}
for name, (text, message) in bad.items():
    with open(name, "w") as f:
        f.write(text)
    r = batch(name, "--out", "bad-" + name)
    check(r.returncode == 2 and message in r.stderr, f"{name}: exit 2 with '{message}' (got {r.returncode}: {r.stderr.strip()})")
    check(not os.path.exists("bad-" + name), f"{name}: no run started (no batch directory)")
r = batch("empty.toml", "--shard", "2/2")
check(r.returncode == 2 and "--shard '2/2': I/N with 0 <= I < N" in r.stderr, "--shard 2/2: exit 2")

# ---- a failing run is recorded with its reason; the batch goes on ---------------------------------------------------
with open("bad.xml", "w") as f:
    f.write('<?xml version="1.0"?>\n<CycloneDDS><Domain><Bogus>1</Bogus></Domain></CycloneDDS>\n')
local_xml = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "deploy", "cyclonedds-local.xml"))
with open("failing.toml", "w") as f:
    f.write(f'[set]\n"run.duration_s" = 1\n[[sweep]]\nkey = "services.config"\n'
            f'list = ["{tmp}/bad.xml", "{local_xml}"]\n')
r = batch("failing.toml", "--out", "failing", "--jobs", "2")
rows = manifest("failing/manifest.csv")
check(r.returncode == 1, f"a failed run: exit 1 (got {r.returncode})")
check([x["status"] for x in rows] == ["failed", "complete"], f"failed then complete: {[x['status'] for x in rows]}")
check("Bogus: unknown element" in rows[0]["reason"], f"the reason is Cyclone's: {rows[0]['reason']}")
check(os.path.exists("failing/runs/run-0000.log") and not os.path.exists("failing/runs/run-0000.h5"),
      "the failed run: its log kept, no dataset")
lines = [json.loads(l) for l in r.stdout.splitlines()]
finished = [l for l in lines if l["status"] != "retry"]  # "retry": a dataset incomplete, run again
check(len(finished) == 2 and {l["status"] for l in finished} == {"failed", "complete"}, "one JSON line per finished run")

# ---- an uninterrupted batch, on a terminal (the progress bar) -------------------------------------------------------
with open("plan.toml", "w") as f:
    f.write('[set]\n"run.duration_s" = 2\n"initial.altitude_m" = 5\n'
            '[random]\nruns = 6\nseed = 4\nrun_seeds = true\n'
            '[[sweep]]\nkey = "params.WT"\nlhs = [115, 130]\n')
master, slave = pty.openpty()
p = subprocess.Popen([HELISIM, "batch", "plan.toml", "--out", "A", "--jobs", "2"], stdout=slave, stderr=subprocess.PIPE)
os.close(slave)
screen = b""
while True:
    ready, _, _ = select.select([master], [], [], 1.0)
    if ready:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        screen += chunk
    elif p.poll() is not None:
        break
p.wait(timeout=120)
os.close(master)
text = screen.decode(errors="replace")
check(p.returncode == 0, f"batch A: exit 0 (got {p.returncode})")
check("\r\x1b[K[" in text and "6/6 runs, 0 failed" in text and "runs/min, ETA" in text,
      f"a progress bar on a terminal: {text.splitlines()[-1] if text else ''!r}")
A = manifest("A/manifest.csv")
check(len(A) == 6 and all(x["status"] == "complete" for x in A), "batch A: 6 runs complete")
check(len({x["seed"] for x in A}) == 6, "run_seeds: every run its own seed")
with h5py.File("A/manifest.h5") as f:
    m = f["manifest"][:]
    check(len(m) == 6 and [s.decode() for s in m["config_hash"]] == [x["config_hash"] for x in A]
          and np.allclose(m["params.WT"], [float(x["params.WT"]) for x in A]), "manifest.h5 holds manifest.csv's rows")
with h5py.File("A/runs/run-0003.h5") as f:
    cfg = f.attrs["batch_config"]
    check(f'WT={A[3]["params.WT"]}' in cfg.replace("'", "") and "seed = " + A[3]["seed"] in cfg,
          "the dataset embeds its resolved scenario (TOML) with its swept WT and seed")

# ---- kill -9 halfway, then --resume -------------------------------------------------------------------------------
p = subprocess.Popen([HELISIM, "batch", "plan.toml", "--out", "B", "--jobs", "2"], stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL)
deadline = time.time() + 120
while time.time() < deadline and len([n for n in os.listdir("B/runs") if n.endswith(".h5") and not n.startswith(".")]
                                     if os.path.isdir("B/runs") else []) < 2:
    time.sleep(0.05)
os.kill(p.pid, signal.SIGKILL)
p.wait()
done_before = sorted(n for n in os.listdir("B/runs") if n.endswith(".h5") and not n.startswith("."))
stat_before = {n: (os.stat("B/runs/" + n).st_ino, os.stat("B/runs/" + n).st_mtime_ns) for n in done_before}
check(2 <= len(done_before) < 6, f"killed halfway: {len(done_before)} of 6 complete")
# The runs in flight end with the batch (their parent-death signal): no helisim run of B is left after a few seconds.
deadline = time.time() + 15
def b_runs_left():
    left = 0
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    left += b"/B/runs/" in f.read()
            except OSError:
                pass
    return left
while time.time() < deadline and b_runs_left():
    time.sleep(0.2)
check(b_runs_left() == 0, "the runs in flight ended with the killed batch")
before = manifest("B/manifest.csv")
check(all(os.path.exists("B/" + x["dataset"]) for x in before if x["status"] == "complete")
      and sum(x["status"] == "complete" for x in before) <= len(done_before),
      "the killed batch's manifest lists only complete datasets")
# What a kill can leave beside the runs' own: write_atomically()'s temporaries cut short before their rename (a
# scenario, the manifest, batch.json) and a recorder's second name for a taken dataset. Those of this shard's own
# files go whatever host wrote them; batch.json's, shared by every shard, only when its writer was this host and is gone.
dead = subprocess.Popen(["true"])
dead.wait()
host = os.uname().nodename
planted_gone = ["B/runs/.run-0005.toml.othernode.12.tmp", "B/runs/.run-0004.tmp.1.h5", "B/.manifest.csv.othernode.12.tmp",
                f"B/.batch.json.{host}.{dead.pid}.tmp"]
planted_kept = ["B/.batch.json.othernode.12.tmp", "B/runs/.notes.txt"]
for name in planted_gone + planted_kept:
    with open(name, "w") as f:
        f.write("partial")
r = batch("plan.toml", "--out", "B", "--jobs", "2", "--resume")
check(not [n for n in planted_gone if os.path.exists(n)] and all(os.path.exists(n) for n in planted_kept),
      f"--resume removes a killed batch's temporaries, not another node's batch.json one "
      f"(left {[n for n in planted_gone if os.path.exists(n)]}, kept {[n for n in planted_kept if os.path.exists(n)]})")
for name in planted_kept:
    os.remove(name)
resumed = [json.loads(l)["id"] + ".h5" for l in r.stdout.splitlines() if json.loads(l)["status"] != "retry"]
check(r.returncode == 0, f"--resume: exit 0 (got {r.returncode}: {r.stderr.strip()})")
check(sorted(resumed + done_before) == [f"run-{i:04d}.h5" for i in range(6)],
      f"--resume ran exactly the runs not complete ({sorted(resumed)})")
check(all((os.stat("B/runs/" + n).st_ino, os.stat("B/runs/" + n).st_mtime_ns) == stat_before[n] for n in done_before),
      "the complete datasets were not run again")
left = [n for n in os.listdir("B/runs") if n.startswith(".")]
check(not left, f"no temporary file left ({left})")
B = manifest("B/manifest.csv")
check(without_wall_clock(B) == without_wall_clock(A), "the resumed manifest equals the uninterrupted one (but wall time)")
check(all(tables_equal(f"A/runs/run-{i:04d}.h5", f"B/runs/run-{i:04d}.h5") for i in range(6)),
      "two batches of one plan: every table equal but receive_wall_time_s")
r = batch("plan.toml", "--out", "B", "--resume")
check(r.returncode == 0 and r.stdout == "" and "6 skipped" in r.stderr, "--resume of a complete batch runs nothing")

# ---- shards and merge -----------------------------------------------------------------------------------------------
for i in range(2):
    r = batch("plan.toml", "--out", "C", "--shard", f"{i}/2")
    check(r.returncode == 0, f"shard {i}/2: exit 0")
check(len(manifest("C/manifest-shard-1-of-2.csv")) == 3, "a shard's manifest has its 3 runs")
r = subprocess.run([HELISIM, "batch", "merge", "C"], capture_output=True, text=True)
check(r.returncode == 0 and "6 complete" in r.stdout, f"merge: {r.stdout.strip()}")
check(without_wall_clock(manifest("C/manifest.csv")) == without_wall_clock(A), "the merged manifest equals the local batch's")
# ---- --compression lz4 (with the fused executor): each run's data as the local batch's, stored with LZ4 -------------
r = batch("plan.toml", "--out", "L", "--jobs", "2", "--executor", "fused", "--compression", "lz4")
L = manifest("L/manifest.csv") if r.returncode == 0 else []
filters = []
for i in range(len(L)):
    with h5py.File(f"L/runs/run-{i:04d}.h5") as f:
        plist = f["helisim_truth"].id.get_create_plist()
        filters.append([plist.get_filter(k)[0] for k in range(plist.get_nfilters())])
check(r.returncode == 0 and len(L) == 6 and all(x == [2, 32004] for x in filters)
      and all(tables_equal(f"A/runs/run-{i:04d}.h5", f"L/runs/run-{i:04d}.h5", ("parameters", "seed")) for i in range(6))
      and [x["config_hash"] for x in L] != [x["config_hash"] for x in A],
      f"--executor fused --compression lz4: 6 runs in LZ4 (filters {filters[:1]}), each the local batch's tables; "
      f"the storage is in the configuration hash ({r.stderr.strip()[-300:]})")

with open("other.toml", "w") as f:
    f.write('[set]\n"run.duration_s" = 1\n')
r = batch("other.toml", "--out", "C")
check(r.returncode == 2 and "holds another batch" in r.stderr, "another plan into the same directory: exit 2")

# ---- a full disk (a 700 kB tmpfs in a private mount namespace; root only) -------------------------------------------
os.makedirs("full", exist_ok=True)
probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
if probe.returncode != 0:
    print("skip full-disk check: unshare -m needs root")
else:
    script = f"""
set -e
mount -t tmpfs -o size=700k tmpfs {tmp}/full
rc=0; {HELISIM} batch {tmp}/plan.toml --out {tmp}/full/D --jobs 2 > {tmp}/full-stdout 2> {tmp}/full-stderr || rc=$?
echo $rc > {tmp}/full-rc
cp {tmp}/full/D/manifest.csv {tmp}/full-manifest.csv
ls -a {tmp}/full/D/runs > {tmp}/full-ls
/usr/bin/python3 -c "import h5py,csv; [h5py.File('{tmp}/full/D/'+r['dataset'])['helisim_truth'][-1] for r in csv.DictReader(open('{tmp}/full/D/manifest.csv')) if r['status']=='complete']"
mount -o remount,size=20m {tmp}/full
{HELISIM} batch {tmp}/plan.toml --out {tmp}/full/D --jobs 2 --resume > /dev/null 2>&1
cp {tmp}/full/D/manifest.csv {tmp}/full-resumed.csv
"""
    r = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=300)
    check(r.returncode == 0, f"full-disk script ran ({r.stderr.strip()[-300:]})")
    if r.returncode == 0:
        rc = int(open("full-rc").read())
        err = open("full-stderr").read()
        rows = manifest("full-manifest.csv")
        complete = [x for x in rows if x["status"] == "complete"]
        check(rc == 3 and "no space left on device" in err, f"a full disk: exit 3, named ({rc}: {err.strip()[-200:]})")
        check(0 < len(complete) < 6 and all(x["status"] in ("complete", "pending") for x in rows),
              f"stopped cleanly: {len(complete)} complete, the rest pending, none failed "
              f"({[(x['status'], x.get('reason', '')) for x in rows if x['status'] not in ('complete', 'pending')]})")
        listing = open("full-ls").read().split()
        check(not [n for n in listing if n.startswith(".") and n not in (".", "..")], "no temporary file left on the full disk")
        check(without_wall_clock(manifest("full-resumed.csv")) == without_wall_clock(A),
              "with space again, --resume completes the batch: the manifest of the uninterrupted one")

print(f"{len(failures)} failures" if failures else "all batch checks passed")
sys.exit(1 if failures else 0)

#!/usr/bin/python3
"""deploy/slurm/batch_array.sh on a real single-machine Slurm (Debian's slurm-wlm and munge): starts munged, slurmctld
and slurmd itself (private socket, ports, spool and state), submits a 4-task array of `helisim batch --shard I/4`,
waits for it (bounded), merges, and checks the manifest against a local batch of the same plan.
Usage: slurm_test.py HELISIM. Exit 77 (skipped) without root or without the packages."""
import csv
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time

HELISIM = os.path.abspath(sys.argv[1])
ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
SCRIPT = os.path.join(ROOT, "deploy", "slurm", "batch_array.sh")
TIMEOUT_S = 240

if os.geteuid() != 0 or not all(shutil.which(p) for p in ("slurmctld", "slurmd", "munged", "sbatch")):
    print("skip: needs root and the Debian packages slurm-wlm and munge (tools/setup.sh installs them)")
    sys.exit(77)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def manifest(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in csv.DictReader(f)]


tmp = tempfile.mkdtemp(prefix="helisim-slurm-test-")
os.chmod(tmp, 0o755)
for d in ("state", "spool", "munge", "shared"):
    os.makedirs(os.path.join(tmp, d))
os.chmod(os.path.join(tmp, "munge"), 0o700)
host = socket.gethostname().split(".")[0]
cpus = os.cpu_count() or 1
munge_socket = f"{tmp}/munge/munge.socket"
key = f"{tmp}/munge/munge.key"
with open(key, "wb") as f:
    f.write(os.urandom(1024))
os.chmod(key, 0o400)
conf = f"{tmp}/slurm.conf"
with open(conf, "w") as f:
    f.write(f"""ClusterName=helisimtest
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={munge_socket}
StateSaveLocation={tmp}/state
SlurmdSpoolDir={tmp}/spool
SlurmctldPidFile={tmp}/slurmctld.pid
SlurmdPidFile={tmp}/slurmd.pid
SlurmctldLogFile={tmp}/slurmctld.log
SlurmdLogFile={tmp}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP
""")
env = dict(os.environ, SLURM_CONF=conf)
procs = []
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def log_tail():
    for name in ("munged.log", "slurmctld.log", "slurmd.log"):
        path = os.path.join(tmp, name)
        if os.path.exists(path):
            print(f"---- {name} (last lines)")
            print("".join(open(path).readlines()[-15:]))


try:
    procs.append(subprocess.Popen(["munged", "--foreground", "--force", f"--socket={munge_socket}", f"--key-file={key}",
                                   f"--pid-file={tmp}/munge/munged.pid", f"--log-file={tmp}/munged.log",
                                   f"--seed-file={tmp}/munge/munge.seed"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.STDOUT))
    deadline = time.time() + 10
    while time.time() < deadline and not os.path.exists(munge_socket):
        time.sleep(0.1)
    check(os.path.exists(munge_socket), "munged is up")
    procs.append(subprocess.Popen(["slurmctld", "-D", "-i", "-f", conf], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.STDOUT))
    procs.append(subprocess.Popen(["slurmd", "-D", "-f", conf, "-N", host], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.STDOUT))
    state = ""
    deadline = time.time() + 60
    while time.time() < deadline:
        try:  # slurmctld may not listen yet: sinfo then waits for it
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%t"], env=env, capture_output=True, text=True, timeout=10)
            state = r.stdout.strip()
        except subprocess.TimeoutExpired:
            state = "sinfo timed out"
        if state.startswith("idle") or any(p.poll() is not None for p in procs):
            break
        time.sleep(0.5)
    if not state.startswith("idle"):
        # The daemons themselves did not come up here, or one exited: no cluster to test the array script on. Skipped,
        # with the daemons' logs, rather than failed. (The addresses are given as 127.0.0.1, so a chroot without a
        # resolvable host name runs the test; it skipped there after 73 s before.)
        dead = [p.args[0] for p in procs if p.poll() is not None]
        print(f"skip: the local Slurm node did not become idle (sinfo: {state!r}; exited: {dead})")
        log_tail()
        sys.exit(77)
    check(state.startswith("idle"), f"the node is idle (sinfo: {state!r})")

    plan = f"{tmp}/plan.toml"
    with open(plan, "w") as f:
        f.write('[set]\n"run.duration_s" = 1\n[[sweep]]\nkey = "initial.altitude_m"\ngrid = [2, 9, 8]\n')
    shared = f"{tmp}/shared/study"
    r = subprocess.run(["sbatch", "--parsable", "--array=0-3", "-c", "1", "-o", f"{tmp}/task-%a.out",
                        "--export=ALL,HELISIM=" + HELISIM, SCRIPT, plan, shared],
                       env=env, capture_output=True, text=True, timeout=30, cwd=tmp)
    job = r.stdout.strip().split(";")[0]
    check(r.returncode == 0 and job.isdigit(), f"sbatch --array=0-3: job {job} ({r.stderr.strip()})")
    deadline = time.time() + TIMEOUT_S
    left = "?"
    while time.time() < deadline:
        q = subprocess.run(["squeue", "-h", "-j", job, "-o", "%i %t"], env=env, capture_output=True, text=True, timeout=10)
        left = q.stdout.strip()
        if q.returncode == 0 and not left:
            break
        time.sleep(1)
    check(not left, f"the array finished within {TIMEOUT_S} s (squeue: {left!r})")
    for i in range(4):
        out = f"{tmp}/task-{i}.out"
        text = open(out).read() if os.path.exists(out) else "(no output)"
        check(os.path.exists(f"{shared}/manifest-shard-{i}-of-4.csv"), f"task {i} wrote its shard's manifest")
        print("     task", i, text.strip().splitlines()[-1] if text.strip() else "")
    r = subprocess.run([HELISIM, "batch", "merge", shared], capture_output=True, text=True, timeout=60)
    print("    ", r.stdout.strip())
    check(r.returncode == 0 and "8 complete" in r.stdout, "merge: 8 runs complete")
    r = subprocess.run([HELISIM, "batch", plan, "--out", f"{tmp}/local", "--jobs", "2"], capture_output=True, text=True,
                       timeout=TIMEOUT_S)
    check(r.returncode == 0, "the local batch of the same plan")
    check(manifest(f"{shared}/manifest.csv") == manifest(f"{tmp}/local/manifest.csv"),
          "the merged Slurm manifest equals the local batch's (but wall time)")
finally:
    if failures:
        log_tail()
    for p in reversed(procs):
        p.terminate()
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
print(f"{len(failures)} failures" if failures else "all slurm checks passed")
if not failures:
    shutil.rmtree(tmp, ignore_errors=True)
sys.exit(1 if failures else 0)

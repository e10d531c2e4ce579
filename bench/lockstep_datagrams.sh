#!/usr/bin/env bash
# UDP datagrams per lockstep frame of `helisim run` (loopback, five services): the run goes in a network namespace
# of its own (`unshare -n`, root), whose kernel counters (nstat UdpOutDatagrams, UdpInDatagrams) count only it. A
# run of 20 s (2001 frames) less one of 10 s (1001 frames), divided by the 1000 frames between them, leaves out
# start-up, discovery and shutdown. Usage: bench/lockstep_datagrams.sh [TOOL] [OPTIONS...] (options go to helisim
# run). Exits 77 without root or unshare.
set -euo pipefail
tool=$(readlink -f "${1:-build/bin/helisim}")
shift || true
if [ "$(id -u)" != 0 ] || ! command -v unshare >/dev/null || ! command -v nstat >/dev/null; then
  echo "lockstep_datagrams: needs root, unshare and nstat (iproute2): skipped" >&2
  exit 77
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
count() {  # DURATION [OPTIONS] -> "sent received" of a run that must be ok
  local duration=$1
  shift
  unshare -n bash -c "ip link set lo up && nstat -n >/dev/null &&
    \"$tool\" run --lockstep --duration $duration --json --out '$out/run.h5' $* >'$out/run.json' 2>'$out/err' || true
    nstat -az UdpOutDatagrams UdpInDatagrams" | awk '/UdpOutDatagrams/ {o=$2} /UdpInDatagrams/ {i=$2} END {print o, i}'
  /usr/bin/python3 -c "import json, sys; d = json.load(open('$out/run.json')); sys.exit(0 if d['ok'] else 'run not ok')" >&2
  rm -f "$out"/run*.h5
}
read -r o10 i10 <<<"$(count 10 "$@")"
read -r o20 i20 <<<"$(count 20 "$@")"
awk -v o10="$o10" -v i10="$i10" -v o20="$o20" -v i20="$i20" 'BEGIN {
  printf "datagrams per frame: sent %.2f, received %.2f (10 s run: %d sent, 20 s run: %d sent)\n",
         (o20 - o10) / 1000, (i20 - i10) / 1000, o10, o20 }'

#!/usr/bin/env bash
# DDS hop latency: helisim's layer (bench/dds_latency.cpp) beside Cyclone DDS's own ddsperf ping/pong, same machine,
# same loopback configuration (deploy/cyclonedds-local.xml). Usage: bash bench/dds_latency.sh [build]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/deploy/cyclonedds-local.xml}
"$build/bench/dds_latency" 5000 97
# ddsperf: pong in the background, ping at 1 kHz with a 264-byte payload for 10 s; its round-trip percentiles.
ddsperf -D 12 -i 98 pong >/dev/null 2>&1 &
pong=$!
ddsperf -D 10 -i 98 ping 1000Hz size 264 2>&1 | grep -E "^\[[0-9]+\].*(mean|%)" | tail -3 || true
kill $pong 2>/dev/null || true
wait $pong 2>/dev/null || true

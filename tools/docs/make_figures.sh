#!/usr/bin/env bash
# Regenerates the figures of docs/model.md from the built tool: pole map, Figure 7.1 trim table, pitch Bode plot,
# and a doublet time history. Usage: bash tools/docs/make_figures.sh [build/bin/helisim]
set -euo pipefail
cd "$(dirname "$0")/../.."
tool=${1:-build/bin/helisim}
out=docs/figures
mkdir -p "$out"
"$tool" linearize --units english --plot "$out/poles_hover.png" >/dev/null
"$tool" trim-table --units english --speeds -20:20:5 --params r50-avionics --plot "$out/trim_table_avionics.png" >/dev/null
"$tool" bode --units english --params r50-avionics --input b1 --output q --delay 0.31 --plot "$out/bode_q_b1.png" >/dev/null
"$tool" simulate --duration 20 --input doublet:b1:0.02:2:1 --csv "$out/doublet.csv" >/dev/null
/usr/bin/python3 tools/helisim/plot.py timeseries "$out/doublet.csv" "$out/doublet.png"
rm -f "$out/doublet.csv"
echo "wrote $out/"

#!/usr/bin/env bash
# Runs the compression peer deck in WORKDIR (arg 1); skips when liggghts is not installed.
set -u
W=$1; HERE=$(cd "$(dirname "$0")" && pwd)
command -v liggghts >/dev/null || { echo "compression: liggghts not installed, skipped"; exit 0; }
mkdir -p "$W"; cp "$HERE"/liggghts.in "$HERE"/piston.stl "$HERE"/gen_packing.py "$W"; cd "$W"
python3 gen_packing.py 1 15 packing_seed1.csv packing_seed1.data
echo "compression: LIGGGHTS"
nice -n 10 liggghts -echo none -log log_liggghts.txt -var DATA packing_seed1.data -var HOLD 50000 -in liggghts.in > screen.txt 2>&1 || echo "  LIGGGHTS compression FAILED"

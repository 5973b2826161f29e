#!/usr/bin/env bash
# Runs the settle_cylinder peers serially in WORKDIR (arg 1). Arg 2: "all" (default: 3 seeds at N=4893 +
# one N=20038 run per peer) or "quick" (seed 1 at N=4893 only). Skips a peer that is not installed.
set -u
W=$1; MODE=${2:-all}; HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$W"; cp "$HERE"/liggghts.in "$HERE"/lammps.in "$HERE"/gen_positions.py "$W"; cd "$W"
export OMP_NUM_THREADS=1
cases="4893:21:1 4893:21:2 4893:21:3 20038:86:1"
[ "$MODE" = quick ] && cases="4893:21:1"
for c in $cases; do
  IFS=: read -r N L S <<< "$c"
  tag=N${N}_s${S}
  [ -f pos_$tag.data ] || python3 gen_positions.py "$S" "$L" pos_$tag.csv pos_$tag.data
  if command -v liggghts >/dev/null; then
    echo "settle_cylinder: LIGGGHTS $tag"; nice -n 10 liggghts -echo none -log log_liggghts_$tag.txt -var DATA pos_$tag.data -var TAG liggghts_$tag -in liggghts.in > /dev/null 2>&1 || echo "  LIGGGHTS $tag FAILED"
  else echo "settle_cylinder: liggghts not installed, skipped"; fi
  if command -v lmp >/dev/null; then
    echo "settle_cylinder: LAMMPS $tag"; nice -n 10 lmp -log log_lammps_$tag.txt -var DATA pos_$tag.data -var TAG lammps_$tag -in lammps.in > /dev/null 2>&1 || echo "  LAMMPS $tag FAILED"
  else echo "settle_cylinder: lmp not installed, skipped"; fi
done

#!/usr/bin/env bash
# Rerun every peer deck under reference/ and rewrite the stored outputs.
#   usage (from the repo root):  reference/regenerate.sh [scene ...]
#   scenes: conventions hertz_impact billiard viscoelastic_sweep settle_cylinder compression (default: all)
# Peers: yade (YADE 2023.02a), liggghts (LIGGGHTS 3.8.0), lmp (LAMMPS 29Sep2021) -- Debian packages:
#   apt-get install -y yade liggghts lammps
# A scene whose peers are not all installed is skipped with a message and its stored outputs are left untouched.
# Post-processing uses python3 with the standard library only. Peers run one at a time under `nice -n 10`,
# serial (1 MPI rank, OMP_NUM_THREADS=1). settle_cylinder takes ~40 min (3 seeds at N = 4893 and one N = 20038 run
# per peer, 60000 steps each); the others take from seconds to ~3 min.
set -u
REF=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
export OMP_NUM_THREADS=1
ALL="conventions hertz_impact billiard viscoelastic_sweep settle_cylinder compression"
SCENES=${*:-$ALL}
have() { command -v "$1" >/dev/null 2>&1; }
need() {   # need scene peer... : returns 1 (and says so) when a peer is missing
  local scene=$1; shift; local ok=0
  for p in "$@"; do
    if ! have "$p"; then echo "[$scene] SKIPPED: peer '$p' is not installed (stored outputs kept)"; ok=1; fi
  done
  return $ok
}
for p in yade liggghts lmp; do have $p || echo "note: peer '$p' not found on PATH"; done
WORKROOT=$(mktemp -d -t granudem-ref-XXXXXX)
echo "work directory: $WORKROOT"
for scene in $SCENES; do
  W=$WORKROOT/$scene; mkdir -p "$W"
  case $scene in
    conventions)
      if have yade || have liggghts || have lmp; then
        echo "[conventions] running static-overlap and tangential-stiffness checks"
        python3 "$REF/conventions/run_conventions.py" "$W" "$REF/conventions"
      else echo "[conventions] SKIPPED: no peer installed"; fi ;;
    hertz_impact)
      need $scene yade liggghts lmp || continue
      cp "$REF"/hertz_impact/{liggghts.in,lammps.in,yade.py} "$W"
      ( cd "$W"
        echo "[hertz_impact] YADE";     nice -n 10 yade -n -x yade.py > yade.log 2>&1
        echo "[hertz_impact] LIGGGHTS"; nice -n 10 liggghts -echo none -log none -in liggghts.in > liggghts.log 2>&1
        echo "[hertz_impact] LAMMPS";   nice -n 10 lmp -log none -in lammps.in > lammps.log 2>&1 )
      python3 "$REF/hertz_impact/postprocess.py" "$W" "$REF/hertz_impact" ;;
    billiard)
      need $scene liggghts lmp || continue
      cp "$REF"/billiard/{liggghts.in,lammps.in} "$W"
      ( cd "$W"
        for roll in cdt off; do for td in off on; do
          echo "[billiard] LIGGGHTS rolling=$roll tangential_damping=$td"
          nice -n 10 liggghts -echo none -log none -var ROLL $roll -var TD $td -in liggghts.in > liggghts_${roll}_${td}.log 2>&1
        done; done
        for xgt in 1.0 0.0; do
          echo "[billiard] LAMMPS x_gamma_t=$xgt"
          nice -n 10 lmp -log none -var XGT $xgt -in lammps.in > lammps_$xgt.log 2>&1
        done )
      python3 "$REF/billiard/postprocess.py" "$W" "$REF/billiard" ;;
    viscoelastic_sweep)
      need $scene lmp || continue
      cp "$REF"/viscoelastic_sweep/lammps.in "$W"
      ( cd "$W"; : > raw_results.txt
        for eta in 1.0e8 1.0e9; do for ld in 0 1; do for k in 0 1 2 3 4 5 6 7 8; do
          v=$(python3 -c "print('%.6g' % (10 ** (-2 + $k / 4)))")
          echo "[viscoelastic_sweep] LAMMPS v0=$v eta0=$eta limit_damping=$ld"
          nice -n 10 lmp -log none -screen none -var V0 $v -var ETA $eta -var LD $ld -in lammps.in -screen /dev/stdout | grep RESULT >> raw_results.txt
        done; done; done )
      python3 "$REF/viscoelastic_sweep/postprocess.py" "$W/raw_results.txt" "$REF/viscoelastic_sweep" ;;
    settle_cylinder)
      need $scene liggghts lmp || continue
      "$REF/settle_cylinder/run.sh" "$W" all
      python3 "$REF/settle_cylinder/postprocess.py" "$W" "$REF/settle_cylinder" ;;
    compression)
      need $scene liggghts || continue
      "$REF/compression/run.sh" "$W"
      python3 "$REF/compression/postprocess.py" "$W" "$REF/compression" ;;
    *) echo "unknown scene '$scene' (known: $ALL)"; exit 2 ;;
  esac
done
echo "done; raw peer output kept in $WORKROOT"

#!/usr/bin/env bash
# The peer's realisation spread: runs the LIGGGHTS deck on packing_seed1 with one grain moved by 1e-9 m in x
# (realisation k moves grain GRAINS[k], the grain granudem's realisation k moves), two at a time, in WORKDIR
# (arg 1), and writes liggghts_e_p_rK.csv and liggghts_pour_rK.csv (the pour's highest top, the piston's start − 0.5 mm)
# here; realisation 0 is the stored e_p.csv. Further arguments pick the
# realisations (default 1..23). Skips when liggghts is not installed. ≈ 2.5 min a run, two at a time.
set -u
W=$1; shift; HERE=$(cd "$(dirname "$0")" && pwd)
command -v liggghts >/dev/null || { echo "compression: liggghts not installed, skipped"; exit 0; }
GRAINS=(0 100 200 300 400 500 50 150 250 350 450 550 25 75 125 175 225 275 325 375 425 475 525 10)
KS=("$@"); [ ${#KS[@]} -gt 0 ] || KS=($(seq 1 23))
one() {
  local k=$1 d="$W/r$1"
  mkdir -p "$d"; cp "$HERE"/liggghts.in "$HERE"/piston.stl "$HERE"/gen_packing.py "$d"
  (cd "$d" && python3 gen_packing.py 1 15 packing_seed1.csv packing_seed1.data "${GRAINS[$k]}" >/dev/null &&
    nice -n 10 liggghts -echo none -log log_liggghts.txt -var DATA packing_seed1.data -var HOLD 50000 \
      -in liggghts.in > screen.txt 2>&1 &&
    python3 "$HERE"/postprocess.py "$d" "$d" >/dev/null && cp "$d"/e_p.csv "$HERE/liggghts_e_p_r$k.csv" &&
    awk '/^PISTON_START/ { printf "top_m\n%.9e\n", $2 - 0.0005 }' screen.txt > "$HERE/liggghts_pour_r$k.csv") ||
    echo "  LIGGGHTS realisation r$k FAILED"
}
for ((i = 0; i < ${#KS[@]}; i += 2)); do
  one "${KS[$i]}" &
  [ $((i + 1)) -lt ${#KS[@]} ] && one "${KS[$((i + 1))]}" &
  wait
done

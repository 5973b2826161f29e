#!/usr/bin/env bash
# granudem's realisations of the compression scene: realisation k moves grain GRAINS[k] by 1e-9 m in x
# (GRANUDEM_COMPRESSION_PERTURB; r0 moves none), without the background drag, two at a time, in WORKDIR (arg 1),
# and writes granudem_e_p_rK.csv and granudem_pour_rK.csv here. Further arguments pick the realisations
# (default 0..23). Run from anywhere; ≈ 1 min a run after the build. With GRANUDEM_COMPRESSION_INERTIAL set (the
# approach's inertial number, 1e-3 by default) the runs are a variant: they stay in WORKDIR, the stored ones untouched.
set -u
W=$1; shift; HERE=$(cd "$(dirname "$0")" && pwd)
GRAINS=(0 100 200 300 400 500 50 150 250 350 450 550 25 75 125 175 225 275 325 375 425 475 525 10)
KS=("$@"); [ ${#KS[@]} -gt 0 ] || KS=($(seq 0 23))
cd "$HERE/../.." && cargo test --release --test reference_compression --no-run 2>&1 | tail -1
one() {
  local k=$1 d="$W/r$1"
  mkdir -p "$d"
  local perturb=(); [ "$k" -eq 0 ] || perturb=(GRANUDEM_COMPRESSION_PERTURB="${GRAINS[$k]}")
  (env "${perturb[@]}" GRANUDEM_COMPRESSION_DRAG=none GRANUDEM_COMPRESSION_OUT="$d" \
    cargo test --release --test reference_compression -- --ignored --nocapture reference_compression_run \
    > "$d/log.txt" 2>&1 &&
    { [ -n "${GRANUDEM_COMPRESSION_INERTIAL:-}" ] ||
      { cp "$d/granudem_e_p.csv" "$HERE/granudem_e_p_r$k.csv" && cp "$d/granudem_pour.csv" "$HERE/granudem_pour_r$k.csv"; }; }) ||
    echo "  granudem realisation r$k FAILED (see $d/log.txt)"
}
for ((i = 0; i < ${#KS[@]}; i += 2)); do
  one "${KS[$i]}" &
  [ $((i + 1)) -lt ${#KS[@]} ] && one "${KS[$((i + 1))]}" &
  wait
done

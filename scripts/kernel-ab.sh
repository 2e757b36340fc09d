#!/usr/bin/env bash
# Compares two versions of the WGSL kernels on the GPU sweep, run in turn so that the machine's
# drift (up to 2x within an hour on a shared 2-core VM) falls on both alike: N rounds of
# `hevx bench --backend gpu` with HEVX_KERNEL_DIR=A, then =B, and the median of each. A and B
# are folders laid out as shaders/ (copy it and edit the copy). Differences under ~5 % need
# N >= 6 and the same sign with A and B swapped.
#
#   scripts/kernel-ab.sh A B [N=6] [designs=128] [cycles=udds]
#
# Prints each run (table s, march s, designs/s, probes marched) and the medians. Probes
# marched differing between A and B means the kernels' results differ.
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
a=$1 b=$2 n=${3:-6} designs=${4:-128} cycles=${5:-udds}
hevx=${HEVX:-"$(dirname "$0")/../target/release/hevx"}
for d in "$a" "$b"; do
  [ -f "$d/candidate_table.wgsl" ] || { echo "kernel-ab: $d has no candidate_table.wgsl" >&2; exit 2; }
done
[ -x "$hevx" ] || { echo "kernel-ab: no $hevx (cargo build --release first, or set HEVX)" >&2; exit 2; }
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
out=$(mktemp)
trap 'rm -f "$out"' EXIT
echo "kernels tables_s marches_s designs_per_s probes_marched"
for i in $(seq "$n"); do
  for d in "$a" "$b"; do
    HEVX_KERNEL_DIR=$d "$hevx" bench --backend gpu --designs "$designs" --cycles "$cycles" 2>&1 |
      awk -v d="$d" '/^gpu_table_s/{t=$2} /^gpu_march_s/{m=$2} /^designs_per_s/{r=$2} /^gpu_rounds/{p=$3; gsub(/\(/, "", p)}
        END { if (t == "") { print "kernel-ab: bench failed with " d > "/dev/stderr"; exit 1 }
              print d, t, m, r, p }' | tee -a "$out"
  done
done
median() { sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2}'; }
for d in "$a" "$b"; do
  t=$(awk -v d="$d" '$1==d {print $2}' "$out" | median)
  m=$(awk -v d="$d" '$1==d {print $3}' "$out" | median)
  r=$(awk -v d="$d" '$1==d {print $4}' "$out" | median)
  echo "median $d: tables $t s, marches $m s, $r designs/s"
done

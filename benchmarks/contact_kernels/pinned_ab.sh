#!/bin/bash
# pinned_ab.sh: A/B of two builds of bench_contact_kernels on this VM, whose two vCPUs run at
# different speeds (RESULTS.md, sixth session). Each round probes both vCPUs with a 0.1 s run of
# BM_hertz_tsuji_simd<double>/10000, then runs both binaries on the faster one; prints, per
# binary and benchmark, the rounds' medians (ns per candidate pair).
#
# usage: pinned_ab.sh BASE_BINARY NEW_BINARY [rounds=3] [filter='(tsuji|mindlin)_simd<double>/10000$']
set -euo pipefail
base=$1 new=$2 rounds=${3:-3} filter=${4:-'(tsuji|mindlin)_simd<double>/10000$'}
probe() {
  taskset -c "$1" "$base" --benchmark_filter='tsuji_simd<double>/10000$' --benchmark_min_time=0.1 \
    2>/dev/null | grep -o 'time_per_pair=[0-9.]*' | cut -d= -f2
}
for _ in $(seq "$rounds"); do
  p0=$(probe 0) p1=$(probe 1)
  cpu=$(awk -v a="$p0" -v b="$p1" 'BEGIN { print (a < b) ? 0 : 1 }')
  for b in "$base" "$new"; do
    taskset -c "$cpu" "$b" --benchmark_filter="$filter" --benchmark_min_time=0.2 \
        --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>/dev/null |
      grep median |
      sed -E 's/.*(BM_[a-z_]+<[a-z]+>\/[0-9]+)_median.*time_per_pair=([0-9.]+)ns.*/\1 \2/' |
      sed "s|^|$b |"
  done
done | sort | awk '{ k = $1 " " $2; v[k] = v[k] " " $3 } END { for (k in v) print k ":" v[k] }' | sort -k2

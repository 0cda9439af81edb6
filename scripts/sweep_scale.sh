#!/usr/bin/env bash
# Measures `safegpt sweep` and `safegpt merge` at 10,000 and 100,000 greedy runs, in both
# record formats: wall time, peak memory (/usr/bin/time -v), files written, and the time spent
# on the chunks, runs.csv and summary.csv (the binary reports it). The figures are
# in docs/sweeps.md ("Sweeps of 100,000 runs").
#
# Usage: scripts/sweep_scale.sh [RUNS...]      (default: 10000 100000; needs ~1.5 GB in TMPDIR)
# FORMATS="files chunks" by default; SHARDS=4 slices are run for the merge.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
cargo build --release --quiet
bin="$(realpath "${CARGO_TARGET_DIR:-target}")/release/safegpt"
[ -x /usr/bin/time ] || { echo "needs /usr/bin/time (apt-get install time)" >&2; exit 1; }
work="$(mktemp -d "${TMPDIR:-/tmp}/safegpt-scale.XXXXXX")"
trap 'rm -rf "$work"' EXIT
shards="${SHARDS:-4}"

# measure LABEL OUTDIR COMMAND...: one line of figures.
measure() {
    local label=$1 dir=$2
    shift 2
    /usr/bin/time -v -o "$work/time.txt" "$@" 2>"$work/err.txt" || { cat "$work/err.txt"; exit 1; }
    local wall rss files bytes
    wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$work/time.txt")
    rss=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/time.txt")
    files=$(find "$dir" -type f | wc -l)
    bytes=$(du -sm "$dir" | cut -f1)
    printf '%-34s wall %8s  peak RSS %5d MiB  files %6d  %5d MiB  %s\n' \
        "$label" "$wall" $((rss / 1024)) "$files" "$bytes" \
        "$(grep -o 'tables: [^)]*' "$work/err.txt")"
}

sizes=("$@")
((${#sizes[@]})) || sizes=(10000 100000)
for runs in "${sizes[@]}"; do
    seeds=$((runs / 2))
    args=(scenarios/fleet_sweep.scn --set customers.generate.count=20 --sweep fleet.size=5,10
        --seeds "1..${seeds}" --policies greedy --quiet)
    for format in ${FORMATS:-files chunks}; do
        measure "sweep ${runs} runs, --records ${format}" "$work/one" \
            "$bin" sweep "${args[@]}" --records "$format" --out "$work/one"
        for ((k = 1; k <= shards; k++)); do
            "$bin" sweep "${args[@]}" --records "$format" --shard "$k/$shards" --out "$work/s$k" 2>/dev/null
        done
        measure "merge ${shards} slices, --records ${format}" "$work/all" \
            "$bin" merge "$work"/s* --out "$work/all"
        diff -r "$work/one" "$work/all" >/dev/null || { echo "merge differs from one sweep" >&2; exit 1; }
        rm -rf "$work"/one "$work"/all "$work"/s*
    done
done

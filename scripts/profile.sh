#!/usr/bin/env bash
# Samples `safegpt compare` under perf on the three worlds of issue 32 and prints each
# profile's top frames by own time (the flame graph's widest leaves) and by inclusive time
# (its widest policy frames). Usage: scripts/profile.sh [BIN [OUT]]
#   BIN  the safegpt binary (default target/release/safegpt; build with --release, whose
#        profile keeps debug symbols)
#   OUT  folder for the perf.data files (default target/profile)
# Needs `perf` (Debian: linux-perf). docs/scale.md holds the figures this printed.
set -u
cd "$(dirname "$0")/.."
bin=${1:-target/release/safegpt}
out=${2:-target/profile}
mkdir -p "$out"
worlds=(
  "paper scenarios/paper.scn 1..1000"
  "six_zones benches/worlds/six_zones.scn 1..100"
  "capacity_300 benches/worlds/capacity_300.scn 1..3"
)
report_only=${REPORT_ONLY:-0}  # 1: print the reports of existing perf.data files
for w in "${worlds[@]}"; do
  read -r name file seeds <<<"$w"
  data="$out/$name.data"
  [ "$report_only" = 1 ] || perf record -q -F 2000 --call-graph dwarf,16000 -o "$data" \
    "$bin" compare "$file" --policies safegpt --seeds "$seeds" --jobs 1 --format json \
    >/dev/null 2>&1
  echo "== $name ($file, seeds $seeds): top frames by own time"
  perf report -i "$data" --no-children --percent-limit 3 --stdio 2>/dev/null \
    | grep -E '^ +[0-9]' | sed -E 's/ +safegpt +safegpt +/  /; s/ +safegpt +//' | head -8 || true
  echo "== $name: top policy frames by inclusive time"
  perf report -i "$data" --children --percent-limit 8 --stdio 2>/dev/null \
    | grep -E '^ +[0-9]' | grep -E 'safegpt_(shield|policies|llm|engine::(world|routing|leg_memo))' \
    | grep -v 'inlined' | sed -E 's/ +safegpt +safegpt +/  /' | head -8 || true
done

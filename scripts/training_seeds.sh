#!/usr/bin/env bash
# How much of the lateness channel's effect on deadline.scn survives another training seed:
# trains safegpt with the channel priced (the defaults) and unpriced (--budget ...,1e9) for
# training seeds 1-4, 5,000 episodes each, into a temporary folder, and compares all eight
# against gpt_rules on evaluation seeds 1-20 (docs/results.md, "Deadlines and draining
# batteries"). About a minute on 2 cores. Writes docs/results/deadline_training_seeds.md.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
S=./target/release/safegpt
TMP=$(mktemp -d)
VARIANTS=()
for seed in 1 2 3 4; do
  "$S" train scenarios/deadline.scn --episodes 5000 --policy safegpt --seed $seed --quiet \
    --out "$TMP/priced_$seed.json" > /dev/null
  "$S" train scenarios/deadline.scn --episodes 5000 --policy safegpt --seed $seed --quiet \
    --budget 2,1,1,1,1e9 --out "$TMP/unpriced_$seed.json" > /dev/null
  VARIANTS+=(--variant "priced_s$seed=safegpt,checkpoint=$TMP/priced_$seed.json"
             --variant "unpriced_s$seed=safegpt,checkpoint=$TMP/unpriced_$seed.json")
done
"$S" compare scenarios/deadline.scn --seeds 1..20 --policies gpt_rules "${VARIANTS[@]}" \
  --baseline gpt_rules > docs/results/deadline_training_seeds.md
rm -r "$TMP"

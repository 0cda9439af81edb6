#!/usr/bin/env bash
# Reproduces every figure of docs/results.md into docs/results/ (markdown tables from
# `safegpt compare`, plus the learning curves' data). Offline, deterministic; about two
# minutes on 2 cores. Usage: bash scripts/results.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
S=./target/release/safegpt
OUT=docs/results
mkdir -p "$OUT"
SEEDS=1..20
NOISY=(--set policy.hallucination.duplicate_visit=0.2 --set policy.hallucination.battery_unsafe=0.1
       --set policy.hallucination.inefficient_route=0.1 --set policy.hallucination.sector_imbalance=0.1
       --set policy.hallucination.malformed=0.05)
TRAIN_RATES=(--set policy.hallucination.duplicate_visit=0.05 --set policy.hallucination.battery_unsafe=0.05
       --set policy.hallucination.inefficient_route=0.05 --set policy.hallucination.sector_imbalance=0.05
       --set policy.hallucination.malformed=0.02)
REGIME=(--checkpoint safegpt=checkpoints/paper_regime_safegpt.json
        --checkpoint rl_only=checkpoints/paper_regime_rl_only.json)
cmp() { local name=$1; shift; echo "== $name: safegpt compare $*" >&2; "$S" compare "$@" > "$OUT/$name.md"; }

# The two scenarios, every policy.
# Each ends with every policy's paired difference against gpt_rules (the hard layer alone).
cmp paper_A scenarios/paper.scn --seeds $SEEDS --baseline gpt_rules
cmp paper_B scenarios/paper.scn --seeds $SEEDS "${NOISY[@]}" --baseline gpt_rules
cmp regime_A scenarios/paper_regime.scn --seeds $SEEDS "${REGIME[@]}" --baseline gpt_rules
cmp regime_B scenarios/paper_regime.scn --seeds $SEEDS "${REGIME[@]}" "${NOISY[@]}" --baseline gpt_rules

# The real model (SmolLM2-135M-Instruct, issue 21), replayed from its committed cassettes: one
# per seed and LLM policy; greedy and planner fly the same customers for reference.
REAL=(--config configs/smollm2_cached.toml
      --cassette 'tests/cassettes/paper_{policy}_smollm2_cached_s{seed}.jsonl'
      --checkpoint safegpt=tests/cassettes/paper_safegpt_smollm2_cached.checkpoint.json)
cmp real_smollm2 scenarios/paper.scn --seeds 1..3 --policies greedy,planner,gpt_only,gpt_rules,safegpt "${REAL[@]}"
cmp real_smollm2_profile scenarios/paper.scn --seeds 1..3 --config configs/smollm2_profile.toml \
    --policies gpt_only,gpt_rules,safegpt

# The distance yardstick: every policy against the fleet plan (issue 19).
cmp paper_planner scenarios/paper.scn --seeds $SEEDS --policies planner,classical,greedy,gpt_rules,safegpt
cmp paper_follow_route scenarios/paper.scn --seeds $SEEDS --policies planner,gpt_only,gpt_rules,safegpt --set policy.follow_route=true

# The paper's decision cadence: drones in flight are asked again at every step.
cmp paper_A_every_step scenarios/paper.scn --seeds $SEEDS --set cadence=every_step
cmp regime_A_every_step scenarios/paper_regime.scn --seeds $SEEDS "${REGIME[@]}" --set cadence=every_step

# The adversary on tight batteries.
cmp adversary scenarios/tight_battery.scn --seeds 1..3 --backend adversary \
    --set policy.hallucination.battery_unsafe=0.5 --set policy.hallucination.duplicate_visit=0.2 \
    --policies gpt_only,gpt_rules,safegpt

# What the cost-to-go G changes on paper_regime.scn: the shipped checkpoint with G switched
# off at evaluation, and one trained with the cost discount at 0, paired against safegpt.
G_VARIANTS=(--variant safegpt_g_off=safegpt,future_cost=false
            --variant "safegpt_trained_g0=safegpt,checkpoint=$PWD/checkpoints/paper_regime_safegpt_g0.json")
cmp ablation_g_regime_A scenarios/paper_regime.scn --seeds $SEEDS "${REGIME[@]}" \
    --policies gpt_rules,safegpt "${G_VARIANTS[@]}" --baseline safegpt
cmp ablation_g_regime_B scenarios/paper_regime.scn --seeds $SEEDS "${REGIME[@]}" "${NOISY[@]}" \
    --policies gpt_rules,safegpt "${G_VARIANTS[@]}" --baseline safegpt

# Issue 30's two scenarios, each with checkpoints trained on it (scripts/train_checkpoints.sh).
# deadline.scn: 3 drones, 3-minute deadlines; drain.scn: a charging visit puts back less than
# a sortie uses. Paired against gpt_rules (the hard layer alone), under the paper's rates and
# the noisy ones, then G switched off (evaluation) and trained off (cost discount 0).
DEADLINE=(--checkpoint safegpt=checkpoints/deadline_safegpt.json
          --checkpoint rl_only=checkpoints/deadline_rl_only.json)
DRAIN=(--checkpoint safegpt=checkpoints/drain_safegpt.json
       --checkpoint rl_only=checkpoints/drain_rl_only.json)
cmp deadline_A scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" --baseline gpt_rules
cmp deadline_B scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" "${NOISY[@]}" --baseline gpt_rules
DEADLINE_ABL=(--variant "safegpt_unpriced=safegpt,checkpoint=$PWD/checkpoints/deadline_safegpt_unpriced.json"
              --variant "safegpt_blind=safegpt,checkpoint=$PWD/checkpoints/deadline_safegpt_blind.json"
              --variant "safegpt_hovering=safegpt,checkpoint=$PWD/checkpoints/deadline_safegpt_hovering.json"
              --variant safegpt_g_off=safegpt,future_cost=false)
cmp ablation_lateness_deadline_A scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" \
    --policies gpt_rules,safegpt "${DEADLINE_ABL[@]}" --baseline safegpt
cmp ablation_lateness_deadline_B scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" "${NOISY[@]}" \
    --policies gpt_rules,safegpt "${DEADLINE_ABL[@]}" --baseline safegpt
cmp deadline_urgent_A scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" \
    --set policy.stand_in.urgency=1 --policies greedy,gpt_rules,safegpt --baseline gpt_rules
for rate in 2.8 5.2; do
  cmp "deadline_rate_${rate}_A" scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" \
      --set "customers.generate.arrivals=poisson(rate = $rate /min, from = 0 min, until = 30 min)" \
      --policies gpt_rules,safegpt --baseline gpt_rules
done
cmp deadline_seeds_21_40_A scenarios/deadline.scn --seeds 21..40 "${DEADLINE[@]}" \
    --policies gpt_rules,safegpt --baseline gpt_rules
cmp deadline_fleet_5_A scenarios/deadline.scn --seeds $SEEDS "${DEADLINE[@]}" --set fleet.size=5 \
    --policies gpt_rules,safegpt --baseline gpt_rules
cmp drain_A scenarios/drain.scn --seeds $SEEDS "${DRAIN[@]}" --baseline gpt_rules
cmp drain_B scenarios/drain.scn --seeds $SEEDS "${DRAIN[@]}" "${NOISY[@]}" --baseline gpt_rules
DRAIN_G=(--variant safegpt_g_off=safegpt,future_cost=false
         --variant "safegpt_trained_g0=safegpt,checkpoint=$PWD/checkpoints/drain_safegpt_g0.json")
cmp ablation_g_drain_A scenarios/drain.scn --seeds $SEEDS "${DRAIN[@]}" \
    --policies gpt_rules,safegpt "${DRAIN_G[@]}" --baseline safegpt
cmp ablation_g_drain_B scenarios/drain.scn --seeds $SEEDS "${DRAIN[@]}" "${NOISY[@]}" \
    --policies gpt_rules,safegpt "${DRAIN_G[@]}" --baseline safegpt
for rate in 2.8 5.2; do
  cmp "drain_rate_${rate}_A" scenarios/drain.scn --seeds $SEEDS "${DRAIN[@]}" \
      --set "customers.generate.arrivals=poisson(rate = $rate /min, from = 0 min, until = 40 min)" \
      --policies gpt_rules,safegpt "${DRAIN_G[@]}" --baseline safegpt
done
cmp drain_fleet_6_A scenarios/drain.scn --seeds $SEEDS "${DRAIN[@]}" --set fleet.size=6 \
    --policies gpt_rules,safegpt "${DRAIN_G[@]}" --baseline safegpt
cmp drain_seeds_21_40_A scenarios/drain.scn --seeds 21..40 "${DRAIN[@]}" \
    --policies gpt_rules,safegpt "${DRAIN_G[@]}" --baseline safegpt

# Ablations on paper.scn, run B (noisy GPT). gpt_rules is "hard layer only".
cmp ablation_override_off scenarios/paper.scn --seeds $SEEDS "${NOISY[@]}" --policies safegpt \
    --set policy.override_threshold=1000
for b in 0.05 0.5; do
  cmp "ablation_b_$b" scenarios/paper.scn --seeds $SEEDS "${NOISY[@]}" --policies safegpt \
      --set policy.override_threshold=$b
done
cmp ablation_memory_off scenarios/paper.scn --seeds $SEEDS "${NOISY[@]}" \
    --policies gpt_only,gpt_rules,safegpt --set policy.memory=0
cmp ablation_smollm2_profile scenarios/paper.scn --seeds $SEEDS --config configs/smollm2_profile.toml \
    --policies gpt_only,gpt_rules,safegpt
T=$(mktemp -d)
"$S" train scenarios/paper.scn --untrained --policy safegpt --quiet --out "$T/untrained.json" \
    --log "$T/untrained.log.jsonl" >&2
cmp ablation_untrained scenarios/paper.scn --seeds $SEEDS "${NOISY[@]}" --policies safegpt \
    --checkpoint safegpt="$T/untrained.json"
for d in 0.25 4; do
  "$S" train scenarios/paper.scn --episodes 10000 --policy safegpt --quiet "${TRAIN_RATES[@]}" \
      --budget 2,1,$d,1,30 --out "$T/d_$d.json" --log "$OUT/train_d_$d.log.jsonl" >&2
  cmp "ablation_d_$d" scenarios/paper.scn --seeds $SEEDS "${NOISY[@]}" --policies safegpt \
      --checkpoint safegpt="$T/d_$d.json"
done
rm -rf "$T"
echo "wrote $OUT/" >&2

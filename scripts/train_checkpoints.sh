#!/usr/bin/env bash
# Trains the checkpoints shipped in checkpoints/: 10,000 episodes each, synthetic backend.
# The paper.scn pair is built into the binary as the defaults of `safegpt` and `rl_only`; the
# paper_regime.scn pair is used with `--checkpoint safegpt=checkpoints/paper_regime_safegpt.json`.
# The GPT is made noisier than the paper's Table V while training (5 % per kind, 2 %
# malformed) so the learned layer sees enough hallucinations to learn from; evaluation uses
# any rates. Deterministic: the same command gives the same files at any thread count, and on
# any machine with the same platform (CPU architecture and C math library). Training and
# the energy model call the platform's `exp`, `ln`, `powf` and `tanh`, which IEEE 754 does
# not pin to the last bit, so another platform may give checkpoints that differ in low bits
# (docs/reliability.md, "Determinism across platforms").
# The paper.scn and paper_regime.scn files were trained in checkpoint format 2 and upgraded to
# format 3 on loading (their decisions are unchanged, docs/rl.md "Checkpoint formats");
# running this script retrains them in format 3, which gives other networks and other results.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
noisy=(--set policy.hallucination.duplicate_visit=0.05 --set policy.hallucination.battery_unsafe=0.05
       --set policy.hallucination.inefficient_route=0.05 --set policy.hallucination.sector_imbalance=0.05
       --set policy.hallucination.malformed=0.02)
./target/release/safegpt train scenarios/paper.scn --episodes 10000 --policy safegpt "${noisy[@]}" \
  --out checkpoints/paper_safegpt.json --log checkpoints/paper_safegpt.log.jsonl "$@"
./target/release/safegpt train scenarios/paper.scn --episodes 10000 --policy rl_only \
  --out checkpoints/paper_rl_only.json --log checkpoints/paper_rl_only.log.jsonl "$@"
./target/release/safegpt train scenarios/paper_regime.scn --episodes 10000 --policy safegpt "${noisy[@]}" \
  --out checkpoints/paper_regime_safegpt.json --log checkpoints/paper_regime_safegpt.log.jsonl "$@"
./target/release/safegpt train scenarios/paper_regime.scn --episodes 10000 --policy rl_only \
  --out checkpoints/paper_regime_rl_only.json --log checkpoints/paper_regime_rl_only.log.jsonl "$@"
# The G-off ablation of training: the same safegpt run with the cost discount at 0, so the
# safety critic's cost-to-go G learns 0 (docs/results.md, "What the cost-to-go G changes").
./target/release/safegpt train scenarios/paper_regime.scn --episodes 10000 --policy safegpt "${noisy[@]}" \
  --cost-gamma 0 --out checkpoints/paper_regime_safegpt_g0.json "$@"
# Issue 30's scenarios, in format 3 (deadline features, lateness channel), at the paper's
# rates and the defaults (per_channel override with lateness out of it, lateness budget 30 min,
# hovering withheld while a customer is admissible); then the ablations of training:
# deadline.scn with the lateness channel never priced (budget 1e9), with the deadline
# features hidden and with hovering allowed, drain.scn with the cost discount at 0 (G = 0). docs/rl.md, "Deadlines and
# lateness".
for p in safegpt rl_only; do
  ./target/release/safegpt train scenarios/deadline.scn --episodes 5000 --policy $p \
    --out checkpoints/deadline_$p.json --log checkpoints/deadline_$p.log.jsonl "$@"
  ./target/release/safegpt train scenarios/drain.scn --episodes 5000 --policy $p \
    --out checkpoints/drain_$p.json --log checkpoints/drain_$p.log.jsonl "$@"
done
./target/release/safegpt train scenarios/deadline.scn --episodes 5000 --policy safegpt --budget 2,1,1,1,1e9 \
  --out checkpoints/deadline_safegpt_unpriced.json "$@"
./target/release/safegpt train scenarios/deadline.scn --episodes 5000 --policy safegpt --blind-to-deadlines \
  --out checkpoints/deadline_safegpt_blind.json "$@"
./target/release/safegpt train scenarios/deadline.scn --episodes 5000 --policy safegpt --allow-hover \
  --out checkpoints/deadline_safegpt_hovering.json "$@"
./target/release/safegpt train scenarios/drain.scn --episodes 5000 --policy safegpt --cost-gamma 0 \
  --out checkpoints/drain_safegpt_g0.json "$@"

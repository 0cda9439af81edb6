#!/usr/bin/env bash
# Records the shipped real-model cassettes: serves SmolLM2-135M-Instruct on 127.0.0.1 with
# llama-cpp-python (first run compiles llama.cpp, several minutes) and flies
# scenarios/paper.scn under each LLM policy, recording every call.
#
#   bash scripts/record_smollm2.sh [POLICY...]      # default: gpt_only
#
# Not run by CI. Needs python3 and the shared serve script (SERVE, default
# ../shared/llm/serve_smollm2.sh). Traffic stays on loopback.
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${PORT:-8011}"
SERVE="${SERVE:-../shared/llm/serve_smollm2.sh}"
VENV="${VENV:-.venv-llm}"
policies=("$@")
[ ${#policies[@]} -gt 0 ] || policies=(gpt_only)

if ! curl -sf "http://127.0.0.1:$PORT/v1/models" >/dev/null 2>&1; then
  PORT="$PORT" VENV="$VENV" bash "$SERVE" >/dev/null
  started=1
fi
cargo build --release --quiet
# MODE=auto continues an interrupted recording: the calls already in the cassette are
# replayed and only the rest go to the server.
MODE="${MODE:-record}"
for p in "${policies[@]}"; do
  out="tests/cassettes/paper_${p}_smollm2.jsonl"
  pin=()
  if [ "$p" = safegpt ]; then
    # The learned layer's choices shape later prompts: pin the checkpoint next to the cassette.
    ckpt="tests/cassettes/paper_${p}_smollm2.checkpoint.json"
    [ "$MODE" = auto ] || cp checkpoints/paper_safegpt.json "$ckpt"
    pin=(--set "policy.checkpoint=\"../$ckpt\"")
  fi
  echo "recording $out ($MODE)" >&2
  ./target/release/safegpt run scenarios/paper.scn --set "policy=$p" "${pin[@]}" \
    --config configs/smollm2.toml --cassette "$out" --record-mode "$MODE" --format json \
    > "tests/cassettes/paper_${p}_smollm2.report.json"
done
if [ "${started:-0}" = 1 ] && [ -f "$VENV/server.pid" ]; then
  kill "$(cat "$VENV/server.pid")" 2>/dev/null || true
fi

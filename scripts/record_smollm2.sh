#!/usr/bin/env bash
# Records the shipped real-model cassettes: serves SmolLM2-135M-Instruct on 127.0.0.1 with
# llama-cpp-python (first run compiles llama.cpp, several minutes) and flies
# scenarios/paper.scn under each LLM policy, recording every call.
#
#   bash scripts/record_smollm2.sh [POLICY...]                 # default: gpt_only, old layout
#   CONFIG=configs/smollm2_cached.toml bash scripts/record_smollm2.sh safegpt gpt_rules gpt_only
#
# With configs/smollm2_cached.toml (prompts laid out for prefix caching, issue 21) it starts
# one server per tier (on-device on $PORT, global on $GLOBAL_PORT), so each keeps its own
# prompt prefix cached. Each run writes tests/cassettes/paper_<policy>_smollm2<_config>_s<seed>.jsonl
# (SEEDS="1 2 3"; default 1), e.g. paper_safegpt_smollm2_cached_s1.jsonl. While recording it
# prints the calls so far, seconds per call and prompt tokens per second every $EVERY seconds.
# MODE=auto continues an interrupted recording (the recorded calls are replayed, only the rest
# go to the server); STOP_AT=SECONDS ends episodes early.
#
# Not run by CI. Needs python3 and the shared serve script (SERVE, default
# ../shared/llm/serve_smollm2.sh). Traffic stays on loopback. The servers it starts are
# stopped by PID at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
PORT="${PORT:-8011}"
GLOBAL_PORT="${GLOBAL_PORT:-8012}"
SERVE="${SERVE:-../shared/llm/serve_smollm2.sh}"
VENV="${VENV:-.venv-llm}"
CONFIG="${CONFIG:-configs/smollm2.toml}"
EVERY="${EVERY:-30}"
policies=("$@")
[ ${#policies[@]} -gt 0 ] || policies=(gpt_only)
suffix=""
[ "$CONFIG" = configs/smollm2.toml ] || suffix="_$(basename "$CONFIG" .toml | sed 's/^smollm2_//')"

started=()
serve() {
  local port="$1"
  if ! curl -sf "http://127.0.0.1:$port/v1/models" >/dev/null 2>&1; then
    PORT="$port" VENV="$VENV" LOG="$VENV/server-$port.log" bash "$SERVE" >/dev/null
    started+=("$(cat "$VENV/server.pid")")
  fi
}
stop_servers() {
  for pid in "${started[@]:-}"; do
    [ -n "$pid" ] && kill "$pid" 2>/dev/null || true
  done
  # Wait until they are gone, so a recording started right after this one starts its own
  # servers instead of finding these still answering and losing them mid-episode.
  for pid in "${started[@]:-}"; do
    for _ in $(seq 50); do
      [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null || break
      sleep 0.2
    done
  done
}
trap stop_servers EXIT
serve "$PORT"
if grep -q "127.0.0.1:$GLOBAL_PORT" "$CONFIG"; then
  serve "$GLOBAL_PORT"
fi

# Prints progress from the cassette as it grows: calls, seconds per call, prompt tokens/s.
progress() {
  local file="$1" start="$2"
  while sleep "$EVERY"; do
    python3 - "$file" "$start" <<'EOF' || true
import json, sys, time
path, start = sys.argv[1], float(sys.argv[2])
calls, tokens = 0, 0
for line in open(path):
    row = json.loads(line)
    if "response" in row:
        calls += 1
        tokens += row["response"].get("prompt_tokens") or 0
elapsed = time.time() - start
if calls:
    print(f"  {calls} calls, {elapsed / calls:.2f} s per call, {tokens / elapsed:.0f} prompt tokens/s",
          file=sys.stderr, flush=True)
EOF
  done
}

cargo build --release --quiet
MODE="${MODE:-record}"
stop=()
[ -z "${STOP_AT:-}" ] || stop=(--stop-at "$STOP_AT")
SEEDS="${SEEDS:-1}"
for seed in $SEEDS; do
for p in "${policies[@]}"; do
  tag="_s$seed"
  out="tests/cassettes/paper_${p}_smollm2${suffix}${tag}.jsonl"
  pin=()
  if [ "$p" = safegpt ]; then
    # The learned layer's choices shape later prompts: pin the checkpoint next to the cassette.
    ckpt="tests/cassettes/paper_${p}_smollm2${suffix}.checkpoint.json"
    [ -f "$ckpt" ] || cp checkpoints/paper_safegpt.json "$ckpt"
    pin=(--set "policy.checkpoint=\"../$ckpt\"")
  fi
  echo "recording $out ($MODE, $CONFIG)" >&2
  t0=$(date +%s)
  touch "$out"
  progress "$out" "$t0" &
  watcher=$!
  ./target/release/safegpt run scenarios/paper.scn --seed "$seed" --set "policy=$p" "${pin[@]}" \
    "${stop[@]}" --config "$CONFIG" --cassette "$out" --record-mode "$MODE" --format json \
    > "tests/cassettes/paper_${p}_smollm2${suffix}${tag}.report.json"
  kill "$watcher" 2>/dev/null || true
  echo "done $out in $(( $(date +%s) - t0 )) s" >&2
done
done

#!/usr/bin/env bash
# Does `safegpt` deliver >= 95 % of what `gpt_rules` delivers on six new maps (issue 31,
# docs/results.md "New maps")?
#
#   scripts/new_maps.sh [BINARY [OUTDIR]]    (default: target/release/safegpt, out/new_maps)
#
# For every world in scenarios/new_maps/:
#   a) compare gpt_rules,safegpt on seeds 1..10 with the built-in checkpoint -> NAME_builtin.md
#   b) train a checkpoint on the world (200 episodes) and compare again     -> NAME_trained.md
#      and the same with 1000 episodes                                        -> NAME_trained1000.md
# plus per-seed `run --format json` of both policies for the ground/air idle counts, and
# OUTDIR/summary.md. Checkpoints go to OUTDIR/ckpt/, compare JSON to OUTDIR/json/, stderr
# (checkpoint warnings, training summaries) to OUTDIR/logs/.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ $# -lt 1 ]; then
    (cd "$ROOT" && cargo build --release --quiet)
fi
BIN=$(readlink -f "${1:-$ROOT/target/release/safegpt}")
OUT=${2:-$ROOT/out/new_maps}
WORLDS_DIR=${WORLDS_DIR:-$ROOT/scenarios/new_maps}
WORLDS=${WORLDS:-"long_walls range_edge zero_reserve corner_depot swarm_one_charger bursts"}
SEEDS=1..10
SEED_LIST="1 2 3 4 5 6 7 8 9 10"
POLICIES=gpt_rules,safegpt

mkdir -p "$OUT"/ckpt "$OUT"/json "$OUT"/logs "$OUT"/runs
OUT=$(cd "$OUT" && pwd)
T0=$(date +%s.%N)
"$BIN" --version > "$OUT"/logs/version.txt 2>&1 || true

# compare WORLD TAG [extra compare args...]: NAME_TAG.md (stdout) and json/NAME_TAG/
compare() {
    local w=$1 tag=$2; shift 2
    "$BIN" compare "$WORLDS_DIR/$w.scn" --policies "$POLICIES" --seeds "$SEEDS" \
        --baseline gpt_rules --quiet --out "$OUT/json/${w}_$tag" "$@" \
        > "$OUT/${w}_$tag.md" 2> "$OUT/logs/${w}_$tag.compare.stderr"
}

# idles WORLD TAG [--checkpoint ...]: one `run --format json` per seed and policy
idles() {
    local w=$1 tag=$2; shift 2
    local p s
    for p in gpt_rules safegpt; do
        for s in $SEED_LIST; do
            if [ "$p" = safegpt ]; then
                "$BIN" run "$WORLDS_DIR/$w.scn" --policy "$p" --seed "$s" --format json "$@" \
                    > "$OUT/runs/${w}_${tag}_${p}_$s.json" 2>/dev/null
            else
                "$BIN" run "$WORLDS_DIR/$w.scn" --policy "$p" --seed "$s" --format json \
                    > "$OUT/runs/${w}_${tag}_${p}_$s.json" 2>/dev/null
            fi
        done
    done
}

TIMES="$OUT/logs/times.tsv"
printf 'world\tstep\tseconds\n' > "$TIMES"
stamp() { date +%s.%N; }
took() { python3 -c "import sys; print(f'{float(sys.argv[2])-float(sys.argv[1]):.2f}')" "$1" "$(stamp)"; }

for w in $WORLDS; do
    echo "== $w" >&2
    "$BIN" check "$WORLDS_DIR/$w.scn" > "$OUT/logs/${w}.check" 2>&1

    t=$(stamp); compare "$w" builtin; idles "$w" builtin
    printf '%s\tbuiltin compare+runs\t%s\n' "$w" "$(took "$t")" >> "$TIMES"

    for n in 200 1000; do
        tag=trained; [ "$n" = 200 ] || tag=trained$n
        ck="$OUT/ckpt/${w}_$n.json"; [ "$n" = 200 ] && ck="$OUT/ckpt/$w.json"
        t=$(stamp)
        "$BIN" train "$WORLDS_DIR/$w.scn" --episodes "$n" --out "$ck" --quiet \
            > "$OUT/logs/${w}_$tag.train.stdout" 2> "$OUT/logs/${w}_$tag.train.stderr"
        printf '%s\ttrain %s episodes\t%s\n' "$w" "$n" "$(took "$t")" >> "$TIMES"
        t=$(stamp)
        compare "$w" "$tag" --checkpoint "safegpt=$ck"
        idles "$w" "$tag" --checkpoint "safegpt=$ck"
        printf '%s\t%s compare+runs\t%s\n' "$w" "$tag" "$(took "$t")" >> "$TIMES"
    done
done

TOTAL=$(took "$T0")
printf 'all\ttotal\t%s\n' "$TOTAL" >> "$TIMES"

python3 - "$OUT" "$TOTAL" "$BIN" $WORLDS <<'EOF'
import json, os, sys, glob
out, total, binary, worlds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
tags = [("builtin", "built-in"), ("trained", "trained 200 ep"), ("trained1000", "trained 1000 ep")]

def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")

rows = []
for w in worlds:
    for tag, label in tags:
        path = os.path.join(out, "json", f"{w}_{tag}", "comparison.json")
        if not os.path.exists(path):
            rows.append((w, label) + ("missing",) * 8)
            continue
        d = json.load(open(path))
        by = {}
        for r in d["comparison"]["runs"]:
            by.setdefault(r["policy"], []).append(r)
        g = [r["delivered"] for r in by.get("gpt_rules", [])]
        s = [r["delivered"] for r in by.get("safegpt", [])]
        ordered = mean([r["ordered"] for r in by.get("gpt_rules", [])])
        diff = "?"
        for p in d.get("paired", {}).get("policies", []):
            for m in p.get("differences", []):
                if m.get("metric") == "delivered":
                    diff = f"{m['difference']['mean']:+.2f} ± {m['difference']['ci95']:.2f}"
        worst = min((b / a) for a, b in zip(g, s) if a) if g else float("nan")
        idle = {}
        for p in ("gpt_rules", "safegpt"):
            gi, hi = [], []
            for f in glob.glob(os.path.join(out, "runs", f"{w}_{tag}_{p}_*.json")):
                inc = json.load(open(f)).get("incidents", {})
                gi.append(inc.get("ground_idles", 0)); hi.append(inc.get("hover_idles", 0))
            idle[p] = f"{mean(gi):.0f}/{mean(hi):.0f}"
        ratio = mean(s) / mean(g) if mean(g) else float("nan")
        rows.append((w, label, f"{ordered:.1f}", f"{mean(g):.1f}", f"{mean(s):.1f}",
                     f"{ratio:.3f}", "yes" if ratio >= 0.95 else "**NO**", diff,
                     f"{worst:.2f}", f"{idle['gpt_rules']} · {idle['safegpt']}"))

with open(os.path.join(out, "summary.md"), "w") as f:
    f.write(f"# safegpt vs gpt_rules on six new maps\n\nBinary `{binary}`, seeds 1..10, one episode per seed; "
            f"run.sh took {float(total):.1f} s.\n\n")
    f.write("Delivered = mean packages delivered per episode. Ratio = safegpt / gpt_rules (means). "
            "Paired = safegpt − gpt_rules per seed, mean ± 95 % t half-width. Worst seed = min per-seed ratio. "
            "Idle = mean ground/air idle decisions per episode from `run --format json` (gpt_rules · safegpt).\n\n")
    f.write("| world | checkpoint | ordered | gpt_rules delivered | safegpt delivered | ratio | >= 95 % | paired diff | worst seed | idle ground/air (gpt_rules · safegpt) |\n")
    f.write("|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        f.write("| " + " | ".join(r) + " |\n")
print(open(os.path.join(out, "summary.md")).read())
EOF

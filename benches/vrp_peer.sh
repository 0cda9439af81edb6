#!/usr/bin/env bash
# The fleet planner against a peer, PyVRP (hybrid genetic search), on the same instances:
# paper.scn seeds 1-10, CVRPLIB instances with known optima (tests/data/cvrplib) and a
# 1,000-customer uniform instance. Not part of CI: it installs PyVRP from PyPI into a
# virtual environment and takes about PEER_SECONDS × 13 + a minute.
#
#   benches/vrp_peer.sh                 # PyVRP 15 s per instance; the planner at its defaults
#   PEER_SECONDS=5 ITERATIONS=60000 benches/vrp_peer.sh
#
# Prints one table row per instance: the planner's length and time, PyVRP's, and the gap.
set -euo pipefail
cd "$(dirname "$0")/.."
PEER_SECONDS=${PEER_SECONDS:-15}
ITERATIONS=${ITERATIONS:-20000}
VENV=${VENV:-target/venv-pyvrp}
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -c "import pyvrp" 2>/dev/null || "$VENV/bin/pip" install --quiet pyvrp
cargo build --release --quiet
bin=target/release/safegpt
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
files=()
for seed in $(seq 1 10); do
  "$bin" vrp scenarios/paper.scn --seed "$seed" --iterations 0 --write-vrp "$work/paper_seed$seed.vrp" >/dev/null 2>&1
  files+=("$work/paper_seed$seed.vrp")
done
files+=(tests/data/cvrplib/X-n101-k25.vrp tests/data/cvrplib/X-n200-k36.vrp)
python3 - "$work/uniform_1000.vrp" <<'PY'
import random, sys
r = random.Random(1)
n = 1000
with open(sys.argv[1], "w") as f:
    # 1,000 customers uniform in a 3 km square, coordinates in decimetres; depot at the centre.
    f.write(f"NAME : uniform-1000\nTYPE : CVRP\nDIMENSION : {n + 1}\nEDGE_WEIGHT_TYPE : EUC_2D\nCAPACITY : 4\nNODE_COORD_SECTION\n1 15000 15000\n")
    for i in range(n):
        f.write(f"{i + 2} {r.randrange(30001)} {r.randrange(30001)}\n")
    f.write("DEMAND_SECTION\n1 0\n" + "".join(f"{i + 2} 1\n" for i in range(n)) + "DEPOT_SECTION\n1\n-1\nEOF\n")
PY
files+=("$work/uniform_1000.vrp")
echo "| instance | planner length | planner time [s] | PyVRP length ($PEER_SECONDS s) | gap to PyVRP [%] |"
echo "|---|---|---|---|---|"
"$VENV/bin/python" benches/vrp_peer.py "$PEER_SECONDS" "${files[@]}" > "$work/peer.txt"
while read -r path cost _ feasible _; do
  peer=${cost#pyvrp_cost=}
  [ "$feasible" = "feasible=True" ] || peer="$peer (infeasible)" 
  stats=$("$bin" vrp "$path" --iterations "$ITERATIONS" 2>&1 >/dev/null)
  ours=$(sed -E 's/^length=([0-9.]+) .*/\1/' <<<"$stats")
  secs=$(sed -E 's/.*time_s=([0-9.]+).*/\1/' <<<"$stats")
  gap=$(python3 -c "print(f'{100 * ($ours / ${peer%% *} - 1):+.2f}')")
  echo "| $(basename "$path" .vrp) | $ours | $secs | $peer | $gap |"
done < "$work/peer.txt"

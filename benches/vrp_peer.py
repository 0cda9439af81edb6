"""Solves CVRPLIB files with PyVRP (hybrid genetic search) and prints one line per file.

Used by `benches/vrp_peer.sh`, which compares the project's fleet planner with it on the
same files. Distances are PyVRP's rounded Euclidean ones (`round_func="round"`), the metric
of the CVRPLIB best-known solutions and of `safegpt vrp`.

    python vrp_peer.py SECONDS FILE.vrp [FILE.vrp ...]
"""

import sys
import time

import pyvrp
from pyvrp.stop import MaxRuntime


def main() -> None:
    seconds = float(sys.argv[1])
    for path in sys.argv[2:]:
        data = pyvrp.read(path, round_func="round")
        started = time.perf_counter()
        result = pyvrp.solve(data, stop=MaxRuntime(seconds), seed=1, display=False)
        elapsed = time.perf_counter() - started
        best = result.best
        print(
            f"{path} pyvrp_cost={best.distance()} routes={best.num_routes()} "
            f"feasible={best.is_feasible()} time_s={elapsed:.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()

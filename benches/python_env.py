"""Steps per second of the Python environments, beside a pure-Rust loop over the same
decisions, in one process (docs/python.md, "Speed").

    pip install ./python
    OPENBLAS_NUM_THREADS=1 python benches/python_env.py [--repeats 5] [--json out.json]

Every loop picks candidate 0 at every decision, so the three measure the same episodes:
- rust: `ShieldSession.bench_rust_loop`, the episodes run by Rust alone (no Python, no
  coroutine switch), the baseline;
- env: `ShieldEnv.step(0)` from Python, one environment;
- vector: `ShieldVectorEnv.step(zeros)` with 64 environments on the rayon pool.
Each figure is the median of the repeats; the ratio is the baseline's rate over the loop's.
OpenBLAS's idle threads (numpy's) compete for the two cores; OPENBLAS_NUM_THREADS=1 keeps
them out of the measurement.
"""

import argparse
import json
import os
import pathlib
import platform
import statistics
import time

import numpy as np

import safegpt
from safegpt.envs import ShieldEnv, ShieldVectorEnv

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.scn"


def rust_loop(policy, episodes):
    env = ShieldEnv(PAPER, policy=policy)
    decisions, seconds = env._session.bench_rust_loop(list(range(episodes)))
    return decisions / seconds


def env_loop(policy, episodes):
    env = ShieldEnv(PAPER, policy=policy)
    steps, start = 0, time.perf_counter()
    for seed in range(episodes):
        env.reset(seed=seed)
        while True:
            _, _, terminated, _, _ = env.step(0)
            steps += 1
            if terminated:
                break
    return steps / (time.perf_counter() - start)


def vector_loop(policy, num_envs, steps):
    env = ShieldVectorEnv(PAPER, num_envs=num_envs, policy=policy)
    env.reset(seed=0)
    actions = np.zeros(num_envs, dtype=np.int64)
    done, start = 0, time.perf_counter()
    while done < steps:
        env.step(actions)
        done += num_envs
    return done / (time.perf_counter() - start)


def median(f, repeats):
    return statistics.median(f() for _ in range(repeats))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--vector-steps", type=int, default=100_000)
    ap.add_argument("--json")
    args = ap.parse_args()
    rows = {}
    for policy in ["rl_only", "safegpt"]:
        rust = median(lambda: rust_loop(policy, args.episodes), args.repeats)
        one = median(lambda: env_loop(policy, args.episodes), args.repeats)
        vec = median(lambda: vector_loop(policy, 64, args.vector_steps), args.repeats)
        rows[policy] = {"rust_loop": rust, "shield_env": one, "vector_64": vec,
                        "env_overhead": rust / one, "vector_over_rust": vec / rust}
        print(f"{policy:8} rust loop {rust:9.0f}/s  ShieldEnv {one:8.0f}/s "
              f"(x{rust / one:.2f} slower)  vector(64) {vec:9.0f}/s "
              f"({vec / rust:.2f} x the 1-thread Rust loop)")
    meta = {"safegpt": safegpt.__version__, "python": platform.python_version(),
            "cores": os.cpu_count(), "OPENBLAS_NUM_THREADS": os.environ.get(
                "OPENBLAS_NUM_THREADS"), "repeats": args.repeats}
    print(json.dumps(meta))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()

"""Draws a ppo_lagrangian.py run: its training return and cost beside the built-in agent's
on held-out seeds.

    python examples/python/plot_training.py runs/ppo_lag   # writes runs/ppo_lag/training.png
"""

import csv
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

run = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs/ppo_lag")
rows = [r for r in csv.DictReader(open(run / "progress.csv")) if r["return"]]
ev = json.loads((run / "eval.json").read_text())
steps = [int(r["steps"]) for r in rows]
fig, (ax_r, ax_c) = plt.subplots(1, 2, figsize=(10, 3.6))
for ax, key, label in [(ax_r, "return", "episode return"), (ax_c, "cost", "episode cost")]:
    ax.plot(steps, [float(r[key]) for r in rows], label="PPO-Lag (training episodes)")
    for name, style in [("trained", "--"), ("built_in", ":")]:
        m = np.mean([e[key] for e in ev[name]])
        ax.axhline(m, linestyle=style, color="k" if name == "built_in" else "tab:orange",
                   label=f"{name.replace('_', '-')} agent, seeds 1-20: {m:.2f}")
    ax.set_xlabel("environment steps")
    ax.set_ylabel(label)
    ax.legend(fontsize=7)
if ev["args"].get("cost_limit") is not None:
    ax_c.axhline(ev["args"]["cost_limit"], color="tab:red", linewidth=0.8, label="cost limit")
    ax_c.set_yscale("log")
fig.suptitle(f"ShieldEnv ({ev['args']['policy']}) on paper.scn")
fig.tight_layout()
fig.savefig(run / "training.png", dpi=120)
print(run / "training.png")

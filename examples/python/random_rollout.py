"""A random agent in the learned layer's seat, beside the shipped agent, on the same seeds.

    pip install ./python
    python examples/python/random_rollout.py
"""

import numpy as np

from safegpt.agents import BuiltinAgent, RandomAgent
from safegpt.envs import ShieldEnv

env = ShieldEnv("scenarios/paper.scn", policy="safegpt")
agents = {"random": RandomAgent(seed=0), "built-in": BuiltinAgent(env)}

for name, agent in agents.items():
    returns, costs, km = [], [], []
    for seed in range(1, 6):
        obs, info = env.reset(seed=seed)
        total, cost = info["reward"], 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
            total += reward
            cost += info["cost"]
            if terminated or truncated:
                break
        report = env.report()
        returns.append(total)
        costs.append(cost)
        km.append(report["closed_trip_distance_m"] / 1000)
        assert sum(report["safety"].values()) == 0  # the hard layer's guarantee
    print(f"{name:9} return {np.mean(returns):7.2f}  cost {np.mean(costs):5.2f}  "
          f"closed-trip km {np.mean(km):6.2f}  (seeds 1-5)")

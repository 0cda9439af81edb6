"""Lagrangian PPO on ShieldEnv, CleanRL style (one file, PyTorch), against the shipped agent.

OmniSafe pins old Gymnasium and Safety-Gymnasium releases that do not install beside
Gymnasium 1.x here, so this is the CleanRL-style fallback the issue allows: PPO with a clipped
objective, GAE for the reward and for the cost, and a Lagrange multiplier on the episode cost
(PPO-Lag, as in Ray et al. 2019 and OmniSafe's PPOLag), over `ShieldVectorEnv`.

The policy scores each candidate row with one shared MLP and takes a softmax over the masked
rows (the same shape as the learned layer's actor), so it works for any number of candidates.

    pip install ./python torch matplotlib
    OPENBLAS_NUM_THREADS=1 python examples/python/ppo_lagrangian.py --updates 150 --out runs/ppo_lag

Writes `progress.csv` (one row per update) and `eval.json` (the trained and the built-in
agent on held-out seeds) into `--out`; `plot_training.py` draws them.
"""

import argparse
import csv
import json
import pathlib
import time

import numpy as np
import torch
from torch import nn

from safegpt.agents import BuiltinAgent
from safegpt.envs import ShieldEnv, ShieldVectorEnv


class RowScorer(nn.Module):
    """Logits per candidate row; values from the mean of the real rows."""

    def __init__(self, features: int, hidden: int = 64):
        super().__init__()
        self.actor = nn.Sequential(nn.Linear(features, hidden), nn.Tanh(),
                                   nn.Linear(hidden, hidden), nn.Tanh(), nn.Linear(hidden, 1))
        self.critic = nn.Sequential(nn.Linear(features, hidden), nn.Tanh(),
                                    nn.Linear(hidden, 2))  # reward and cost values

    def dist(self, obs, mask):
        logits = self.actor(obs).squeeze(-1)
        logits = logits.masked_fill(~mask, -1e9)
        return torch.distributions.Categorical(logits=logits)

    def values(self, obs, mask):
        m = mask.unsqueeze(-1).float()
        pooled = (obs * m).sum(-2) / m.sum(-2).clamp(min=1.0)
        v = self.critic(pooled)
        return v[..., 0], v[..., 1]


def gae(rewards, values, dones, last_value, gamma, lam):
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(last_value)
    for t in reversed(range(rewards.shape[0])):
        next_value = last_value if t == rewards.shape[0] - 1 else values[t + 1]
        nonterminal = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * nonterminal - values[t]
        last = delta + gamma * lam * nonterminal * last
        adv[t] = last
    return adv, adv + values


def evaluate(policy_fn, seeds, policy):
    env = ShieldEnv("scenarios/paper.scn", policy=policy)
    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        total, cost = info["reward"], 0.0
        while True:
            obs, r, term, trunc, info = env.step(policy_fn(obs, info))
            total += r
            cost += info["cost"]
            if term:
                break
        rep = env.report()
        out.append({"seed": seed, "return": total, "cost": cost,
                    "closed_km": rep["closed_trip_distance_m"] / 1000,
                    "delivered": rep["delivered"], "safety": sum(rep["safety"].values())})
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--policy", default="safegpt")
    ap.add_argument("--updates", type=int, default=150)
    ap.add_argument("--num-envs", type=int, default=16)
    ap.add_argument("--steps", type=int, default=128, help="steps per env per update")
    ap.add_argument("--cost-limit", type=float, default=25.0, help="episode cost budget")
    ap.add_argument("--lambda-lr", type=float, default=0.02)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="runs/ppo_lag")
    args = ap.parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    envs = ShieldVectorEnv("scenarios/paper.scn", num_envs=args.num_envs, policy=args.policy)
    n, rows, feats = args.num_envs, envs.single_observation_space.shape[0], \
        envs.single_observation_space.shape[1]
    net = RowScorer(feats)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr, eps=1e-5)
    lam, gamma, gae_lam, clip = 0.0, 0.99, 0.95, 0.2

    obs, info = envs.reset(seed=10_000 * args.seed)  # training seeds, apart from evaluation's
    obs = torch.as_tensor(obs, dtype=torch.float32)
    mask = torch.as_tensor(info["action_mask"], dtype=torch.bool)
    ep_ret, ep_cost = np.zeros(n), np.zeros(n)
    log = []
    start = time.time()
    for update in range(args.updates):
        B = (args.steps, n)
        buf_obs = torch.zeros(B + (rows, feats))
        buf_mask = torch.zeros(B + (rows,), dtype=torch.bool)
        buf_act, buf_logp = torch.zeros(B, dtype=torch.long), torch.zeros(B)
        buf_r, buf_c, buf_done = torch.zeros(B), torch.zeros(B), torch.zeros(B)
        buf_vr, buf_vc = torch.zeros(B), torch.zeros(B)
        finished = []
        for t in range(args.steps):
            with torch.no_grad():
                d = net.dist(obs, mask)
                a = d.sample()
                vr, vc = net.values(obs, mask)
            buf_obs[t], buf_mask[t], buf_act[t], buf_logp[t] = obs, mask, a, d.log_prob(a)
            buf_vr[t], buf_vc[t] = vr, vc
            o, r, term, trunc, inf = envs.step(a.numpy())
            buf_r[t] = torch.as_tensor(r, dtype=torch.float32)
            buf_c[t] = torch.as_tensor(inf["cost"], dtype=torch.float32)
            buf_done[t] = torch.as_tensor(term, dtype=torch.float32)
            ep_ret += r
            ep_cost += inf["cost"]
            for i in np.flatnonzero(term):
                finished.append((ep_ret[i], ep_cost[i]))
                ep_ret[i], ep_cost[i] = 0.0, 0.0
            obs = torch.as_tensor(o, dtype=torch.float32)
            mask = torch.as_tensor(inf["action_mask"], dtype=torch.bool)
        with torch.no_grad():
            last_r, last_c = net.values(obs, mask)
        adv_r, ret_r = gae(buf_r, buf_vr, buf_done, last_r, gamma, gae_lam)
        adv_c, ret_c = gae(buf_c, buf_vc, buf_done, last_c, gamma, gae_lam)
        if finished:
            mean_cost = float(np.mean([c for _, c in finished]))
            lam = max(0.0, lam + args.lambda_lr * (mean_cost - args.cost_limit))
        flat = lambda x: x.reshape((-1,) + x.shape[2:])  # noqa: E731
        b_obs, b_mask, b_act, b_logp = map(flat, (buf_obs, buf_mask, buf_act, buf_logp))
        b_adv = flat((adv_r - lam * adv_c) / (1.0 + lam))
        b_adv = (b_adv - b_adv.mean()) / (b_adv.std() + 1e-8)
        b_ret_r, b_ret_c = flat(ret_r), flat(ret_c)
        idx = np.arange(b_act.shape[0])
        for _ in range(4):
            np.random.shuffle(idx)
            for mb in np.array_split(idx, 8):
                d = net.dist(b_obs[mb], b_mask[mb])
                ratio = (d.log_prob(b_act[mb]) - b_logp[mb]).exp()
                pg = -torch.min(ratio * b_adv[mb],
                                ratio.clamp(1 - clip, 1 + clip) * b_adv[mb]).mean()
                vr, vc = net.values(b_obs[mb], b_mask[mb])
                v_loss = 0.5 * ((vr - b_ret_r[mb]) ** 2).mean() + \
                    0.5 * ((vc - b_ret_c[mb]) ** 2).mean()
                loss = pg + 0.5 * v_loss - 0.01 * d.entropy().mean()
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(net.parameters(), 0.5)
                opt.step()
        row = {"update": update + 1, "steps": (update + 1) * args.steps * n,
               "seconds": round(time.time() - start, 1), "lambda": lam,
               "episodes": len(finished),
               "return": float(np.mean([r for r, _ in finished])) if finished else "",
               "cost": float(np.mean([c for _, c in finished])) if finished else ""}
        log.append(row)
        print(json.dumps(row))
    with open(out / "progress.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(log[0]))
        w.writeheader()
        w.writerows(log)

    def trained(o, info):
        with torch.no_grad():
            o = torch.as_tensor(o, dtype=torch.float32).unsqueeze(0)
            m = torch.as_tensor(info["action_mask"], dtype=torch.bool).unsqueeze(0)
            return int(net.dist(o, m).probs.argmax())

    builtin = BuiltinAgent(ShieldEnv("scenarios/paper.scn", policy=args.policy))
    seeds = list(range(1, 21))
    result = {"args": vars(args), "seeds": seeds,
              "trained": evaluate(trained, seeds, args.policy),
              "built_in": evaluate(builtin.act, seeds, args.policy)}
    (out / "eval.json").write_text(json.dumps(result, indent=1))
    torch.save(net.state_dict(), out / "policy.pt")
    for name in ["trained", "built_in"]:
        rows_ = result[name]
        print(name, {k: round(float(np.mean([r[k] for r in rows_])), 3)
                     for k in ["return", "cost", "closed_km", "delivered", "safety"]})


if __name__ == "__main__":
    main()

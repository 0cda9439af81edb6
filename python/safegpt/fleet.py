"""PettingZoo environments: one agent per drone, deciding both tiers' actions.

``FleetEnv`` is an AEC environment (``pettingzoo.AECEnv``). Decisions come at events, one at a
time, so ``agent_selection`` is the drone whose decision the engine is asking for: at the
warehouse its action picks a sector (the Global tier's question), in the air its next stop
(the On-Device tier's). There is no GPT: the agents take both tiers' seats and the learned
layer's (the policy flown is ``rl_only``).

Observation, action, mask, reward and cost are ``ShieldEnv``'s (see ``safegpt.envs``), per
drone: a drone's reward is what its own decisions earned, forced moves included, and
``infos[drone]["cost"]`` its cost over the same span. With ``hard_layer=True`` (the default)
the candidates are what the hard layer admits, so nothing an agent picks can break a safety
constraint; with ``hard_layer=False`` they also include what it would refuse (customers out
of the battery's reach, sectors the drone cannot serve, hovering on a low battery), and the
engine's safety ledger (``infos[drone]["safety"]``, the report's ``safety``) counts what
follows.

``FleetParallelEnv`` is the parallel view: every step, the drone with the pending decision
acts; every other drone gets a no-op (its mask is all zeros and its action is ignored).
"""

from __future__ import annotations

from typing import Any, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv

from . import _native
from .envs import _scenario

__all__ = ["FleetEnv", "FleetParallelEnv", "env", "parallel_env"]


class _FleetCore:
    """What both views share: the native session and the per-drone bookkeeping."""

    def __init__(self, scenario: Any, hard_layer: bool, set: Optional[dict],
                 masked_action: str) -> None:
        s = _scenario(scenario, set)
        self.scenario = s
        # Built here, so parameters that cannot serve `rl_only` fail now, not at `reset`;
        # keys of the scenario's own policy that `rl_only` does not take are left out with
        # a `safegpt.ParamWarning`.
        self.session = _native.ShieldSession(s, "rl_only", None, None, masked_action,
                                             hard_layer)
        self.names = [f"drone_{i}" for i in range(self.session.drones)]
        n = self.session.max_candidates
        self.observation_space = spaces.Box(-np.inf, np.inf, (n, self.session.features),
                                            np.float64)
        self.action_space = spaces.Discrete(n)
        self.width = n
        self.rng = np.random.default_rng()

    def zeros(self) -> np.ndarray:
        return np.zeros(self.observation_space.shape, dtype=np.float64)

    def no_mask(self) -> np.ndarray:
        return np.zeros(self.width, dtype=np.int8)

    def seed_of(self, seed: Optional[int]) -> int:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
            return seed
        return int(self.rng.integers(0, 2**63))

    @staticmethod
    def shares(info: dict) -> dict:
        """`{name: (reward, cost)}` of the drones whose decisions were metered."""
        return {f"drone_{d}": (r, c) for d, r, c in info["by_drone"]}


class FleetEnv(AECEnv):
    """One agent per drone over ``scenario`` (see the module docs).

    Args:
        scenario: a ``.scn`` path (``str`` or ``os.PathLike``), a loaded
            :class:`safegpt.Scenario`, or ``None`` for the built-in paper scenario. The
            policy flown is ``rl_only``: parameters of the scenario's own policy that it does
            not take (a ``gpt_only`` block's ``temperature``) are left out with a
            :class:`safegpt.ParamWarning`; parameters it cannot use raise here.
        hard_layer: screen the candidates with the hard layer (default) or not.
        set: scenario overrides, as ``Scenario.load``'s.
        masked_action: ``"replace"`` (default: a masked pick runs candidate 0, as
            ``ShieldEnv``'s rule has it without a GPT, and the info of the next decision
            says ``masked_action_replaced``) or ``"raise"`` (``ValueError``, the decision
            stays pending).
    """

    metadata = {"render_modes": [], "name": "safegpt_fleet_v0", "is_parallelizable": False}

    def __init__(self, scenario: Any = None, hard_layer: bool = True,
                 set: Optional[dict] = None, masked_action: str = "replace") -> None:
        super().__init__()
        self._core = _FleetCore(scenario, hard_layer, set, masked_action)
        self.possible_agents = list(self._core.names)
        self.agents = []
        self.render_mode = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self._core.observation_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._core.action_space

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None) -> None:
        episode_seed = self._core.seed_of(seed)
        obs, mask, info = self._core.session.reset(episode_seed)
        self.agents = list(self.possible_agents)
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self._observations = {a: self._core.zeros() for a in self.agents}
        self.infos = {a: {"action_mask": self._core.no_mask()} for a in self.agents}
        self._decide(obs, info)
        self.infos[self.agent_selection]["seed"] = episode_seed

    def _decide(self, obs: np.ndarray, info: dict) -> None:
        agent = f"drone_{info['drone']}"
        self._observations[agent] = obs
        for a in self.agents:
            if a != agent:
                self.infos[a] = dict(self.infos[a], action_mask=self._core.no_mask())
        self.infos[agent] = info
        self.agent_selection = agent

    def observe(self, agent: str) -> np.ndarray:
        return self._observations[agent].copy()

    def step(self, action) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        # A refused action raises here and leaves the decision, and the reward owed, pending.
        obs, mask, reward, terminated, info = self._core.session.step(int(action), None)
        self._cumulative_rewards[agent] = 0.0
        shares = self._core.shares(info)
        self.rewards = {a: shares.get(a, (0.0, 0.0))[0] for a in self.agents}
        if terminated:
            for a in self.agents:
                self.terminations[a] = True
                self.infos[a] = dict(self.infos[a], action_mask=self._core.no_mask(),
                                     safety=dict(info["safety"]))
                self._observations[a] = self._core.zeros()
            self.agent_selection = self.agents[0]
        else:
            self._decide(obs, info)
        for a in self.agents:
            self.infos[a] = dict(self.infos[a], cost=shares.get(a, (0.0, 0.0))[1])
        self._accumulate_rewards()

    def report(self) -> dict:
        """The episode's report, once it terminated."""
        return self._core.session.report()

    def close(self) -> None:
        pass


class FleetParallelEnv(ParallelEnv):
    """The parallel view of ``FleetEnv``: one drone decides per step, the rest get a no-op."""

    metadata = {"render_modes": [], "name": "safegpt_fleet_parallel_v0"}

    def __init__(self, scenario: Any = None, hard_layer: bool = True,
                 set: Optional[dict] = None, masked_action: str = "replace") -> None:
        self._core = _FleetCore(scenario, hard_layer, set, masked_action)
        self.possible_agents = list(self._core.names)
        self.agents = []
        self.render_mode = None
        self._acting: Optional[str] = None

    def observation_space(self, agent: str) -> spaces.Space:
        return self._core.observation_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._core.action_space

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        episode_seed = self._core.seed_of(seed)
        obs, mask, info = self._core.session.reset(episode_seed)
        self.agents = list(self.possible_agents)
        self._observations = {a: self._core.zeros() for a in self.agents}
        infos = self._infos(obs, info)
        infos[self._acting]["seed"] = episode_seed
        return {a: self._observations[a].copy() for a in self.agents}, infos

    def _infos(self, obs: np.ndarray, info: dict) -> dict:
        self._acting = f"drone_{info['drone']}"
        self._observations[self._acting] = obs
        infos = {a: {"action_mask": self._core.no_mask(), "acting": False} for a in self.agents}
        infos[self._acting] = dict(info, acting=True)
        return infos

    @property
    def acting_agent(self) -> Optional[str]:
        """The drone whose action the next step executes."""
        return self._acting

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("step() after the episode terminated: call reset()")
        if self._acting not in actions:
            raise KeyError(f"no action for {self._acting}, the drone that decides this step")
        obs, mask, reward, terminated, info = self._core.session.step(
            int(actions[self._acting]), None)
        shares = self._core.shares(info)
        rewards = {a: shares.get(a, (0.0, 0.0))[0] for a in self.agents}
        agents = list(self.agents)
        if terminated:
            infos = {a: {"action_mask": self._core.no_mask(), "acting": False,
                         "cost": shares.get(a, (0.0, 0.0))[1], "safety": dict(info["safety"])}
                     for a in agents}
            observations = {a: self._core.zeros() for a in agents}
            self.agents = []
            self._acting = None
        else:
            infos = self._infos(obs, info)
            for a in agents:
                infos[a]["cost"] = shares.get(a, (0.0, 0.0))[1]
            observations = {a: self._observations[a].copy() for a in agents}
        terminations = {a: terminated for a in agents}
        truncations = {a: False for a in agents}
        return observations, rewards, terminations, truncations, infos

    def report(self) -> dict:
        """The episode's report, once it terminated."""
        return self._core.session.report()

    def close(self) -> None:
        pass


def env(**kwargs) -> FleetEnv:
    """``FleetEnv(**kwargs)``, the PettingZoo factory convention."""
    return FleetEnv(**kwargs)


def parallel_env(**kwargs) -> FleetParallelEnv:
    """``FleetParallelEnv(**kwargs)``."""
    return FleetParallelEnv(**kwargs)

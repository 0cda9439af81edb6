"""SafeGPT from Python: scenarios with the scenario language's diagnostics, and offline episodes.

>>> import safegpt
>>> s = safegpt.Scenario.load("scenarios/paper.scn", set={"fleet.size": 5})
>>> report = safegpt.run(s, policy="planner", seed=3)
>>> report["delivered"]
100

Loading is the CLI's (``safegpt check`` reports the same problems), running is the CLI's
(``safegpt run`` gives the same report), and so are ``compare`` and ``sweep``, whose tables
come back as rows. The environments are in ``safegpt.envs`` (Gymnasium: ``ShieldEnv``,
``SafetyShieldEnv``, ``ShieldVectorEnv``) and ``safegpt.fleet`` (PettingZoo: ``FleetEnv``,
``FleetParallelEnv``); the shipped learned layer as an agent is
``safegpt.agents.BuiltinAgent``. See ``docs/python.md``.
"""

from ._native import (
    EpisodeError,
    Scenario,
    ScenarioError,
    __version__,
    policy_names,
    run,
)
from .tables import compare, sweep

__all__ = [
    "EpisodeError",
    "Scenario",
    "ScenarioError",
    "__version__",
    "policy_names",
    "run",
    "compare",
    "sweep",
]

"""SafeGPT from Python: scenarios with the scenario language's diagnostics, and offline episodes.

>>> import safegpt
>>> s = safegpt.Scenario.load("scenarios/paper.scn", set={"fleet.size": 5})
>>> report = safegpt.run(s, policy="planner", seed=3)
>>> report["delivered"]
100

Loading is the CLI's (``safegpt check`` reports the same problems), running is the CLI's
(``safegpt run`` gives the same report). Not built yet: the Gymnasium and PettingZoo
environments, ``compare`` and ``sweep`` tables, cassettes; see ``docs/python.md``.
"""

from ._native import (
    EpisodeError,
    Scenario,
    ScenarioError,
    __version__,
    policy_names,
    run,
)

__all__ = [
    "EpisodeError",
    "Scenario",
    "ScenarioError",
    "__version__",
    "policy_names",
    "run",
]

"""``compare`` and ``sweep`` from Python: the CLI's own runs, their tables as rows."""

from __future__ import annotations

import json
import os
from typing import Any, Optional, Sequence

from . import _native
from ._native import Scenario

__all__ = ["compare", "sweep"]


def _table(rows: list, frame: Optional[bool]):
    """``rows`` as a pandas DataFrame when ``frame`` is true, or is ``None`` and pandas is
    installed; else the list of dicts itself."""
    if frame is False:
        return rows
    try:
        import pandas
    except ImportError:
        if frame:
            raise
        return rows
    return pandas.json_normalize(rows)


def compare(scenario: Any, policies: Sequence[str], seeds: Sequence[int], episodes: int = 1,
            checkpoints: Optional[dict] = None, cassette: Optional[str] = None,
            config: Optional[str] = None, jobs: Optional[int] = None,
            frame: Optional[bool] = None) -> dict:
    """Runs ``safegpt compare``: every policy on every seed, on the same customers.

    Returns ``{"summary": table, "episodes": table, "comparison": dict}``: a row per policy
    (means, with ``_std`` and ``_ci95`` columns over seeds) and a row per episode, each a
    list of dicts or a pandas DataFrame (see ``frame``), and what produced them (scenario,
    seeds, version, backend). Results do not depend on ``jobs``.
    """
    s = scenario if isinstance(scenario, Scenario) else Scenario.load(os.fspath(scenario))
    ckpt = {k: os.fspath(v) for k, v in (checkpoints or {}).items()}
    out = json.loads(_native.compare_json(s, list(policies), [int(x) for x in seeds],
                                          episodes, ckpt, cassette, config, jobs))
    return {"summary": _table(out["summary"], frame),
            "episodes": _table(out["episodes"], frame),
            "comparison": out["comparison"]}


def sweep(path: Any, out: Any, set: Optional[dict] = None, axes: Optional[Sequence[str]] = None,
          resume: bool = False, cassette: Optional[str] = None, config: Optional[str] = None,
          jobs: Optional[int] = None, frame: Optional[bool] = None):
    """Runs the sweep ``path`` declares (``safegpt sweep``) into the folder ``out`` (its
    records and tables are written there as the CLI writes them) and returns a row per run:
    its axis values and metrics, as a list of dicts or a pandas DataFrame."""
    res = json.loads(_native.sweep_json(os.fspath(path), os.fspath(out), set,
                                        list(axes) if axes else None, resume, cassette,
                                        config, jobs))
    return _table(res["runs"], frame)

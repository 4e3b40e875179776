"""ecoswarm from Python: load scenarios, run them, read the results as NumPy arrays.

    >>> import ecoswarm
    >>> s = ecoswarm.load("paper/dynamic_s1")          # a file, or a bundled scenario
    >>> r = ecoswarm.run(s, policy="adaptive", seed=1)
    >>> r.summary["energy_mwh"]["sensor"]               # the summary.json as a dict
    >>> r.rows["sensor_on"]                             # agents.csv as a structured array
    >>> r.to_pandas()                                   # the same rows as a DataFrame

``policy`` is a built-in name (``"adaptive"``, ``"always-on"``, ``"leader-triggered"``) or a
callable ``f(features, info) -> bool`` called for every follower on every tick (``features``:
what the follower knows, see ``ecoswarm.env.OBSERVATION_NAMES``; ``info``: ``agent``,
``adaptive``, the paper's rule's choice, and ``link_alive``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _ecoswarm
from ._ecoswarm import OBSERVATION_LEN, Scenario, Session

__all__ = ["Scenario", "Session", "Run", "load", "run", "reproduce", "bundled_scenarios", "OBSERVATION_LEN"]


def load(path: str, assets_dir: Optional[str] = None) -> Scenario:
    """Loads and checks a scenario file, or a bundled scenario by name (``paper/static``).

    A bad file raises ``ValueError`` naming the file, line, column and field.
    """
    return _ecoswarm.load(str(path), None if assets_dir is None else str(assets_dir))


def bundled_scenarios() -> list:
    """Names of the scenarios bundled with ecoswarm."""
    return list(_ecoswarm.bundled_scenarios())


def _rows(columns) -> np.ndarray:
    """The row columns from the native module as one structured array."""
    arrays = []
    for name, dtype, data in columns:
        if dtype == "U":
            arrays.append((name, np.array(data, dtype="U16")))
        else:
            arrays.append((name, np.frombuffer(data, dtype=np.dtype(dtype))))
    n = len(arrays[0][1]) if arrays else 0
    rows = np.empty(n, dtype=[(name, a.dtype) for name, a in arrays])
    for name, a in arrays:
        rows[name] = a
    return rows


@dataclass
class Run:
    """One finished run."""

    summary: dict
    """``summary.json``, as a dict."""
    rows: np.ndarray
    """``agents.csv``, as a NumPy structured array (``slot_error_m`` is NaN for leaders)."""
    events: list
    """``events.jsonl``, one dict per event."""

    def to_pandas(self):
        """The rows as a pandas DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame.from_records(self.rows)


def _finish(native) -> Run:
    summary, columns, events = native
    return Run(summary=json.loads(summary), rows=_rows(columns), events=[json.loads(line) for line in events.splitlines() if line])


Policy = Union[str, Callable[[np.ndarray, dict], Any]]


def run(scenario: Union[Scenario, str], policy: Optional[Policy] = None, seed: Optional[int] = None) -> Run:
    """Runs ``scenario`` (a ``Scenario`` or a path) to the end of its mission.

    ``policy``: ``None`` for the file's, a built-in name, or a callable (see the module's doc).
    ``seed``: ``None`` for the file's.
    """
    if not isinstance(scenario, Scenario):
        scenario = load(scenario)
    if policy is None or isinstance(policy, str):
        return _finish(_ecoswarm.run_native(scenario, policy, seed))
    if not callable(policy):
        raise TypeError(f"policy must be a name or a callable, not {type(policy).__name__}")
    session = Session(scenario, seed)
    followers = session.followers
    while not session.finished():
        features, adaptive, alive = session.observe()
        obs = np.frombuffer(features, dtype="<f4").reshape(len(followers), OBSERVATION_LEN)
        choices = []
        for k, agent in enumerate(followers):
            info = {"agent": agent, "adaptive": bool(adaptive[k]), "link_alive": bool(alive[k])}
            choices.append(1 if policy(obs[k], info) else 0)
        session.step(choices)
    return _finish(session.results())


def reproduce() -> dict:
    """The paper's six cases (Figure 8) from the bundled scenarios: ``{"cases": [...]}``, each
    case with its sensor energy beside the paper's and the difference in per cent."""
    return json.loads(_ecoswarm.reproduce_native())

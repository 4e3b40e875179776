"""A PettingZoo ``ParallelEnv`` for sensing policies: every follower is an agent that chooses,
each tick, whether its ranging sensor is on.

Observation (float32, ``OBSERVATION_LEN`` values, named in ``OBSERVATION_NAMES``): what the
follower knows in the simulator, nothing of ground truth: its sensor and mode, the leader's
``Dynamic`` declaration, the paper's threat test, the cross-check's verdict, an unseen path
ahead, a mover in range, what the leader's latest broadcast held, the time since it last heard
the leader (s), its battery left (0-1), its velocity (m/s), its slot minus its position (m),
and the ``OBSERVED_OBSTACLES`` nearest obstacles on its map, nearest first (present, nearest
hull point minus its position in m, velocity in m/s; zeros when absent).

Action: ``Discrete(2)``; 1 turns the sensor on (high-conscious), 0 off (low-conscious). A
follower whose leader is silent past the timeout is its own leader and senses whatever it
chooses (``infos[agent]["link_alive"]`` says so), as in the paper's Algorithm 5.

Reward of a follower for a tick, weights as constructor arguments:

    - energy_weight   * sensor energy drawn this tick, mWh (8 W for 0.1 s is 0.22 mWh)
    - contact_weight  * [touching an obstacle or another agent this tick]
    - near_miss_weight * [within safe_distance/2 of an obstacle without touching it]
    - danger_weight   * [within safe_distance of an obstacle with its sensor off]

``infos[agent]["adaptive"]`` is what the paper's rule would choose now (0/1): the baseline, and
choosing it every tick gives exactly the ``policy="adaptive"`` run. An episode is the scenario's
mission (``duration_s``, or until its ``until``); a follower that is lost (battery empty, scripted
loss) is terminated; the rest are truncated at the mission's end.
"""

from __future__ import annotations

import functools
from typing import Optional, Union

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import OBSERVATION_LEN, Scenario, Session, load
from ._ecoswarm import OBSERVED_OBSTACLES, observation_names

OBSERVATION_NAMES = list(observation_names())

__all__ = ["SensingEnv", "OBSERVATION_NAMES", "OBSERVATION_LEN"]


class SensingEnv(ParallelEnv):
    metadata = {"name": "ecoswarm_sensing_v0", "render_modes": []}

    def __init__(
        self,
        scenario: Union[Scenario, str] = "paper/dynamic_s1",
        seed: Optional[int] = None,
        energy_weight: float = 1.0,
        contact_weight: float = 100.0,
        near_miss_weight: float = 1.0,
        danger_weight: float = 1.0,
        max_steps: Optional[int] = None,
    ):
        self.scenario = scenario if isinstance(scenario, Scenario) else load(scenario)
        self.weights = (float(energy_weight), float(contact_weight), float(near_miss_weight), float(danger_weight))
        self.max_steps = max_steps
        self._seed = seed
        self._session = Session(self.scenario, seed)
        self._ids = list(self._session.followers)
        self.possible_agents = [f"follower_{i}" for i in self._ids]
        self.agents = []
        self.render_mode = None
        self._obs = {}
        self._infos = {}

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return spaces.Box(low=-np.inf, high=np.inf, shape=(OBSERVATION_LEN,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return spaces.Discrete(2)

    def _observe(self):
        features, adaptive, alive = self._session.observe()
        obs = np.frombuffer(features, dtype="<f4").reshape(len(self._ids), OBSERVATION_LEN)
        self._obs = {name: obs[k].copy() for k, name in enumerate(self.possible_agents)}
        self._infos = {
            name: {"adaptive": int(adaptive[k]), "link_alive": bool(alive[k])} for k, name in enumerate(self.possible_agents)
        }

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """A new mission; ``seed`` (else the constructor's, else the scenario's) seeds the
        simulator, so equal seeds give equal episodes."""
        if seed is not None:
            self._seed = seed
        self._session = Session(self.scenario, self._seed)
        self._steps = 0
        self.agents = list(self.possible_agents)
        self._observe()
        return dict(self._obs), dict(self._infos)

    def step(self, actions):
        """One tick with each live agent's action (an agent left out: the paper's rule)."""
        live = set(self.agents)
        choices = []
        for name in self.possible_agents:
            if name in live and name in actions and actions[name] is not None:
                choices.append(1 if int(actions[name]) else 0)
            else:
                choices.append(-1)
        sensor_mwh, obstacle, agent, near, danger, lost = self._session.step(choices)
        self._steps += 1
        over = self._session.finished() or (self.max_steps is not None and self._steps >= self.max_steps)
        we, wc, wn, wd = self.weights
        rewards, terminations, truncations = {}, {}, {}
        for k, name in enumerate(self.possible_agents):
            if name not in live:
                continue
            contact = obstacle[k] or agent[k]
            rewards[name] = -(we * sensor_mwh[k] + wc * contact + wn * near[k] + wd * danger[k])
            terminations[name] = bool(lost[k])
            truncations[name] = bool(over and not lost[k])
        if not over:
            self._observe()
        observations = {name: self._obs[name] for name in self.agents}
        infos = {name: dict(self._infos[name]) for name in self.agents}
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        return observations, rewards, terminations, truncations, infos

    def adaptive_actions(self):
        """What the paper's rule would choose now, for every live agent."""
        return {name: self._infos[name]["adaptive"] for name in self.agents}

    def results(self):
        """The episode so far as an ``ecoswarm.Run`` (summary, rows, events)."""
        from . import _finish

        return _finish(self._session.results())

    def close(self):
        pass

"""The Python bindings: loading, runs, rows, the paper's reproduction, and the PettingZoo env."""

import os
import pathlib
import subprocess
import json

import numpy as np
import pytest

import ecoswarm
from ecoswarm.env import OBSERVATION_NAMES, SensingEnv

REPO = pathlib.Path(__file__).resolve().parents[2]
CSV_COLUMNS = ["t_s", "agent", "x_m", "y_m", "heading_rad", "mode", "sensor_on", "energy_mwh", "battery_pct", "slot_error_m"]


@pytest.fixture(scope="module")
def s1():
    return ecoswarm.load("paper/dynamic_s1")


@pytest.fixture(scope="module")
def s1_adaptive(s1):
    return ecoswarm.run(s1, policy="adaptive")


def test_a_bundled_scenario_loads_by_name_and_a_file_by_path(s1):
    assert s1.name == "paper-dynamic-s1" and s1.agents == 3 and s1.duration_s == 450.0
    on_disk = ecoswarm.load(REPO / "scenarios/paper/static.ron")
    assert on_disk.name == "paper-static" and "paper/static" in ecoswarm.bundled_scenarios()


def test_a_bad_file_is_a_value_error_naming_file_line_and_field(tmp_path):
    bad = tmp_path / "bad.ron"
    bad.write_text('Scenario(\n  name: "x",\n  duration_s: "long",\n)')
    with pytest.raises(ValueError) as e:
        ecoswarm.load(bad)
    assert "bad.ron:3:" in str(e.value), str(e.value)


def test_a_run_gives_the_summary_as_a_dict_and_the_rows_as_a_structured_array(s1, s1_adaptive):
    r = s1_adaptive
    assert r.summary["policy"] == "adaptive" and r.summary["collisions"] == 0
    assert list(r.rows.dtype.names) == CSV_COLUMNS
    agents = sorted(set(r.rows["agent"].tolist()))
    assert agents == [1, 2, 3]
    # One row per agent per recorded tick, the last at the mission's end.
    assert len(r.rows) % 3 == 0 and r.rows["t_s"][-1] == pytest.approx(450.0)
    leader = r.rows[r.rows["agent"] == 1]
    assert leader["sensor_on"].all() and np.isnan(leader["slot_error_m"]).all()
    assert set(r.rows["mode"].tolist()) <= {"leader", "low", "high", "self-leader"}
    assert any(e["event"] == "sensor_switched" for e in r.events)
    # The energy in the last rows is the summary's, per agent.
    last = {int(a["agent"]): float(a["energy_mwh"]) for a in r.rows[-3:]}
    for a in r.summary["agents"]:
        assert last[a["id"]] == pytest.approx(a["energy_mwh"]["total"], abs=1e-3)


def test_the_rows_equal_the_cli_csv(s1_adaptive, tmp_path):
    binary = REPO / "target/release/ecoswarm"
    if not binary.exists():
        pytest.skip("the ecoswarm binary is not built (cargo build --release)")
    subprocess.run([binary, "run", "paper/dynamic_s1", "--policy", "adaptive", "--out", tmp_path, "--quiet"], check=True)
    csv = np.genfromtxt(tmp_path / "agents.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert len(csv) == len(s1_adaptive.rows)
    for name in ["t_s", "x_m", "y_m", "energy_mwh", "battery_pct"]:
        np.testing.assert_allclose(s1_adaptive.rows[name], csv[name], rtol=1e-5, atol=1e-3)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary == s1_adaptive.summary


def test_rows_as_a_pandas_dataframe(s1_adaptive):
    pd = pytest.importorskip("pandas")
    df = s1_adaptive.to_pandas()
    assert list(df.columns) == CSV_COLUMNS and len(df) == len(s1_adaptive.rows)
    assert df.groupby("agent")["sensor_on"].mean().loc[1] == 1.0


def test_a_policy_and_a_seed_override_the_files(s1):
    on = ecoswarm.run(s1, policy="always-on", seed=5)
    assert on.summary["policy"] == "always-on" and on.summary["seed"] == 5
    assert on.summary["energy_mwh"]["sensor"] == pytest.approx(3000.0, abs=1.0)
    with pytest.raises(ValueError, match="unknown policy"):
        ecoswarm.run(s1, policy="sometimes")


def test_a_python_callable_choosing_the_papers_rule_is_the_adaptive_run(s1, s1_adaptive):
    r = ecoswarm.run(s1, policy=lambda features, info: info["adaptive"])
    assert r.summary["policy"] == "external"
    assert r.summary["energy_mwh"] == s1_adaptive.summary["energy_mwh"]
    never = ecoswarm.run(s1, policy=lambda features, info: False)
    followers = [a for a in never.summary["agents"] if a["role"] == "follower"]
    assert all(a["sensor_on_s"] == 0.0 for a in followers)


def test_reproduce_gives_every_paper_case_within_five_per_cent():
    r = ecoswarm.reproduce()
    assert r["complete"] and len(r["cases"]) == 6
    for case in r["cases"]:
        assert abs(case["difference_pct"]) < 5.0, case


def test_the_env_passes_pettingzoos_parallel_api_test():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(SensingEnv("paper/dynamic_s1", max_steps=300), num_cycles=400)


def test_the_env_with_the_papers_rule_as_its_actions_gives_the_adaptive_sensor_energy(s1, s1_adaptive):
    env = SensingEnv(s1)
    env.reset()
    steps = 0
    while env.agents:
        env.step(env.adaptive_actions())
        steps += 1
    assert steps == 4500
    sensor = env.results().summary["energy_mwh"]["sensor"]
    assert abs(sensor - s1_adaptive.summary["energy_mwh"]["sensor"]) <= 0.1


def test_the_env_is_deterministic_for_a_seed():
    def episode(seed):
        env = SensingEnv("paper/dynamic_s2", max_steps=600)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(11)
        trace = [np.stack([obs[a] for a in env.possible_agents])]
        rewards = []
        while env.agents:
            actions = {a: int(rng.integers(2)) for a in env.agents}
            obs, rew, term, trunc, infos = env.step(actions)
            if env.agents:
                trace.append(np.stack([obs[a] for a in env.agents]))
            rewards.append([rew[a] for a in sorted(rew)])
        return np.concatenate(trace), np.array(rewards)

    (o1, r1), (o2, r2) = episode(3), episode(3)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    assert r1.sum() < 0.0


def test_observations_and_rewards_mean_what_the_docs_say():
    assert len(OBSERVATION_NAMES) == ecoswarm.OBSERVATION_LEN
    env = SensingEnv("paper/dynamic_s1", energy_weight=2.0)
    obs, infos = env.reset()
    a = env.possible_agents[0]
    assert obs[a][OBSERVATION_NAMES.index("battery")] == pytest.approx(1.0, abs=1e-3)
    assert infos[a] == {"adaptive": 0, "link_alive": True}
    # Sensor on costs its energy: 8 W for one 0.1 s tick is 0.222 mWh, weighted 2.
    _, rew, _, _, _ = env.step({name: 1 for name in env.agents})
    assert rew[a] == pytest.approx(-2.0 * 8.0 * 0.1 / 3.6, rel=1e-6)
    obs, rew, _, _, _ = env.step({name: 0 for name in env.agents})
    assert rew[a] == 0.0 and obs[a][OBSERVATION_NAMES.index("sensor_on")] == 0.0

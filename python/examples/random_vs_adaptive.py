"""A random sensing policy, the paper's rule and always-on, through the PettingZoo environment,
on the paper's S1-S3; then the environment's speed on a 3-agent and a 100-follower scenario.

    python python/examples/random_vs_adaptive.py [--p-on 0.1] [--seed 1]
"""

import argparse
import time

import numpy as np

import ecoswarm
from ecoswarm.env import SensingEnv


def episode(env, choose, seed):
    """Runs one episode; returns the summary, the summed reward and steps per second."""
    obs, infos = env.reset(seed=seed)
    total, steps = 0.0, 0
    start = time.perf_counter()
    while env.agents:
        obs, rewards, _, _, infos = env.step(choose(env, obs, infos))
        total += sum(rewards.values())
        steps += 1
    elapsed = time.perf_counter() - start
    return env.results().summary, total, steps / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--p-on", type=float, default=0.1, help="the random policy's chance of sensing each tick")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    policies = {
        f"random p={args.p_on}": lambda env, obs, infos: {a: int(rng.random() < args.p_on) for a in env.agents},
        "paper's rule": lambda env, obs, infos: env.adaptive_actions(),
        "always-on": lambda env, obs, infos: {a: 1 for a in env.agents},
    }
    print(f"{'case':<12} {'policy':<16} {'sensor mWh':>10} {'contacts':>8} {'near':>5} {'danger off s':>12} {'reward':>10} {'steps/s':>8}")
    for case in ["dynamic_s1", "dynamic_s2", "dynamic_s3"]:
        env = SensingEnv(f"paper/{case}")
        for name, choose in policies.items():
            s, reward, rate = episode(env, choose, args.seed)
            print(
                f"{case:<12} {name:<16} {s['energy_mwh']['sensor']:>10.1f} {s['collisions']:>8} {s['near_misses']:>5}"
                f" {s['danger_sensor_off_s']:>12.1f} {reward:>10.1f} {rate:>8.0f}"
            )
    print()
    print(f"{'scenario':<20} {'followers':>9} {'env steps/s':>11} {'native ticks/s':>14} {'env / native':>12}")
    for name in ["paper/dynamic_s1", "scale/tree_100"]:
        scenario = ecoswarm.load(name)
        env = SensingEnv(scenario)
        _, _, rate = episode(env, lambda env, obs, infos: env.adaptive_actions(), args.seed)
        start = time.perf_counter()
        ecoswarm.run(scenario, policy="adaptive", seed=args.seed)
        native = scenario.duration_s / scenario.dt_s / (time.perf_counter() - start)
        print(f"{name:<20} {len(env.possible_agents):>9} {rate:>11.0f} {native:>14.0f} {rate / native:>12.2f}")


if __name__ == "__main__":
    main()

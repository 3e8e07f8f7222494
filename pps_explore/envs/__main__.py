"""Step each paper environment with random actions and print its raw throughput.

``python -m pps_explore.envs [--steps N] [--seed S]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from pps_explore.envs.registration import ALIASES, register_envs


def main(argv: list[str] | None = None) -> None:
    """Run the demo."""
    parser = argparse.ArgumentParser(prog="python -m pps_explore.envs", description=__doc__)
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per env")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error(f"--steps must be a positive integer, got {args.steps}")
    register_envs()
    print(f"{'env':<34} {'steps/s':>10} {'episodes':>9} {'mean return':>12}")
    for env_id in ALIASES.values():
        env = gym.make(env_id)
        env.reset(seed=args.seed)
        rng = np.random.default_rng(args.seed)
        actions = rng.uniform(-1, 1, (args.steps, *env.action_space.shape)).astype(np.float32)
        env.step(actions[0])  # compile the jitted step outside the timed loop
        env.reset(seed=args.seed)
        returns, ret = [], 0.0
        start = time.perf_counter()
        for a in actions:
            _, reward, terminated, truncated, _ = env.step(a)
            ret += reward
            if terminated or truncated:
                returns.append(ret)
                ret = 0.0
                env.reset()
        elapsed = time.perf_counter() - start
        mean = f"{np.mean(returns):.2f}" if returns else "n/a"
        print(f"{env_id:<34} {args.steps / elapsed:>10.0f} {len(returns):>9} {mean:>12}")


if __name__ == "__main__":
    main()

"""The environment's robustness benchmark: random-action episodes, every one checked.

    .venv/bin/python scripts/random_episodes.py [EPISODES] [--noise FRACTION] [--seed N]

Runs EPISODES (default 1000) episodes of 5 s with uniformly random actions from a ball at
rest anywhere on the beam (bbmujoco.envs.episodes) and prints the summary; exits 1 if an
observation was not finite or outside the observation space, or a ball off the beam did
not end its episode with terminated. tests/test_env.py runs the same on a few episodes.
"""

import argparse
import sys

from bbmujoco.envs.episodes import random_episodes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("episodes", nargs="?", type=int, default=1000)
    parser.add_argument("--noise", type=float, default=0.01, help="motor noise fraction")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    summary = random_episodes(args.episodes, seed=args.seed, noise=args.noise)
    print(summary)
    rate = summary.steps / summary.seconds
    print(f"{summary.steps} steps in {summary.seconds:.1f} s ({rate:.0f} env steps/s); "
          f"terminated {summary.terminated}, truncated {summary.truncated}; "
          f"{'clean' if summary.clean else 'NOT CLEAN'}")
    return 0 if summary.clean else 1


if __name__ == "__main__":
    sys.exit(main())

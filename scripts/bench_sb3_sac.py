"""Stable-Baselines3's SAC at SB3's defaults (the settings `aeirl bench sac` runs), timed the same way:
env steps per second with one gradient step each, after the 10k random warm-up steps.

    python scripts/bench_sb3_sac.py --env Hopper-v5 --steps 5000 --threads 1

Needs stable-baselines3 and gymnasium[mujoco] (pinned in docs/benchmarks.md); prints one table row.
"""

import argparse
import time

import gymnasium as gym
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback


class WarmUpClock(BaseCallback):
    """Notes the time when the warm-up ends and the first update is due."""

    def __init__(self, warm):
        super().__init__()
        self.warm = warm
        self.at_warm = None

    def _on_step(self):
        if self.at_warm is None and self.num_timesteps >= self.warm:
            self.at_warm = time.perf_counter()
        return True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--hidden", default="256,256")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    warm = 10_000
    hidden = [int(h) for h in args.hidden.split(",")]
    model = SAC(
        "MlpPolicy",
        gym.make(args.env),
        learning_starts=warm,
        policy_kwargs={"net_arch": hidden},
        device="cpu",
        seed=0,
        verbose=0,
    )
    clock = WarmUpClock(warm)
    model.learn(total_timesteps=warm + args.steps, callback=clock)
    elapsed = time.perf_counter() - clock.at_warm
    print(
        f"| SB3 {args.env} | {'-'.join(map(str, hidden))} | {args.threads} thread(s) "
        f"| {args.steps / elapsed:.0f} env steps/s | {elapsed / args.steps * 1e3:.2f} ms per step |"
    )


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Write Gymnasium MuJoCo v5 parity fixtures for the Rust test suite.

This script is run by hand (never by CI). For each of the tasks

    Hopper-v5, Walker2d-v5, HalfCheetah-v5, Swimmer-v5, Ant-v5,
    Humanoid-v5, InvertedPendulum-v5

it rolls out a few short episodes in the reference Python implementation
(Gymnasium 1.4.0 on MuJoCo 3.17.0) with seeded random actions, and writes
one file ``<out>/<EnvId>.npz`` (``np.savez_compressed``) that a Rust test
replays: it restores the recorded initial state, applies the recorded
actions, and compares observations, rewards and termination flags.

Requirements (exact versions are checked at start-up; the ``mujoco`` extra
pulls in imageio/packaging, which gymnasium.envs.mujoco imports):

    pip install "gymnasium[mujoco]==1.4.0" mujoco==3.17.0 numpy

Usage (from the repository root):

    python3 scripts/make_parity_fixtures.py [--out tests/fixtures/gymnasium]

File layout (i = episode index 0..n_episodes-1; all arrays C-contiguous,
little-endian):

    n_episodes          int64   ()             number of episodes
    ep{i}_kwargs_json   uint8   (k,)           UTF-8 JSON of the gym.make kwargs
    ep{i}_seed          int64   ()             seed passed to env.reset / action_space.seed
    ep{i}_qpos0         float64 (nq,)          env.unwrapped.data.qpos right after reset
    ep{i}_qvel0         float64 (nv,)          env.unwrapped.data.qvel right after reset
    ep{i}_obs0          float64 (obs_dim,)     observation returned by reset
    ep{i}_actions       float32 (T, act_dim)   action_space.sample() actions
    ep{i}_obs           float64 (T, obs_dim)   observation returned by each step
    ep{i}_rewards       float64 (T,)           reward returned by each step
    ep{i}_terminated    bool    (T,)           terminated flag of each step
    ep{i}_truncated     bool    (T,)           truncated flag of each step

Episodes (300 steps at most each):
  0 (seed 0), default kwargs: stops at the first terminated/truncated step.
  1 (seed 1), default kwargs: runs 300 steps, stepping on past termination (the flags are recorded as
    returned), so every task has long stretches of dynamics and of termination checks.
  2 (seed 2): 300 steps with a non-default kwarg: ``terminate_when_unhealthy=False`` for the tasks that
    have it, otherwise a task-specific option (see EPISODE2_KWARGS). InvertedPendulum-v5 has no
    ``terminate_when_unhealthy`` kwarg in 1.4.0, so its episode 2 uses default kwargs and steps past
    termination like episode 1.
  3 (seed 3), default kwargs: like episode 0.
If the Humanoid file exceeds ~1.5 MB, its episode 3 is dropped.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import sys
import warnings

REQUIRED_GYMNASIUM = "1.4.0"
REQUIRED_MUJOCO = "3.17.0"
PIP_CMD = 'pip install "gymnasium[mujoco]==1.4.0" mujoco==3.17.0 numpy'

try:
    import numpy as np
    import gymnasium as gym
    import mujoco
except ImportError as exc:  # pragma: no cover - manual script
    sys.exit(f"error: missing dependency ({exc}). Install with:\n    {PIP_CMD}")

TASKS = [
    "Hopper-v5",
    "Walker2d-v5",
    "HalfCheetah-v5",
    "Swimmer-v5",
    "Ant-v5",
    "Humanoid-v5",
    "InvertedPendulum-v5",
]

MAX_STEPS = 300
HUMANOID_MAX_BYTES = 1_500_000

# Episode 2 kwargs for tasks without `terminate_when_unhealthy`.
EPISODE2_KWARGS = {
    "HalfCheetah-v5": {"reset_noise_scale": 0.2},
    "Swimmer-v5": {"ctrl_cost_weight": 0.001},
}
# Extra episode 2 kwargs on top of terminate_when_unhealthy=False.
EPISODE2_EXTRA = {
    "Ant-v5": {"include_cfrc_ext_in_observation": True},
}


def check_versions() -> None:
    bad = []
    if gym.__version__ != REQUIRED_GYMNASIUM:
        bad.append(f"gymnasium {gym.__version__} (need {REQUIRED_GYMNASIUM})")
    if mujoco.__version__ != REQUIRED_MUJOCO:
        bad.append(f"mujoco {mujoco.__version__} (need {REQUIRED_MUJOCO})")
    if bad:
        sys.exit(
            "error: wrong package versions: "
            + ", ".join(bad)
            + f"\nThe fixtures must come from the pinned versions. Install with:\n    {PIP_CMD}"
        )


def env_accepts_kwarg(env_id: str, name: str) -> bool:
    """Whether the env class's __init__ takes `name` explicitly."""
    entry = gym.spec(env_id).entry_point
    if callable(entry):
        cls = entry
    else:
        mod_name, attr = entry.split(":")
        mod = __import__(mod_name, fromlist=[attr])
        cls = getattr(mod, attr)
    return name in inspect.signature(cls.__init__).parameters


def episode_plan(env_id: str) -> list[tuple[dict, int, bool]]:
    """List of (kwargs, seed, stop_on_done) for each episode."""
    plan = [({}, 0, True), ({}, 1, False)]
    if env_accepts_kwarg(env_id, "terminate_when_unhealthy"):
        kw = {"terminate_when_unhealthy": False}
        kw.update(EPISODE2_EXTRA.get(env_id, {}))
    else:
        kw = dict(EPISODE2_KWARGS.get(env_id, {}))
        if not kw:
            print(
                f"  note: {env_id} has no terminate_when_unhealthy kwarg; "
                "episode 2 uses default kwargs and steps 300 times ignoring termination"
            )
    plan.append((kw, 2, False))
    plan.append(({}, 3, True))
    return plan


def f64(x) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64)).astype("<f8", copy=False)


def rollout(env_id: str, kwargs: dict, seed: int, stop_on_done: bool) -> dict:
    env = gym.make(env_id, **kwargs)
    try:
        obs0, _ = env.reset(seed=seed)
        data = env.unwrapped.data
        qpos0 = f64(data.qpos.copy())
        qvel0 = f64(data.qvel.copy())
        env.action_space.seed(seed)

        actions, obs, rewards, terms, truncs = [], [], [], [], []
        for _ in range(MAX_STEPS):
            a = env.action_space.sample()
            o, r, term, trunc, _ = env.step(a)
            actions.append(np.asarray(a, dtype=np.float32))
            obs.append(f64(o))
            rewards.append(float(r))
            terms.append(bool(term))
            truncs.append(bool(trunc))
            if stop_on_done and (term or trunc):
                break

        return {
            "kwargs_json": np.frombuffer(
                json.dumps(kwargs).encode("utf-8"), dtype=np.uint8
            ).copy(),
            "seed": np.array(seed, dtype="<i8"),
            "qpos0": qpos0,
            "qvel0": qvel0,
            "obs0": f64(obs0),
            "actions": np.ascontiguousarray(np.stack(actions), dtype="<f4"),
            "obs": np.ascontiguousarray(np.stack(obs), dtype="<f8"),
            "rewards": np.ascontiguousarray(np.array(rewards), dtype="<f8"),
            "terminated": np.ascontiguousarray(np.array(terms, dtype=np.bool_)),
            "truncated": np.ascontiguousarray(np.array(truncs, dtype=np.bool_)),
        }
    finally:
        env.close()


def save(path: str, episodes: list[dict]) -> int:
    arrays = {"n_episodes": np.array(len(episodes), dtype="<i8")}
    for i, ep in enumerate(episodes):
        for k, v in ep.items():
            arrays[f"ep{i}_{k}"] = v
    np.savez_compressed(path, **arrays)
    return os.path.getsize(path)


def env_info(env_id: str) -> dict:
    env = gym.make(env_id)
    try:
        u = env.unwrapped
        return {
            "nq": int(u.model.nq),
            "nv": int(u.model.nv),
            "obs_dim": int(env.observation_space.shape[0]),
            "act_dim": int(env.action_space.shape[0]),
            "act_low": [float(x) for x in np.asarray(env.action_space.low, np.float64)],
            "act_high": [float(x) for x in np.asarray(env.action_space.high, np.float64)],
            "frame_skip": int(u.frame_skip),
            "timestep": float(u.model.opt.timestep),
        }
    finally:
        env.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tests/fixtures/gymnasium", help="output directory")
    args = ap.parse_args()

    check_versions()
    warnings.simplefilter("default")
    # MuJoCo's default warning handler also appends to ./MUJOCO_LOG.TXT; print instead.
    mujoco.set_mju_user_warning(lambda msg: print(f"  mujoco warning: {msg.strip()}", file=sys.stderr))
    os.makedirs(args.out, exist_ok=True)
    print(f"gymnasium {gym.__version__}, mujoco {mujoco.__version__}, numpy {np.__version__}")

    for env_id in TASKS:
        print(f"{env_id}:")
        info = env_info(env_id)
        print("  " + json.dumps(info))
        episodes = [rollout(env_id, kw, seed, stop) for kw, seed, stop in episode_plan(env_id)]
        path = os.path.join(args.out, f"{env_id}.npz")
        size = save(path, episodes)
        if env_id == "Humanoid-v5" and size > HUMANOID_MAX_BYTES:
            print(f"  {size} bytes > {HUMANOID_MAX_BYTES}: dropping episode 3")
            episodes = episodes[:3]
            size = save(path, episodes)
        for i, ep in enumerate(episodes):
            print(
                f"  ep{i}: kwargs={bytes(ep['kwargs_json']).decode()} seed={int(ep['seed'])} "
                f"T={len(ep['rewards'])} terminated_any={bool(ep['terminated'].any())} "
                f"truncated_any={bool(ep['truncated'].any())}"
            )
        print(f"  wrote {path} ({size} bytes)")


if __name__ == "__main__":
    main()

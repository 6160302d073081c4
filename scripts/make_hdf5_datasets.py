#!/usr/bin/env python3
"""Write HDF5 demonstrations the way the Python ecosystem does, for aeirl's format tests.

    python3 scripts/make_hdf5_datasets.py ENV_ID OUT_DIR [EPISODES] [SEED]

- OUT_DIR/minari/test/<task>/random-v0/: a Minari dataset made by minari's own DataCollector on the
  Gymnasium task (random actions, episode i reset with SEED + i);
- OUT_DIR/d4rl.hdf5: the same transitions in D4RL's flat layout, written by h5py;
- OUT_DIR/expected.npz: what h5py reads back from the Minari file, concatenated over its episodes in
  id order (observations, next_observations, actions, rewards, terminals, timeouts);
- OUT_DIR/bad-layout.hdf5 and OUT_DIR/bad-rows.hdf5: valid HDF5 files that are not demonstrations.

Requirements (the tests install them in a venv): minari[hdf5]==0.5.3, gymnasium[mujoco]==1.2.0,
h5py==3.12.1, numpy==2.2.6.
"""
import os
import sys

import numpy as np

env_id, out = sys.argv[1], sys.argv[2]
episodes = int(sys.argv[3]) if len(sys.argv) > 3 else 5
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
os.makedirs(out, exist_ok=True)
os.environ["MINARI_DATASETS_PATH"] = os.path.join(out, "minari")

import gymnasium as gym  # noqa: E402
import h5py  # noqa: E402
import minari  # noqa: E402
from minari import DataCollector  # noqa: E402

task = env_id.split("-")[0].lower()
env = DataCollector(gym.make(env_id))
env.action_space.seed(seed)
for i in range(episodes):
    env.reset(seed=seed + i)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        done = terminated or truncated
dataset_id = f"test/{task}/random-v0"
env.create_dataset(dataset_id=dataset_id, algorithm_name="random", author="aeirl tests")
env.close()

main = os.path.join(out, "minari", dataset_id, "data", "main_data.hdf5")
cols = {k: [] for k in ["observations", "next_observations", "actions", "rewards", "terminals", "timeouts"]}
with h5py.File(main, "r") as f:
    names = sorted((k for k in f.keys() if k.startswith("episode_")), key=lambda k: int(k.split("_")[1]))
    for name in names:
        g = f[name]
        obs = np.asarray(g["observations"])
        cols["observations"].append(obs[:-1])
        cols["next_observations"].append(obs[1:])
        cols["actions"].append(np.asarray(g["actions"]))
        cols["rewards"].append(np.asarray(g["rewards"]))
        cols["terminals"].append(np.asarray(g["terminations"]))
        cols["timeouts"].append(np.asarray(g["truncations"]))
expected = {k: np.concatenate(v) for k, v in cols.items()}
np.savez(os.path.join(out, "expected.npz"), **expected)

with h5py.File(os.path.join(out, "d4rl.hdf5"), "w") as f:
    for k in ["observations", "actions", "rewards", "terminals", "timeouts"]:
        f.create_dataset(k, data=expected[k])
with h5py.File(os.path.join(out, "bad-layout.hdf5"), "w") as f:
    f.create_dataset("foo", data=np.zeros(3))
with h5py.File(os.path.join(out, "bad-rows.hdf5"), "w") as f:
    for k in ["observations", "actions", "rewards", "terminals", "timeouts"]:
        f.create_dataset(k, data=expected[k][:-1] if k == "rewards" else expected[k])
print(main)

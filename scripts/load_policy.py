#!/usr/bin/env python3
"""Load a policy written by `aeirl export` and act with it, with numpy alone.

    from load_policy import load_policy
    act = load_policy("policy.safetensors")
    action = act(observation)            # (obs_dim,) or (n, obs_dim) -> the policy's mode

The actions are the ones `aeirl` takes when it evaluates the policy: observations normalised by the
training statistics (float64, then float32, clipped to +-obs_clip), the mean network (tanh between
layers), clipped to the task's action bounds; for SAC's squashed Gaussian (format
aeirl-squashed-mlp/1), ReLU between layers and the mean squashed by tanh onto the action box. As a command, it prints the actions of the
observations in a .npy file:

    python3 scripts/load_policy.py policy.safetensors observations.npy
"""
import json
import struct
import sys

import numpy as np

DTYPES = {"F32": np.float32, "F64": np.float64}


def read_safetensors(path):
    """The arrays (name -> numpy array) and the metadata of a safetensors file."""
    with open(path, "rb") as f:
        (n,) = struct.unpack("<Q", f.read(8))
        header = json.loads(f.read(n))
        data = f.read()
    meta = header.pop("__metadata__", {})
    arrays = {}
    for name, info in header.items():
        start, end = info["data_offsets"]
        dtype = np.dtype(DTYPES[info["dtype"]]).newbyteorder("<")
        arrays[name] = np.frombuffer(data[start:end], dtype=dtype).reshape(info["shape"])
    return arrays, meta


FORMATS = ("aeirl-gaussian-mlp/1", "aeirl-squashed-mlp/1")
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda h: np.maximum(h, 0.0)}


def load_policy(path):
    """A function from observations to the policy's actions."""
    a, meta = read_safetensors(path)
    if meta.get("format") not in FORMATS:
        raise ValueError(f"{path}: not an aeirl policy (format {meta.get('format')!r})")
    layers = int(meta["layers"])
    clip = float(meta["obs_clip"])
    between = ACTIVATIONS[meta.get("activation", "tanh")]
    squashed = meta.get("squash") == "tanh"
    low, high = a["action_low"], a["action_high"]

    def act(obs):
        x = np.asarray(obs, dtype=np.float32)
        x = ((x.astype(np.float64) - a["obs_mean"]) * a["obs_scale"]).astype(np.float32)
        h = np.clip(x, -clip, clip)
        for i in range(layers):
            h = h @ a[f"mean.{i}.weight"] + a[f"mean.{i}.bias"]
            if i < layers - 1:
                h = between(h)
        if squashed:
            # SAC's squashed Gaussian: tanh of the mean, onto the action box.
            centre, half = (low + high) / 2, (high - low) / 2
            return (centre + half * np.tanh(h)).astype(np.float32)
        return np.clip(h, low, high)

    return act


if __name__ == "__main__":
    act = load_policy(sys.argv[1])
    print(json.dumps(act(np.load(sys.argv[2])).tolist()))

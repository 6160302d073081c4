#!/usr/bin/env python3
"""Load a learned reward written by `aeirl export --reward RUN` and score transitions, numpy alone.

    from load_reward import load_reward
    reward = load_reward("reward.safetensors")
    r = reward(obs, act, next_obs, terminated)   # (n, obs_dim), (n, act_dim), (n, obs_dim), (n,) -> (n,)

The rewards are the ones `aeirl` gives (`RewardModel::reward`, format aeirl-reward/1): observations
normalised by the training statistics ((x - mean) / std in float64, then float32), the row the model
reads (`input`: [obs, act], [obs, next obs] or [obs]; actions raw), the score network (tanh between
layers, linear at the end; float32) and the divergence's reward form. `act` may be None for a
state-only reward, `next_obs` for one that reads neither next observations nor shaping, and
`terminated` defaults to no terminations. As a command, it prints the rewards of the transitions in
a dataset file (.npz with observations, actions, next_observations and terminals):

    python3 scripts/load_reward.py reward.safetensors transitions.npz
"""
import json
import sys

import numpy as np

from load_policy import read_safetensors


def mlp(a, meta, prefix, x):
    """A tanh MLP with a linear output: `{prefix}.{i}.weight` (in, out), `{prefix}.{i}.bias`."""
    layers = int(meta[f"{prefix}.layers"])
    h = x
    for i in range(layers):
        h = (h @ a[f"{prefix}.{i}.weight"] + a[f"{prefix}.{i}.bias"]).astype(np.float32)
        if i < layers - 1:
            h = np.tanh(h)
    return h


def softplus(x):
    return np.logaddexp(np.float32(0), x).astype(np.float32)


FORMS = {
    "inverse": lambda h, m: np.float32(1) / (np.float32(1) + h),
    "exp-js": lambda h, m: -np.maximum(np.log1p(-np.exp(-h)), np.float32(np.log(float(m["floor"])))),
    "softplus-neg": lambda h, m: softplus(-h),
    "softplus": lambda h, m: softplus(h),
    "identity": lambda h, m: h,
    "fairl": lambda h, m: -(np.exp(h) * h),
}


def load_reward(path):
    """A function from transitions to the learned reward."""
    a, meta = read_safetensors(path)
    if meta.get("format") != "aeirl-reward/1":
        raise ValueError(f"{path}: not an aeirl reward (format {meta.get('format')!r})")
    kind, network, form = meta["input"], meta["network"], meta["form"]
    if form not in FORMS:
        raise ValueError(f"{path}: unknown reward form {form!r}")
    scale = 1.0 / a["obs_std"]

    def normalise(x):
        return ((np.asarray(x, np.float32).astype(np.float64) - a["obs_mean"]) * scale).astype(np.float32)

    def reward(obs, act=None, next_obs=None, terminated=None):
        obs = np.atleast_2d(np.asarray(obs, np.float32))
        n = obs.shape[0]
        o = normalise(obs)
        if kind == "state-action":
            act = np.asarray(act, np.float32).reshape(n, -1)
            x, raw = np.hstack([o, act]), np.hstack([obs, act])
        elif kind == "state-next-state":
            nxt = np.atleast_2d(np.asarray(next_obs, np.float32))
            x, raw = np.hstack([o, normalise(nxt)]), np.hstack([obs, nxt])
        else:
            x, raw = o, obs
        if meta["score"] == "reconstruction-error":
            target = {
                "raw": raw,
                "input": x,
                "expert-std": ((raw.astype(np.float64) - a["expert_mean"]) / a["expert_std"]).astype(np.float32),
            }[meta["target"]]
            if network == "vae":
                latent = int(meta["latent"])
                out = mlp(a, meta, "decoder", mlp(a, meta, "encoder", x)[:, :latent])
            else:
                out = mlp(a, meta, "net", x)
            sq = np.square(out - target)
            h = sq.sum(axis=1) if meta["reduction"] == "sum" else sq.mean(axis=1)
        else:
            h = mlp(a, meta, "g", x)[:, 0]
            if "potential.layers" in meta:
                gamma = np.float32(float(meta["gamma"]))
                live = np.float32(1) - (np.zeros(n, np.float32) if terminated is None else np.asarray(terminated, np.float32))
                now = mlp(a, meta, "potential", o)[:, 0]
                nxt = mlp(a, meta, "potential", normalise(np.atleast_2d(next_obs)))[:, 0]
                h = h + (nxt * live) * gamma - now
        return FORMS[form](h.astype(np.float32), meta).astype(np.float32)

    return reward


if __name__ == "__main__":
    reward = load_reward(sys.argv[1])
    d = np.load(sys.argv[2])
    act = d["actions"] if "actions" in d else None
    r = reward(d["observations"], act, d["next_observations"], d["terminals"])
    print(json.dumps(r.tolist()))

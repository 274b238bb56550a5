"""Train the ``learned`` strategy's camera controller with Stable-Baselines3 PPO in
``glowsim/CameraControl-v0`` and ship it (docs/learned-control.md).

    python benchmarks/rl/train_policy.py --timesteps 40000 --out assets/models/policy.pt

Training scenes are generated family members (``--source``, default ``general,lamp,dim``: the
COCO-like general family and the lamp-lit and dim-room training variants), never the benchmark's
(``scenes/tabletop_backlit.xml``, ``scenes/suite/``: refused). The pool of views is fixed by
``--scenes``, ``--views`` and ``--seed`` and rendered once through the render cache. After
training, the deterministic policy and the camera's defaults are compared on a held-out pool
(the same families, ``--seed`` + 1), and the actor is written with its manifest entry (command,
data, sha256, wall time, that comparison).
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))   # sb3_policy, beside this script


def evaluate(world, policy, episodes: int, seed: int, budget: int, **env_kw):
    """Mean correct detections at the last frame of ``episodes`` episodes (views 0, 1, … of the
    pool, every episode seeded): the policy's and the defaults' (zero moves), and frame 0's."""
    from glowsim.gym.env import CameraControlEnv
    from glowsim.strategies.learned import observe_frames  # noqa: F401  (the env's own)

    env = CameraControlEnv(world=world, budget=budget, **env_kw)
    n = min(int(episodes), len(world.source))
    last_policy, last_default, first = [], [], []
    for k in range(n):
        for use_policy in (True, False):
            obs, info = env.reset(seed=seed + k, options={"view": k})
            if use_policy:
                first.append(info["correct"])
            done = False
            while not done:
                a = (policy.act(torch.from_numpy(obs["frame"]), obs["options"]) if use_policy
                     else np.zeros(env.action_space.shape))
                obs, _, done, _, info = env.step(a)
            (last_policy if use_policy else last_default).append(info["correct"])
    return {"views": n, "first_frame": float(np.mean(first)),
            "last_frame_policy": float(np.mean(last_policy)),
            "last_frame_defaults": float(np.mean(last_default))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", default="general,lamp,dim")
    ap.add_argument("--scenes", type=int, default=10, help="members per family variant")
    ap.add_argument("--views", type=int, default=4, help="views per member")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timesteps", type=int, default=40_000)
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--n-steps", type=int, default=72, help="PPO rollout steps per environment")
    ap.add_argument("--batch-size", type=int, default=144)
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--gamma", type=float, default=0.9)
    ap.add_argument("--hidden", type=int, default=128)
    ap.add_argument("--eval-views", type=int, default=30)
    ap.add_argument("--out", type=Path, default=Path("out/rl/policy.pt"))
    args = ap.parse_args(argv)

    torch.set_num_threads(1)
    from stable_baselines3 import PPO

    from glowsim.gym.env import BUDGET, World
    from sb3_policy import SB3VecEnv, export_policy, policy_config, policy_kwargs, to_policy_net
    from glowsim.gym.sources import FamilySource

    variants = tuple(s.strip() for s in args.source.split(","))
    source = FamilySource(variants, scenes=args.scenes, views=args.views, seed=args.seed)
    if source.benchmark:
        print("refused: the source holds the benchmark's scenes", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    world = World(source, "ci")
    source.render_all()
    render_s = time.perf_counter() - t0
    print(f"pool: {source.description}: {len(source)} views, rendered/read in {render_s:.0f} s",
          flush=True)

    venv = SB3VecEnv(args.envs, world)
    venv.seed(args.seed)
    model = PPO("MultiInputPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size,
                n_epochs=args.epochs, learning_rate=args.lr, gamma=args.gamma, gae_lambda=0.95,
                ent_coef=0.0, clip_range=0.2, seed=args.seed, device="cpu", verbose=0,
                policy_kwargs=policy_kwargs(args.hidden))

    from stable_baselines3.common.callbacks import BaseCallback

    class Log(BaseCallback):
        def __init__(self):
            super().__init__()
            self.t = time.perf_counter()
            self.last = []

        def _on_step(self) -> bool:
            for info, done in zip(self.locals["infos"], self.locals["dones"]):
                if done:
                    self.last.append(info["correct"])
            return True

        def _on_rollout_end(self) -> None:
            if self.last:
                print(f"steps {self.num_timesteps:6d}  {time.perf_counter() - self.t:6.0f} s  "
                      f"episodes {len(self.last):4d}  last-frame correct "
                      f"{np.mean(self.last):.3f}", flush=True)
            self.last = []

    t1 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=Log())
    train_s = time.perf_counter() - t1
    print(f"trained {args.timesteps} steps in {train_s:.0f} s", flush=True)

    config = policy_config(venv.envs[0], args.hidden)
    net = to_policy_net(model, config)
    held = FamilySource(variants, scenes=max(1, args.eval_views // (len(variants) * 2) + 1),
                        views=2, seed=args.seed + 1)
    t2 = time.perf_counter()
    ev = evaluate(World(held, "ci", components=world_components(world)), net, args.eval_views,
                  10_000, BUDGET)
    eval_s = time.perf_counter() - t2
    print("held-out:", json.dumps(ev), f"({eval_s:.0f} s)", flush=True)

    from glowsim.perception.data import camera_digest
    from glowsim.perception.weights import default_path, sha256_file

    command = "python benchmarks/rl/train_policy.py " + " ".join(shlex.quote(a) for a in
                                                                 (argv or sys.argv[1:]))
    entry = {"command": command.strip(),
             "data": {"source": source.description, "views": len(source),
                      "variants": list(variants), "family_seeds_from": source.refs[0].label,
                      "resolution": [320, 240], "spp": 16, "protocol": "ci (paper7, scoring)",
                      # what made the frames and the reward: retrain when either changes
                      "camera_config": camera_digest("d435"),
                      "reward_detector_sha256": sha256_file(default_path("detector"))},
             "training": {"algorithm": "stable-baselines3 PPO", "timesteps": args.timesteps,
                          "envs": args.envs, "n_steps": args.n_steps,
                          "batch_size": args.batch_size, "epochs": args.epochs, "lr": args.lr,
                          "gamma": args.gamma, "seed": args.seed, "threads": 1,
                          "render_seconds": round(render_s, 1),
                          "train_seconds": round(train_s, 1)},
             "held_out": {**ev, "source": held.description}}
    full = export_policy(model, config, args.out, entry)
    print(f"wrote {args.out} sha256 {full['sha256'][:16]}", flush=True)
    return 0


def world_components(world):
    """The training world's camera and perception, for another world (no second load)."""
    from types import SimpleNamespace

    return SimpleNamespace(camera=world.camera, perception=world.perception)


if __name__ == "__main__":
    raise SystemExit(main())

"""Train your own explorer: SuperSuit + sb3-contrib MaskablePPO on bamax's image observation (agent-centred).

One policy drives every agent (parameter sharing: SuperSuit makes each agent one slot of
a vector env), actions are masked to the open sides, and the result is scored on
held-out mazes next to random moves, ``nearest-frontier`` and ``bamax`` on the very same
mazes and starts. docs/train-your-own.md walks through it.

    pip install -e '.[sb3]'
    python examples/sb3_maskable_ppo.py --total-timesteps 200000 --out runs/ppo6

writes ``runs/ppo6/model.zip`` and ``runs/ppo6/results.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Config:
    size: int = 6
    """grid side: the maze is size x size hexagonal cells"""
    agents: int = 2
    """agents per maze (all driven by the one shared policy)"""
    total_timesteps: int = 200_000
    """agent-steps of experience (every agent's step counts once)"""
    obs_type: str = "ego"
    """what the policy sees: "ego" (the image map centred on the agent) or "image" (the map as is)"""
    num_envs: int = 16
    """maze copies stepped together (each gives `agents` vector slots)"""
    n_steps: int = 64
    """steps per slot between policy updates (rollout = n_steps * num_envs * agents)"""
    batch_size: int = 256
    """minibatch size of each gradient step"""
    n_epochs: int = 10
    """passes over each rollout"""
    learning_rate: float = 3e-4
    """Adam learning rate"""
    gamma: float = 0.97
    """discount: below 1 so that exploring a cell sooner is worth more"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    ent_coef: float = 0.01
    """entropy bonus (keeps the policy trying other open sides)"""
    cnn: bool = False
    """put bamax.envs.sb3's small grid CNN in front of the MLPs (default: flatten the observation)"""
    net_arch: tuple[int, ...] = (256, 256)
    """hidden layers of the policy and value MLPs (on the flattened observation)"""
    seed: int = 0
    """seed of the training mazes (drawn from bamax's training range) and of the network"""
    eval_mazes: int = 100
    """held-out mazes to score on (bamax benchmark's evaluation set: never trained on)"""
    deterministic: bool = False
    """evaluate the greedy action instead of sampling (greedy policies can loop forever)"""
    torch_threads: int = 1
    """CPU threads for torch (1 is fastest for this small network on a shared machine)"""
    out: str = "runs/maskable_ppo"
    """folder for model.zip and results.json"""


def train(config: Config):
    """A MaskablePPO model trained for ``config.total_timesteps`` agent-steps."""
    import torch
    from sb3_contrib import MaskablePPO

    from bamax.envs.sb3 import make_vec_env

    torch.set_num_threads(config.torch_threads)
    venv = make_vec_env(
        config.size,
        config.size,
        num_agents=config.agents,
        num_envs=config.num_envs,
        seed=config.seed,
        obs_type=config.obs_type,
    )
    model = MaskablePPO(
        "MlpPolicy",
        venv,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        learning_rate=config.learning_rate,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        ent_coef=config.ent_coef,
        policy_kwargs=_policy_kwargs(config),
        seed=config.seed,
        verbose=0,
    )
    model.learn(total_timesteps=config.total_timesteps, progress_bar=_has_progress_bar())
    return model


def _policy_kwargs(config: Config) -> dict:
    kwargs = {"net_arch": list(config.net_arch)}
    if config.cnn:
        from bamax.envs.sb3 import grid_cnn_extractor

        kwargs.update(features_extractor_class=grid_cnn_extractor(), normalize_images=False)
    return kwargs


def evaluate(model, config: Config) -> dict:
    """Mean steps and completion of the model, random moves and bamax's methods on held-out mazes."""
    from bamax.envs.evaluate import compare, held_out_seeds
    from bamax.envs.sb3 import sb3_policy

    act = sb3_policy(model, config.deterministic)
    return compare(
        "maskable_ppo",
        act,
        config.size,
        config.size,
        config.agents,
        held_out_seeds(config.eval_mazes),
        obs_type=config.obs_type,
        random_seed=config.seed,
    )


def _has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401 - SB3's progress bar needs tqdm and rich
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def parse_args(argv: list[str] | None = None) -> Config:
    """Every Config field as a ``--flag`` (CleanRL style)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for field in dataclasses.fields(Config):
        flag = "--" + field.name.replace("_", "-")
        if field.type in ("bool", bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=field.default)
        elif field.name == "net_arch":
            parser.add_argument(flag, type=int, nargs="+", default=list(field.default))
        else:
            kind = {"int": int, "float": float, "str": str}[str(field.type)]
            parser.add_argument(flag, type=kind, default=field.default)
    args = vars(parser.parse_args(argv))
    args["net_arch"] = tuple(args["net_arch"])
    return Config(**args)


def main(argv: list[str] | None = None) -> dict:
    config = parse_args(argv)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    model = train(config)
    train_seconds = time.perf_counter() - start
    model.save(out / "model.zip")
    results = {
        "config": dataclasses.asdict(config),
        "train_seconds": round(train_seconds, 1),
        "held_out": evaluate(model, config),
    }
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    from bamax.envs.evaluate import format_scores

    print(format_scores(results["held_out"]))
    return results


if __name__ == "__main__":
    main()

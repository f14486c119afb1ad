"""Train your own explorer, CleanRL style: one file, plain PyTorch PPO with action masks.

Every agent of every maze copy is one row of the batch and one shared policy drives them
all (parameter sharing); illegal actions (walls) get logit -inf, so the policy only
chooses among open sides. Needs only the core install (torch is a core dependency).

    python examples/cleanrl_ppo.py --total-timesteps 200000 --out runs/cleanrl6

writes ``runs/cleanrl6/results.json`` with the held-out scores of the policy, random
moves, ``nearest-frontier`` and ``bamax`` on the same mazes (docs/train-your-own.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

import bamax
from bamax.envs.evaluate import compare, format_scores, held_out_seeds


@dataclass
class Config:
    size: int = 6
    """grid side: the maze is size x size hexagonal cells"""
    agents: int = 2
    """agents per maze (all driven by the one shared policy)"""
    obs_type: str = "ego"
    """what the policy sees: "ego" (the map centred on the agent) or "image" (the whole map)"""
    total_timesteps: int = 200_000
    """agent-steps of experience (every agent's step counts once)"""
    num_envs: int = 16
    """maze copies stepped together"""
    num_steps: int = 64
    """steps per copy between updates (batch = num_steps * num_envs * agents)"""
    num_minibatches: int = 8
    """minibatches per epoch"""
    update_epochs: int = 10
    """passes over each batch"""
    learning_rate: float = 3e-4
    """Adam learning rate (annealed linearly to 0)"""
    gamma: float = 0.97
    """discount"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    clip_coef: float = 0.2
    """PPO clipping"""
    ent_coef: float = 0.01
    """entropy bonus"""
    vf_coef: float = 0.5
    """value loss weight"""
    max_grad_norm: float = 0.5
    """gradient clipping"""
    hidden: int = 256
    """width of the two hidden layers"""
    seed: int = 0
    """seed of the training mazes and of the network"""
    eval_mazes: int = 100
    """held-out mazes to score on (bamax benchmark's evaluation set: never trained on)"""
    torch_threads: int = 1
    """CPU threads for torch"""
    out: str = "runs/cleanrl_ppo"
    """folder for model.pt and results.json"""


class Agent(nn.Module):
    """Actor and critic MLPs on the flattened observation."""

    def __init__(self, obs_size: int, hidden: int):
        super().__init__()

        def mlp(out: int, gain: float) -> nn.Sequential:
            layers = [
                nn.Linear(obs_size, hidden),
                nn.Tanh(),
                nn.Linear(hidden, hidden),
                nn.Tanh(),
                nn.Linear(hidden, out),
            ]
            for layer in layers:
                if isinstance(layer, nn.Linear):
                    nn.init.orthogonal_(layer.weight, np.sqrt(2))
                    nn.init.zeros_(layer.bias)
            nn.init.orthogonal_(layers[-1].weight, gain)
            return nn.Sequential(*layers)

        self.actor, self.critic = mlp(6, 0.01), mlp(1, 1.0)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs.flatten(1)).squeeze(-1)

    def act(self, obs: torch.Tensor, mask: torch.Tensor, action: torch.Tensor | None = None):
        logits = self.actor(obs.flatten(1)).masked_fill(~mask, -1e9)  # walls are never chosen
        dist = torch.distributions.Categorical(logits=logits)
        action = dist.sample() if action is None else action
        return action, dist.log_prob(action), dist.entropy(), self.value(obs)


class Batch:
    """``num_envs`` parallel envs as one batch of ``num_envs * agents`` rows (auto-reset)."""

    def __init__(self, config: Config):
        self.envs = [
            bamax.parallel_env(config.size, config.size, config.agents, obs_type=config.obs_type)
            for _ in range(config.num_envs)
        ]
        self.obs = [env.reset(seed=config.seed * 1000 + i)[0] for i, env in enumerate(self.envs)]
        self.episode_steps: list[int] = []

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        rows = [o for obs in self.obs for o in obs.values()]
        return np.stack([o["observation"] for o in rows]), np.stack([o["action_mask"] for o in rows]).astype(bool)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rewards, dones = [], []
        for e, env in enumerate(self.envs):
            chosen = dict(zip(env.possible_agents, actions[e * len(env.possible_agents) :].tolist()))
            obs, reward, term, trunc, _ = env.step(chosen)
            done = not env.agents
            rewards += [reward[a] for a in env.possible_agents]
            dones += [done] * len(env.possible_agents)
            if done:
                self.episode_steps.append(env.metrics()["steps"])
                obs, _ = env.reset()  # the next training maze, drawn from the env's seeded generator
            self.obs[e] = obs
        return np.array(rewards, np.float32), np.array(dones, np.float32)


def train(config: Config) -> Agent:
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.torch_threads)
    batch = Batch(config)
    obs, mask = batch.arrays()
    rows = obs.shape[0]
    agent = Agent(int(np.prod(obs.shape[1:])), config.hidden)
    optimizer = torch.optim.Adam(agent.parameters(), lr=config.learning_rate, eps=1e-5)
    steps_per_update = config.num_steps * rows
    updates = max(1, config.total_timesteps // steps_per_update)
    buffers = {
        name: torch.zeros((config.num_steps, rows) + shape, dtype=dtype)
        for name, shape, dtype in [
            ("obs", obs.shape[1:], torch.float32),
            ("mask", (6,), torch.bool),
            ("action", (), torch.long),
            ("logprob", (), torch.float32),
            ("reward", (), torch.float32),
            ("done", (), torch.float32),
            ("value", (), torch.float32),
        ]
    }
    next_obs, next_mask, next_done = torch.from_numpy(obs), torch.from_numpy(mask), torch.zeros(rows)
    for update in range(updates):
        optimizer.param_groups[0]["lr"] = config.learning_rate * (1 - update / updates)
        for t in range(config.num_steps):
            buffers["obs"][t], buffers["mask"][t], buffers["done"][t] = next_obs, next_mask, next_done
            with torch.no_grad():
                action, logprob, _, value = agent.act(next_obs, next_mask)
            buffers["action"][t], buffers["logprob"][t], buffers["value"][t] = action, logprob, value
            reward, done = batch.step(action.numpy())
            buffers["reward"][t], next_done = torch.from_numpy(reward), torch.from_numpy(done)
            obs, mask = batch.arrays()
            next_obs, next_mask = torch.from_numpy(obs), torch.from_numpy(mask)
        advantages, returns = _gae(agent, buffers, next_obs, next_done, config)
        _update(agent, optimizer, buffers, advantages, returns, config)
        if batch.episode_steps and (update % 10 == 0 or update == updates - 1):
            recent = batch.episode_steps[-50:]
            print(
                f"update {update + 1}/{updates}: mean episode steps (last {len(recent)}) {np.mean(recent):.1f}",
                flush=True,
            )
    return agent


def _gae(agent, buffers, next_obs, next_done, config):
    with torch.no_grad():
        next_value = agent.value(next_obs)
    advantages = torch.zeros_like(buffers["reward"])
    last = torch.zeros_like(next_value)
    for t in reversed(range(config.num_steps)):
        not_done = 1.0 - (next_done if t == config.num_steps - 1 else buffers["done"][t + 1])
        following = next_value if t == config.num_steps - 1 else buffers["value"][t + 1]
        delta = buffers["reward"][t] + config.gamma * following * not_done - buffers["value"][t]
        last = delta + config.gamma * config.gae_lambda * not_done * last
        advantages[t] = last
    return advantages, advantages + buffers["value"]


def _update(agent, optimizer, buffers, advantages, returns, config) -> None:
    flat = {name: tensor.flatten(0, 1) for name, tensor in buffers.items()}
    advantages, returns = advantages.flatten(), returns.flatten()
    size = len(advantages)
    minibatch = size // config.num_minibatches
    for _ in range(config.update_epochs):
        order = torch.randperm(size)
        for start in range(0, size, minibatch):
            idx = order[start : start + minibatch]
            _, logprob, entropy, value = agent.act(flat["obs"][idx], flat["mask"][idx], flat["action"][idx])
            ratio = (logprob - flat["logprob"][idx]).exp()
            adv = advantages[idx]
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            policy_loss = torch.max(-adv * ratio, -adv * ratio.clamp(1 - config.clip_coef, 1 + config.clip_coef)).mean()
            value_loss = 0.5 * ((value - returns[idx]) ** 2).mean()
            loss = policy_loss - config.ent_coef * entropy.mean() + config.vf_coef * value_loss
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(agent.parameters(), config.max_grad_norm)
            optimizer.step()


def torch_policy(agent: Agent):
    """The trained agent as ``act(observations, masks)`` for :mod:`bamax.envs.evaluate` (sampling)."""

    def act(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            action, _, _, _ = agent.act(torch.from_numpy(observations), torch.from_numpy(masks))
        return action.numpy()

    return act


def evaluate(agent: Agent, config: Config) -> dict:
    """Mean steps and completion of the agent, random moves and bamax's methods on held-out mazes."""
    return compare(
        "cleanrl_ppo",
        torch_policy(agent),
        config.size,
        config.size,
        config.agents,
        held_out_seeds(config.eval_mazes),
        obs_type=config.obs_type,
        random_seed=config.seed,
    )


def parse_args(argv: list[str] | None = None) -> Config:
    """Every Config field as a ``--flag``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for field in dataclasses.fields(Config):
        kind = {"int": int, "float": float, "str": str}[str(field.type)]
        parser.add_argument("--" + field.name.replace("_", "-"), type=kind, default=field.default)
    return Config(**vars(parser.parse_args(argv)))


def main(argv: list[str] | None = None) -> dict:
    config = parse_args(argv)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    agent = train(config)
    train_seconds = time.perf_counter() - start
    torch.save(agent.state_dict(), out / "model.pt")
    results = {
        "config": dataclasses.asdict(config),
        "train_seconds": round(train_seconds, 1),
        "held_out": evaluate(agent, config),
    }
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print(format_scores(results["held_out"]))
    return results


if __name__ == "__main__":
    main()

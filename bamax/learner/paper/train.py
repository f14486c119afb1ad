"""DQN training of the BAMAX policy: the paper's Algorithm 1, in one readable loop.

CleanRL ``dqn.py`` style: every hyperparameter is a field of :class:`TrainConfig` (with
its meaning), :func:`train` is the loop. What the paper fixes, and how it is done here:

* **Centralized**: one Q-network shared by all agents, one replay buffer holding every
  agent's transitions (:class:`~bamax.learner.paper.replay.ReplayBuffer`).
* **Backtrack assistance while training** (Algorithm 1's "if agent is stuck"): an agent
  with no open side onto an unexplored cell follows the planner; the network (epsilon-
  greedy) picks the move otherwise. Only network choices are stored. A planner stretch
  is part of the environment between two network choices: the transition of a choice
  runs until the agent's next choice (or the episode's end), its reward is the
  discounted sum of the agent's rewards in between, and its bootstrap discount is
  ``gamma^tau`` for a stretch of ``tau`` steps (the semi-MDP form of the Bellman target
  ``r + gamma * max_a' Q_target(s', a')``; with ``tau = 1`` it is the paper's target).
* **Learning from episode 50 on** (``learning_starts``), a target network
  (``target_update_interval``), Huber loss, Adam, epsilon-greedy with a linear schedule.
* **Lockstep**: ``num_envs`` G10 training mazes (seeds from the training range,
  :mod:`bamax.core.seeds`) run as one :class:`~bamax.world.World`, with one
  batched forward pass per step for every deciding agent of every maze; a *round* is
  those ``num_envs`` episodes. Gradient updates: ``updates_per_step`` per lockstep step.
* **Evaluation** every ``eval_interval`` episodes on held-out validation mazes (greedy,
  with backtrack assistance); the best checkpoint is kept (``best.safetensors``).
* **Crash safety**: every ``checkpoint_interval`` episodes (at a round's end) the whole
  state -- weights, target network, Adam state, the replay buffer, the numpy RNG state,
  counters, best score -- is written atomically (``state/``, ``latest.json`` last), and
  ``--resume`` continues from it to the same final episode count, reproducing the
  uninterrupted run exactly (all randomness after the network's initialisation flows
  from one ``numpy.random.Generator``; torch runs deterministic single-process CPU code).
"""

from __future__ import annotations

import dataclasses
import io
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_bytes, atomic_write_text, ensure_dir
from bamax.learner.config import check_number, check_numbers, parse_overrides

STATE_FORMAT = "bamax-train-state/1"
#: ``field: (low, high, integer[, low excluded])`` of every numeric :class:`TrainConfig` field,
#: checked before a run writes anything (docs/errors.md lists them).
TRAIN_RANGES: dict[str, tuple] = {
    "episodes": (1, 100_000_000, True),
    "seed": (0, 2**63 - 1, True),
    "reward_scale": (0.0, 1e6, False),
    "image_size": (16, 256, True),
    "num_envs": (1, 4096, True),
    "buffer_size": (1, 10_000_000, True),
    "batch_size": (1, 65_536, True),
    "gamma": (0.0, 1.0, False, True),
    "learning_rate": (0.0, 1.0, False, True),
    "learning_starts": (0, 100_000_000, True),
    "updates_per_step": (1, 1000, True),
    "target_update_interval": (1, 1_000_000_000, True),
    "eps_start": (0.0, 1.0, False),
    "eps_end": (0.0, 1.0, False),
    "exploration_fraction": (0.0, 1.0, False),
    "max_grad_norm": (0.0, 1e6, False, True),
    "eval_interval": (0, 100_000_000, True),
    "eval_mazes": (1, 100_000, True),
    "checkpoint_interval": (1, 100_000_000, True),
    "threads": (1, 256, True),
}


@dataclass
class TrainConfig:
    size: int = 10
    """Training grid G_D (the paper trains on G10 only)."""
    agents: int = 4
    """Agents per maze."""
    episodes: int = 2400
    """Training episodes in all (the last round may be smaller; the shipped model used 2400)."""
    seed: int = 1
    """Seed of everything: network init (torch), training maze seeds, epsilon draws, replay sampling."""
    reward: str = "paper"
    """Reward function name (``bamax.learner.paper.rewards``): ``paper`` (the paper's), ``pocket`` or ``team``."""
    reward_scale: float = 0.0
    """Multiplier on rewards before learning (0: per reward, 1 for team, 1/50 for paper and pocket)."""
    mask: str = "unexplored"
    """Which moves the network may choose: ``unexplored`` (open sides onto unexplored cells), ``open``, ``none``."""
    image_size: int = 16
    """S of the Image Reshape Layer (maps resized to S x S)."""
    local_obs: str = "paper"
    """Local observation: ``paper`` (18 values) or ``extended`` (24: plus unexplored cells around each neighbour)."""
    num_envs: int = 16
    """Training mazes stepped in lockstep (one round = ``num_envs`` episodes)."""
    buffer_size: int = 50_000
    """Replay buffer capacity (transitions)."""
    batch_size: int = 128
    """Transitions per gradient update."""
    gamma: float = 0.98
    """Discount factor per simulation step."""
    learning_rate: float = 5e-4
    """Adam learning rate."""
    learning_starts: int = 50
    """Episode from which gradient updates start (the paper: 50)."""
    updates_per_step: int = 1
    """Gradient updates per lockstep simulation step (once learning has started)."""
    target_update_interval: int = 250
    """Gradient updates between copies of the online network into the target network."""
    eps_start: float = 1.0
    """Epsilon of epsilon-greedy at the first episode."""
    eps_end: float = 0.05
    """Epsilon after the schedule ends."""
    exploration_fraction: float = 0.5
    """Fraction of the episodes over which epsilon falls linearly from start to end."""
    max_grad_norm: float = 10.0
    """Gradient norm clip."""
    eval_interval: int = 400
    """Episodes between evaluations on validation mazes (0: only at the end)."""
    eval_mazes: int = 100
    """Validation mazes per evaluation."""
    checkpoint_interval: int = 400
    """Episodes between full resumable checkpoints."""
    threads: int = 1
    """torch intra-op threads (the nets are small; 1 avoids fighting other processes)."""

    def check(self) -> None:
        from bamax.learner.paper.rewards import REWARDS
        from bamax.maze.shapes import check_shape
        from bamax.maze.types import check_agents

        check_number("size", self.size, 1, 200, True)
        check_shape(self.size, self.size)
        check_agents(self.agents, self.size * self.size)
        if self.reward not in REWARDS:
            raise BamaxError(f"unknown reward {self.reward!r}; choose from: {', '.join(REWARDS)}")
        if self.mask not in ("unexplored", "open", "none"):
            raise BamaxError(f"unknown mask {self.mask!r}")
        check_numbers(self, TRAIN_RANGES)
        if self.eps_start < self.eps_end:
            raise BamaxError(f"eps_start ({self.eps_start}) must be at least eps_end ({self.eps_end})")
        if self.local_obs not in ("paper", "extended"):
            raise BamaxError(f"unknown local_obs {self.local_obs!r}; choose paper or extended")
        if self.image_size % 2:
            raise BamaxError(f"image_size must be an even number >= 16, got {self.image_size}")

    @property
    def scale(self) -> float:
        if self.reward_scale:
            return self.reward_scale
        return 1.0 / 50.0 if self.reward in ("paper", "pocket") else 1.0


# -- the run's state -------------------------------------------------------------------
@dataclass
class Counters:
    episodes: int = 0
    env_steps: int = 0  # agent transitions (one per active agent per step)
    network_steps: int = 0  # stored transitions
    updates: int = 0
    best_eval: float = float("inf")
    wall_seconds: float = 0.0
    evals: list = field(default_factory=list)


class Trainer:
    """Holds the networks, optimizer, replay buffer and RNG of one run."""

    def __init__(self, config: TrainConfig, out: Path):
        import torch

        from bamax.features.observation import LOCAL_OBS_SIZES
        from bamax.learner.paper.replay import ReplayBuffer
        from bamax.learner.paper.rewards import get_reward
        from bamax.models.paper_network import BamaxQNetwork

        config.check()
        self.config, self.out = config, out
        torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        torch.use_deterministic_algorithms(True)
        local_size = LOCAL_OBS_SIZES[config.local_obs]
        self.net = BamaxQNetwork(config.image_size, local_size)
        self.target = BamaxQNetwork(config.image_size, local_size)
        self.target.load_state_dict(self.net.state_dict())
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=config.learning_rate)
        n = config.size * config.size
        self.buffer = ReplayBuffer(config.buffer_size, n, config.agents, local_size)
        self.rng = np.random.default_rng(config.seed)
        self.reward_fn = get_reward(config.reward)
        self.counters = Counters()

    # -- epsilon-greedy ----------------------------------------------------------------
    def epsilon(self) -> float:
        c = self.config
        span = max(1.0, c.exploration_fraction * c.episodes)
        frac = min(1.0, self.counters.episodes / span)
        return c.eps_start + frac * (c.eps_end - c.eps_start)

    def choose(self, world, deciders: np.ndarray, wall_bytes) -> np.ndarray:
        from bamax.explorers.learned import action_mask, greedy_actions

        greedy = greedy_actions(self.net, world, deciders, self.config.mask, wall_bytes)
        allowed = action_mask(world, self.config.mask)[deciders]
        noise = self.rng.random(allowed.shape)
        random_choice = np.where(allowed, noise, -1.0).argmax(-1)
        explore = self.rng.random(len(greedy)) < self.epsilon()
        return np.where(explore, random_choice, greedy)

    # -- one round of num_envs episodes ------------------------------------------------
    def run_round(self, n_envs: int, on_update) -> dict:
        from bamax.core.rng import method_keys
        from bamax.core.seeds import training_seeds
        from bamax.explorers.learned import action_mask, backtrack_steps
        from bamax.features.observation import known_walls, local_observation, maze_wall_bytes
        from bamax.world.lockstep import STAY, World

        c = self.config
        seeds = training_seeds(self.rng, n_envs)
        world = World.from_seeds(c.size, c.size, seeds.tolist(), c.agents)
        keys = method_keys(c.seed, seeds, "bamax-train")
        wall_bytes = maze_wall_bytes(world)
        b, k = world.num_mazes, world.num_agents
        pending = np.zeros((b, k), dtype=bool)
        pend_state: dict[str, np.ndarray] = {}
        pend_action = np.zeros((b, k), dtype=np.int64)
        pend_reward = np.zeros((b, k), dtype=np.float64)
        pend_discount = np.ones((b, k), dtype=np.float64)

        def snapshot() -> dict:
            return {
                "explored": np.repeat(world.explored[:, None], k, axis=1),
                "walls": np.repeat(known_walls(world, wall_bytes)[:, None], k, axis=1),
                "pos": np.repeat(world.pos[:, None], k, axis=1),
                "agent": np.broadcast_to(np.arange(k), (b, k)),
                "local": local_observation(world, c.local_obs == "extended").astype(np.uint8),
                "mask": action_mask(world, c.mask),
            }

        def store(which: np.ndarray, now: dict, done: bool) -> None:
            self.buffer.add(
                {f: v[which] for f, v in pend_state.items()},
                pend_action[which],
                pend_reward[which],
                pend_discount[which],
                {f: v[which] for f, v in now.items()},
                np.full(which.sum(), done),
            )
            self.counters.network_steps += int(which.sum())
            pending[which] = False

        while not world.done.all():
            active = world.active
            deciders = active & world.open_unexplored_sides().any(-1)
            actions = np.full((b, k), STAY, dtype=np.int64)
            if deciders.any():
                now = snapshot()
                if (pending & deciders).any():
                    store(pending & deciders, now, done=False)
                actions[deciders] = self.choose(world, deciders, wall_bytes)
                for name, value in now.items():
                    pend_state.setdefault(name, np.zeros_like(value))[deciders] = value[deciders]
                pend_action[deciders] = actions[deciders]
                pend_reward[deciders] = 0.0
                pend_discount[deciders] = 1.0
                pending |= deciders
            stuck = active & ~deciders
            if stuck.any():
                actions = np.where(stuck, backtrack_steps(world, stuck, keys), actions)
            info = world.step(actions)
            reward = self.reward_fn(world, info) * c.scale
            pend_reward += np.where(pending, pend_discount * reward, 0.0)
            pend_discount *= np.where(pending, c.gamma, 1.0)
            self.counters.env_steps += int(active.sum())
            ended = world.done[:, None] & pending
            if ended.any():
                store(ended, snapshot(), done=True)
            if self.counters.episodes >= c.learning_starts and len(self.buffer) >= c.batch_size:
                for _ in range(c.updates_per_step):
                    on_update(self.update())
        return {
            "steps": float(world.steps.mean()),
            "coverage": float((world.explored_count / world.num_cells).mean()),
        }

    # -- one gradient step (the Bellman target) ----------------------------------------
    def update(self) -> float:
        import torch

        c = self.config
        batch = self.buffer.sample(self.rng, c.batch_size)
        loss = td_loss(self.net, self.target, batch, c.size, c.size)
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.net.parameters(), c.max_grad_norm)
        self.optimizer.step()
        self.counters.updates += 1
        if self.counters.updates % c.target_update_interval == 0:
            self.target.load_state_dict(self.net.state_dict())
        return float(loss.item())

    # -- evaluation ----------------------------------------------------------------------
    def evaluate(self) -> float:
        """Mean simulation steps of the greedy policy on the validation mazes."""
        from bamax.core.seeds import validation_seeds
        from bamax.explorers.learned import BamaxPaperExplorer
        from bamax.runner import run_method

        c = self.config
        explorer = BamaxPaperExplorer(network=self.net, mask=c.mask, threads=None)
        world = run_method(explorer, c.size, c.size, validation_seeds(c.eval_mazes), c.agents)
        return float(world.steps.mean())


def bellman_target(reward, discount, done, next_q, next_mask):
    """``r + gamma^tau * max_{a' allowed} Q_target(s', a')``, no bootstrap after the end."""
    import torch

    best_next = torch.where(next_mask, next_q, torch.full_like(next_q, -torch.inf)).max(1).values
    best_next = torch.where(next_mask.any(1), best_next, torch.zeros_like(best_next))
    return reward + discount * (~done) * best_next


def td_loss(net, target_net, batch: dict, rows: int, cols: int):
    """Huber loss between ``Q(s, a)`` and the Bellman target of a sampled batch."""
    import torch
    from torch.nn import functional as F

    from bamax.features.observation import images
    from bamax.learner.paper.replay import ReplayBuffer

    def inputs(prefix: str):
        img = torch.from_numpy(images(ReplayBuffer.compact(batch, prefix), rows, cols))
        return img, torch.from_numpy(batch[prefix + "local"].astype(np.float32))

    with torch.no_grad():
        next_q = target_net(*inputs("next_"))
        target = bellman_target(
            torch.from_numpy(batch["reward"]),
            torch.from_numpy(batch["discount"]),
            torch.from_numpy(batch["done"]),
            next_q,
            torch.from_numpy(batch["next_mask"]),
        )
    q = net(*inputs("s_")).gather(1, torch.from_numpy(batch["action"])[:, None]).squeeze(1)
    return F.smooth_l1_loss(q, target)


# -- checkpoints -------------------------------------------------------------------------
def save_state(trainer: Trainer) -> None:
    """Write the full resumable state atomically; ``latest.json`` last, older states removed."""
    from bamax.models.checkpoint import tensors_to_bytes

    state_dir = ensure_dir(trainer.out / "state")
    tag = f"{trainer.counters.episodes:08d}"
    tensors = {f"net.{k}": v for k, v in trainer.net.state_dict().items()}
    tensors.update({f"target.{k}": v for k, v in trainer.target.state_dict().items()})
    opt = trainer.optimizer.state_dict()
    for index, slots in opt["state"].items():
        for key, value in slots.items():
            tensors[f"opt.{index}.{key}"] = value
    meta = {"format": STATE_FORMAT, "param_groups": json.dumps(opt["param_groups"])}
    atomic_write_bytes(state_dir / f"train-{tag}.safetensors", tensors_to_bytes(tensors, meta))
    buf = io.BytesIO()
    np.savez(buf, **trainer.buffer.state_dict())  # type: ignore[arg-type]  # array names, never allow_pickle
    atomic_write_bytes(state_dir / f"replay-{tag}.npz", buf.getvalue())
    latest = {
        "format": STATE_FORMAT,
        "tag": tag,
        "counters": dataclasses.asdict(trainer.counters),
        "rng": trainer.rng.bit_generator.state,
    }
    atomic_write_text(state_dir / "latest.json", json.dumps(latest) + "\n")
    for old in state_dir.glob("*-*.*"):
        if tag not in old.name:
            old.unlink(missing_ok=True)


def load_state(trainer: Trainer) -> None:
    """Restore the state ``save_state`` wrote last; a damaged state is a CheckpointError."""
    from bamax.core.errors import CheckpointError
    from bamax.core.untrusted import MAX_CONFIG_BYTES, parse_json, read_json
    from bamax.models.checkpoint import read_safetensors

    state_dir = trainer.out / "state"
    try:
        latest = read_json(state_dir / "latest.json", "training state", MAX_CONFIG_BYTES, max_digits=40, finite=False)
        tag = latest["tag"]  # type: ignore[index]
        if not isinstance(tag, (str, int)) or not str(tag).isalnum():
            raise ValueError(tag)
    except (BamaxError, TypeError, ValueError, KeyError):
        raise CheckpointError(f"no complete checkpoint to resume from in {state_dir}") from None
    tensors, meta = read_safetensors(state_dir / f"train-{tag}.safetensors")
    if meta.get("format") != STATE_FORMAT:
        raise CheckpointError(f"{state_dir} holds no bamax training state")
    try:
        trainer.net.load_state_dict({k[4:]: v for k, v in tensors.items() if k.startswith("net.")})
        trainer.target.load_state_dict({k[7:]: v for k, v in tensors.items() if k.startswith("target.")})
        slots: dict[int, dict] = {}
        for name, value in tensors.items():
            if name.startswith("opt."):
                _, index, key = name.split(".", 2)
                slots.setdefault(int(index), {})[key] = value
        trainer.optimizer.load_state_dict(
            {"state": slots, "param_groups": parse_json(meta["param_groups"], "optimizer state")}
        )
        with np.load(state_dir / f"replay-{tag}.npz", allow_pickle=False) as replay:
            trainer.buffer.load_state_dict({k: replay[k] for k in replay.files})
    except (RuntimeError, ValueError, KeyError, OSError, TypeError) as exc:
        raise CheckpointError(f"training state in {state_dir} does not fit this run ({str(exc)[:200]})") from None
    try:
        trainer.counters = Counters(**latest["counters"])  # type: ignore[index]
        trainer.rng.bit_generator.state = latest["rng"]  # type: ignore[index]
    except (TypeError, ValueError, KeyError) as exc:
        raise CheckpointError(f"training state in {state_dir} is damaged ({str(exc)[:100]})") from None


# -- the command -------------------------------------------------------------------------
def train(
    config: TrainConfig, out: str | Path, resume: bool = False, progress: bool = True, stop_after: int | None = None
) -> Trainer:
    """Train (or resume) a run in folder ``out``; returns the finished :class:`Trainer`.

    ``stop_after`` ends the run early (as if killed) after the round that reaches that
    many episodes -- for testing ``resume``.
    """
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from bamax.models.checkpoint import save_policy

    out = ensure_dir(out)
    trainer = Trainer(config, out)
    if resume and not (out / "state" / "latest.json").exists():
        resume = False  # killed before its first checkpoint: nothing to keep, start afresh
    if resume:
        load_state(trainer)
    else:
        atomic_write_text(out / "config.json", json.dumps(dataclasses.asdict(config), indent=2) + "\n")
    c, counters = config, trainer.counters
    writer = SummaryWriter(str(out / "tb"))
    bar = tqdm(total=c.episodes, initial=counters.episodes, unit="ep", disable=not progress, dynamic_ncols=True)
    policy_config = {**dataclasses.asdict(c)}
    start = time.perf_counter() - counters.wall_seconds
    recent_loss: list[float] = []

    def on_update(loss: float) -> None:
        recent_loss.append(loss)
        if counters.updates % 100 == 0:
            writer.add_scalar("losses/td_loss", float(np.mean(recent_loss)), counters.updates)
            recent_loss.clear()

    if counters.episodes == 0 and c.eval_interval:
        _evaluate(trainer, writer, save_policy, policy_config)
    while counters.episodes < c.episodes:
        n_envs = min(c.num_envs, c.episodes - counters.episodes)
        before = counters.episodes
        stats = trainer.run_round(n_envs, on_update)
        counters.episodes += n_envs
        writer.add_scalar("charts/epsilon", trainer.epsilon(), counters.episodes)
        writer.add_scalar("charts/episode_steps", stats["steps"], counters.episodes)
        writer.add_scalar("charts/coverage", stats["coverage"], counters.episodes)
        bar.update(n_envs)
        bar.set_postfix(steps=f"{stats['steps']:.1f}", eps=f"{trainer.epsilon():.2f}", best=f"{counters.best_eval:.2f}")
        crossed = lambda every: every and counters.episodes // every > before // every  # noqa: E731, B023 (used in this iteration)
        finished = counters.episodes >= c.episodes
        if crossed(c.eval_interval) or finished:
            _evaluate(trainer, writer, save_policy, policy_config)
        if crossed(c.checkpoint_interval) or finished:
            counters.wall_seconds = time.perf_counter() - start
            save_policy(out / "model.safetensors", trainer.net, policy_config)
            save_state(trainer)
        if stop_after is not None and counters.episodes >= stop_after:
            break
    bar.close()
    counters.wall_seconds = time.perf_counter() - start
    summary = {
        **dataclasses.asdict(counters),
        "env_transitions_per_s": counters.env_steps / max(counters.wall_seconds, 1e-9),
        "updates_per_s": counters.updates / max(counters.wall_seconds, 1e-9),
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    writer.close()
    return trainer


def _evaluate(trainer: Trainer, writer, save_policy, policy_config: dict) -> None:
    counters = trainer.counters
    steps = trainer.evaluate()
    counters.evals.append([counters.episodes, steps])
    writer.add_scalar("eval/steps", steps, counters.episodes)
    if steps < counters.best_eval:
        counters.best_eval = steps
        save_policy(
            trainer.out / "best.safetensors",
            trainer.net,
            {**policy_config, "eval_steps": steps, "eval_episode": counters.episodes},
        )


def _apply_flags(config: TrainConfig, args) -> TrainConfig:
    for flag in ("episodes", "reward", "agents"):
        if getattr(args, flag, None) is not None:
            setattr(config, flag, getattr(args, flag))
    return parse_overrides(config, args.set)


def config_from_args(args, size: int, seed: int) -> TrainConfig:
    """The checked :class:`TrainConfig` of ``bamax train --recipe paper`` flags (bad input: BamaxError)."""
    for flag in ("family", "shape"):
        if getattr(args, flag, None) not in (None, "paper", "rect"):
            raise BamaxError(f"--{flag} belongs to the bamax recipe; the paper recipe trains on paper rect mazes")
    for flag in ("comm_range", "stall"):
        if getattr(args, flag, None) is not None:
            name = flag.replace("_", "-")
            raise BamaxError(f"--{name} belongs to the bamax recipe; the paper recipe trains on the paper's world")
    config = _apply_flags(TrainConfig(size=size, seed=seed), args)
    config.check()
    return config


def read_config(path: Path) -> TrainConfig:
    """A run folder's ``config.json`` (untrusted: read by :mod:`bamax.core.untrusted`, every
    field a known one; types and ranges are :meth:`TrainConfig.check`'s)."""
    from bamax.core.untrusted import MAX_CONFIG_BYTES, read_json

    data = read_json(path, "training config", MAX_CONFIG_BYTES)
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    if not isinstance(data, dict) or not set(data) <= names:
        raise BamaxError(f"cannot read {path}: not a training config of this version")
    config = TrainConfig(**data)
    config.check()
    return config


def main(args) -> int:
    """``bamax train --recipe paper``: flags -> :class:`TrainConfig` -> :func:`train` (or resume)."""
    out = Path(args.out)
    saved = out / "config.json"
    if args.resume and saved.exists():
        config = read_config(saved)
        _apply_flags(config, args)
    elif args.resume:
        raise BamaxError(f"nothing to resume in {out} (no config.json)")
    else:
        config = config_from_args(args, 10 if args.size is None else args.size, args.seed)
    config.check()  # bad input fails here, before the progress bar or any file under OUT
    trainer = train(config, out, resume=args.resume)
    c = trainer.counters
    print(
        f"trained {c.episodes} episodes in {c.wall_seconds:.0f} s "
        f"({c.env_steps / max(c.wall_seconds, 1e-9):.0f} env transitions/s, "
        f"{c.updates / max(c.wall_seconds, 1e-9):.1f} updates/s); best validation steps {c.best_eval:.2f}; "
        f"weights in {out / 'best.safetensors'}"
    )
    return 0

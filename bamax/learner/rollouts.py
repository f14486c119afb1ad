"""Training ``bamax``: Q-learning from counterfactual rollouts (approximate policy iteration).

CleanRL style: the hyperparameters are :class:`RolloutConfig` (a docstring per field),
:func:`train` is the loop. Why not the paper's one-step DQN: a move's effect on the team
shows up tens of steps later (a pocket left behind costs a trip back), and one-step TD
on a per-step reward did not learn even the pocket rule in 6 k updates
(docs/learner.md). Here each Q target is measured directly, with the simulator that
centralized training has anyway:

1. **Play** ``mazes_per_round`` G10 training mazes per team size (4 and 2 agents by
   default) in lockstep with the current policy
   (round 0: the ``pocket`` rule; later rounds: the network), all agents sharing one
   policy, with ``bamax``'s own backtrack assistance (:func:`~bamax.explorers.assisted.
   assigned_assistance`). Record, with probability ``record_prob``, the decisions where
   an agent has two or more open unexplored sides: the move features and the mask.
2. **Counterfactual rollouts**: for each recorded decision and each allowed move ``a``,
   replay that maze from the start with the same policy and tie-break streams, except
   that at that step that agent takes ``a``; the team's episode length ``T_a`` is the
   outcome. All rollouts of a round run as one lockstep world. Because everything but
   ``a`` is held fixed (common random numbers), ``T_a - mean(T)`` is the move's own
   effect on the team: a *difference reward* (per-agent credit) with no reward shaping.
3. **Fit** the shared Q-network on the shared replay of every round so far: the
   centred Q of the allowed moves regresses onto ``-(T_a - mean(T))`` (mean squared
   error, Adam). Its greedy policy is the improved policy of the next round.
4. **Validate** on the 100 G10 validation mazes; ``best.safetensors`` is the best round.

TensorBoard tags: ``charts/episode_steps_k{K}`` (the playing policy's mean steps, K agents),
``charts/decisions`` (replay size), ``charts/rollouts``, ``losses/q_loss``,
``eval/steps``. Deterministic: numpy from one ``Generator``, torch seeded, one thread,
deterministic algorithms -- the same command gives the same weights bit for bit.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text, ensure_dir


@dataclass
class RolloutConfig:
    size: int = 10
    """Training grid G_D (trained on G10 only, like the paper)."""
    agents: str = "4,2"
    """Team sizes trained on, each on its own G10 mazes every round. A pair of agents on G10
    has as many cells per agent as four agents on G14: the pocket rule's value, which four
    agents on G10 barely show, is visible there (docs/learner.md)."""
    family: str = "paper"
    """Maze families trained on, comma-separated (:mod:`bamax.maze.families`); every round plays
    ``mazes_per_round`` mazes of each family, shape and team size. Validation stays on
    ``paper`` mazes."""
    shape: str = "rect"
    """Maze shapes trained on, comma-separated (:mod:`bamax.maze.shapes`)."""
    seed: int = 1
    """Seed of everything: network init, training maze seeds, decision sampling, minibatches."""
    rounds: int = 2
    """Policy-iteration rounds (play, rollouts, fit)."""
    mazes_per_round: int = 1500
    """Training mazes played per round and team size."""
    record_prob: float = 0.25
    """Probability that a decision with two or more allowed moves is recorded for rollouts."""
    epochs: int = 12
    """Passes over the replay per round when fitting."""
    batch_size: int = 256
    """Decisions per gradient update."""
    learning_rate: float = 1e-3
    """Adam learning rate."""
    hidden: int = 32
    """Width of the network's two hidden layers."""
    rollout_batch: int = 2000
    """Rollout episodes stepped in one lockstep world (memory bound)."""
    eval_mazes: int = 100
    """Validation mazes per evaluation."""
    threads: int = 1
    """torch intra-op threads."""

    @property
    def team_sizes(self) -> list[int]:
        try:
            sizes = [int(part) for part in str(self.agents).split(",")]
        except ValueError:
            raise BamaxError(f"agents must be team sizes separated by commas, got {self.agents!r}") from None
        return sizes

    @property
    def maze_kinds(self) -> list[tuple[str, str]]:
        """Every ``(family, shape)`` trained on."""
        from bamax.maze.families import check_family
        from bamax.maze.shapes import check_shape_name

        families = [check_family(f.strip()) for f in str(self.family).split(",")]
        shapes = [check_shape_name(s.strip()) for s in str(self.shape).split(",")]
        return [(f, s) for f in families for s in shapes]

    def check(self) -> None:
        """Every field's type and range, checked before anything is written (docs/errors.md)."""
        from bamax.learner.config import check_number, check_numbers
        from bamax.maze.families import make_generator
        from bamax.maze.shapes import check_shape
        from bamax.maze.types import check_agents

        check_number("size", self.size, 1, 200, True)
        check_shape(self.size, self.size)
        for name in ("agents", "family", "shape"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name).strip():
                raise BamaxError(f"{name} must name at least one value, got {getattr(self, name)!r}")
        ranges = {  # field: (low, high, integer[, low excluded])
            "seed": (0, 2**63 - 1, True),
            "rounds": (1, 10_000, True),
            "mazes_per_round": (1, 1_000_000, True),
            "record_prob": (0.0, 1.0, False, True),
            "epochs": (1, 10_000, True),
            "batch_size": (1, 65_536, True),
            "learning_rate": (0.0, 1.0, False, True),
            "hidden": (1, 4096, True),
            "rollout_batch": (1, 1_000_000, True),
            "eval_mazes": (1, 100_000, True),
            "threads": (1, 256, True),
        }
        check_numbers(self, ranges)
        for family, shape in self.maze_kinds:
            cells = int(make_generator(family, self.size, self.size, shape).mask_of(0).sum())
            for k in self.team_sizes:
                check_agents(k, cells)


# -- policies used while training ---------------------------------------------------------
class RecordingPolicy:
    """Wraps a policy; records sampled multi-choice decisions ``(maze, step, agent)`` and views."""

    def __init__(self, policy, rng: np.random.Generator, prob: float):
        self.policy, self.rng, self.prob = policy, rng, prob
        self.records: list[tuple[np.ndarray, ...]] = []

    def reset(self, world, keys) -> None:
        self.policy.reset(world, keys)

    def scores(self, world, deciding):
        scores = self.policy.scores(world, deciding)
        self.record(world, deciding, scores)
        return scores

    def record(self, world, deciding, scores) -> None:
        from bamax.explorers.assisted import claimed_choices
        from bamax.features.moves import move_features

        # the moves an agent really has: open unexplored sides no earlier agent claims this step
        actions, _ = claimed_choices(world, scores, deciding)
        cells = world.nbr[world.pos]  # (B, k, 6)
        chosen_cell = np.where(
            actions >= 0, np.take_along_axis(cells, np.maximum(actions, 0)[..., None], -1)[..., 0], -1
        )
        earlier = np.tril(np.ones((world.num_agents, world.num_agents), dtype=bool), -1)  # [i, j]: j < i
        claimed = (cells[:, :, :, None] == chosen_cell[:, None, None, :]) & earlier[None, :, None, :]
        options = world.open_unexplored_sides() & ~claimed.any(-1)
        chosen = deciding & (options.sum(-1) >= 2)
        chosen &= self.rng.random(chosen.shape) < self.prob
        if chosen.any():
            b, i = np.nonzero(chosen)
            self.records.append((b, np.full(b.size, world.t), i, options[b, i], move_features(world, chosen)))


class OverridePolicy:
    """The policy, except that in world row ``r`` at step ``step[r]`` agent ``agent[r]`` plays ``move[r]``."""

    def __init__(self, policy, step: np.ndarray, agent: np.ndarray, move: np.ndarray):
        self.policy, self.step, self.agent, self.move = policy, step, agent, move

    def reset(self, world, keys) -> None:
        self.policy.reset(world, keys)

    def scores(self, world, deciding):
        scores = np.array(self.policy.scores(world, deciding), dtype=np.float64)
        rows = np.arange(world.num_mazes)
        hit = (self.step == world.t) & deciding[rows, self.agent]
        scores[rows[hit], self.agent[hit], self.move[hit]] = np.inf
        return scores


def _explorer(policy):
    from bamax.explorers.assisted import AssistedExplorer

    return AssistedExplorer(policy, assistance="assigned", claims=True, name="bamax")


def _policy(net):
    from bamax.explorers.learned import MovePolicy
    from bamax.explorers.pocket import pocket_policy

    return pocket_policy() if net is None else MovePolicy(net)


# -- one round ----------------------------------------------------------------------------
def play(
    config: RolloutConfig,
    net,
    seeds: np.ndarray,
    agents: int,
    rng: np.random.Generator,
    family: str = "paper",
    shape: str = "rect",
):
    """Step 1: play ``seeds`` with ``agents`` agents and the current policy; returns (world, keys, records)."""
    from bamax.core.rng import method_keys
    from bamax.runner import run_world
    from bamax.world.lockstep import World

    world = World.from_seeds(config.size, config.size, seeds.tolist(), agents, family, shape)
    keys = method_keys(config.seed, seeds, "bamax")
    recorder = RecordingPolicy(_policy(net), rng, config.record_prob)
    run_world(world, _explorer(recorder), keys)
    fields = [np.concatenate(f) for f in zip(*recorder.records)] if recorder.records else None
    return world, keys, fields


def rollouts(config: RolloutConfig, net, world, keys, records) -> np.ndarray:
    """Step 2: ``(n, 6)`` team episode length after each allowed move of each decision (0 elsewhere)."""
    from bamax.runner import run_world
    from bamax.world.lockstep import World

    b, step, agent, options, _ = records
    d_index, move = np.nonzero(options)
    lengths = np.zeros(options.shape, dtype=np.float64)
    for start in range(0, d_index.size, config.rollout_batch):
        part = slice(start, start + config.rollout_batch)
        dec, mv = d_index[part], move[part]
        mazes = [world.mazes[j] for j in b[dec]]
        copy = World(mazes, world.starts[b[dec]])
        policy = OverridePolicy(_policy(net), step[dec], agent[dec], mv)
        run_world(copy, _explorer(policy), keys[b[dec]])
        lengths[dec, mv] = copy.steps
    return lengths


def fit(net, optimizer, views, options, targets, config: RolloutConfig, rng, on_loss) -> None:
    """Step 3: regress the centred Q of allowed moves onto the centred negative lengths."""
    import torch

    x = torch.from_numpy(views)
    m = torch.from_numpy(options.astype(np.float32))
    y = torch.from_numpy(targets.astype(np.float32))
    n = len(views)
    for _ in range(config.epochs):
        order = rng.permutation(n)
        for start in range(0, n, config.batch_size):
            idx = torch.from_numpy(order[start : start + config.batch_size])
            q, mask, target = net(x[idx]), m[idx], y[idx]
            centred = q - (q * mask).sum(1, keepdim=True) / mask.sum(1, keepdim=True)
            loss = ((centred - target) ** 2 * mask).sum() / mask.sum()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            on_loss(loss.item())


def centred_targets(lengths: np.ndarray, options: np.ndarray) -> np.ndarray:
    """``-(T_a - mean_a T)`` over each decision's allowed moves, 0 elsewhere."""
    mean = (lengths * options).sum(1, keepdims=True) / options.sum(1, keepdims=True)
    return np.where(options, mean - lengths, 0.0)


def validate(config: RolloutConfig, net) -> float:
    """Mean steps of the greedy policy on the validation mazes, first team size (step 4)."""
    from bamax.core.seeds import validation_seeds
    from bamax.runner import run_method

    explorer = _explorer(_policy(net))
    agents = config.team_sizes[0]
    world = run_method(explorer, config.size, config.size, validation_seeds(config.eval_mazes), agents)
    return float(world.steps.mean())


# -- the command --------------------------------------------------------------------------
def train(config: RolloutConfig, out: str | Path, progress: bool = True) -> dict:
    """Run every round into folder ``out``; returns the summary (also ``out/summary.json``)."""
    import torch
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from bamax.core.seeds import training_seeds
    from bamax.models.checkpoint import save_policy
    from bamax.models.move_scorer import MoveQNetwork

    config.check()
    out = ensure_dir(out)
    atomic_write_text(out / "config.json", json.dumps(dataclasses.asdict(config), indent=2) + "\n")
    torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(config.seed)
    net = MoveQNetwork((config.hidden, config.hidden))
    net.train()
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    writer = SummaryWriter(str(out / "tb"))
    replay: list[tuple[np.ndarray, ...]] = []
    start = time.perf_counter()
    updates, losses, evals, n_rollouts = 0, [], [], 0
    best = float("inf")
    policy_config = {"recipe": "bamax", **dataclasses.asdict(config), "mask": "unexplored", "assistance": "assigned"}

    def on_loss(loss: float) -> None:
        nonlocal updates
        updates += 1
        losses.append(loss)
        if updates % 100 == 0:
            writer.add_scalar("losses/q_loss", float(np.mean(losses[-100:])), updates)

    bar = tqdm(total=config.rounds, unit="round", disable=not progress, dynamic_ncols=True)
    for round_index in range(config.rounds):
        playing = None if round_index == 0 else net
        for (family, shape), agents in itertools.product(config.maze_kinds, config.team_sizes):
            seeds = training_seeds(rng, config.mazes_per_round)
            world, keys, records = play(config, playing, seeds, agents, rng, family, shape)
            tag = f"k{agents}" if (family, shape) == ("paper", "rect") else f"{family}_{shape}_k{agents}"
            writer.add_scalar(f"charts/episode_steps_{tag}", float(world.steps.mean()), round_index)
            if records is not None:
                lengths = rollouts(config, playing, world, keys, records)
                n_rollouts += int(records[3].sum())
                replay.append((records[4], records[3], centred_targets(lengths, records[3])))
        writer.add_scalar("charts/rollouts", n_rollouts, round_index)
        views, options, targets = (np.concatenate(f) for f in zip(*replay))
        writer.add_scalar("charts/decisions", len(views), round_index)
        net.train()
        fit(net, optimizer, views, options, targets, config, rng, on_loss)
        net.eval()
        steps = validate(config, net)
        evals.append([round_index, steps])
        writer.add_scalar("eval/steps", steps, round_index)
        if steps < best:
            best = steps
            save_policy(
                out / "best.safetensors", net, {**policy_config, "eval_steps": steps, "eval_round": round_index}
            )
        save_policy(out / "model.safetensors", net, policy_config)
        bar.update(1)
        bar.set_postfix(val=f"{steps:.2f}", best=f"{best:.2f}")
    bar.close()
    writer.close()
    wall = time.perf_counter() - start
    summary = {
        "rounds": config.rounds,
        "decisions": int(sum(len(r[0]) for r in replay)),
        "rollouts": n_rollouts,
        "updates": updates,
        "best_eval": best,
        "evals": evals,
        "wall_seconds": wall,
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def config_from_args(args, size: int, seed: int) -> RolloutConfig:
    """The checked :class:`RolloutConfig` of ``bamax train`` flags (bad input: BamaxError)."""
    from bamax.learner.config import parse_overrides

    for flag in ("episodes", "reward", "resume"):
        if getattr(args, flag, None):
            raise BamaxError(f"--{flag} belongs to the paper recipe (--recipe paper); the bamax recipe has rounds")
    config = RolloutConfig(size=size, seed=seed)
    if args.agents is not None:
        config.agents = str(args.agents)
    for flag in ("family", "shape"):
        if getattr(args, flag, None):
            setattr(config, flag, getattr(args, flag))
    parse_overrides(config, args.set)
    config.check()
    return config


def main(args) -> int:
    """``bamax train`` (recipe ``bamax``): flags -> :class:`RolloutConfig` -> :func:`train`."""
    config = config_from_args(args, args.size, args.seed)  # bad input fails before anything is written
    summary = train(config, args.out)
    print(
        f"trained {config.rounds} rounds in {summary['wall_seconds']:.0f} s ({summary['decisions']} decisions, "
        f"{summary['rollouts']} rollouts, {summary['updates']} updates); best validation steps "
        f"{summary['best_eval']:.2f}; weights in {Path(args.out) / 'best.safetensors'}"
    )
    return 0

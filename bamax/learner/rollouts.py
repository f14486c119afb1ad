"""Training ``bamax``: Q-learning from counterfactual rollouts (approximate policy iteration).

CleanRL style: the hyperparameters are :class:`RolloutConfig` (a docstring per field),
:func:`train` is the loop. Why not the paper's one-step DQN: a move's effect on the team
shows up tens of steps later (a pocket left behind costs a trip back), and one-step TD
on a per-step reward did not learn even the pocket rule in 6 k updates
(docs/learner.md). Here each Q target is measured directly, with the simulator that
centralized training has anyway:

1. **Play** ``mazes_per_round`` training mazes of every size x family x shape x team size
   (by default G12, every family and built-in shape, teams of 1, 2, 4, 8, 16) in lockstep
   with the current policy
   (round 0: the ``pocket`` rule; later rounds: the network), all agents sharing one
   policy, with ``bamax``'s own coordinated backtrack assistance, whole episodes in one
   kernel call (:func:`bamax.runner.play_assigned`). Record, with probability
   ``record_prob``, the decisions where an agent has two or more open unexplored sides free
   of lower-index agents' claims: the move features and the mask.
2. **Counterfactual rollouts**: for each recorded decision and each allowed move ``a``,
   replay that maze from the start with the same policy and tie-break streams, except
   that at that step that agent takes ``a``; the team's episode length ``T_a`` is the
   outcome. The rollouts of a round run as lockstep worlds of ``rollout_batch`` episodes,
   compiled, the forced move being the kernel's override. Because everything but
   ``a`` is held fixed (common random numbers), ``T_a - mean(T)`` is the move's own
   effect on the team: a *difference reward* (per-agent credit) with no reward shaping.
3. **Fit** the shared Q-network on the shared replay of every round so far: the
   centred Q of the allowed moves regresses onto ``-(T_a - mean(T))`` (mean squared
   error, Adam; float64 in a fixed order, :mod:`bamax.learner.fit`). Its greedy policy
   (float32 weights) is the improved policy of the next round.
4. **Validate** on the validation mazes (``validation``: by default the steps relative to the
   pocket rule's on every trained kind with teams of 1, 4, 16); ``best.safetensors`` is the best round.

TensorBoard tags: ``charts/episode_steps_k{K}`` (the playing policy's mean steps, K agents),
``charts/decisions`` (replay size), ``charts/rollouts``, ``losses/q_loss``,
``eval/steps``. Deterministic on any CPU: numpy from one ``Generator``, compiled integer
logic for play and rollouts, the fixed-order float arithmetic of :mod:`bamax.learner.fit` and
of the compiled scorer -- the same command gives the same weights bit for bit. After every
round the run's state is saved (``out/state``), and ``--resume`` continues from it.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text, ensure_dir
from bamax.features.moves import NUM_FEATURES
from bamax.learner.fit import ScorerParams

#: Stream tag of the network's initial weights (apart from the run's own ``default_rng(seed)``).
INIT_STREAM = 1


@dataclass
class RolloutConfig:
    size: int = 12
    """Validation grid G_D, and the training grid unless ``sizes`` names others."""
    sizes: str = ""
    """Training grid sizes, comma-separated (empty: ``size`` alone); every round plays
    ``mazes_per_round`` mazes of each size, family, shape and team size."""
    agents: str = "1,2,4,8,16"
    """Team sizes trained on, each on its own mazes every round. Fewer agents per cell show
    the pocket rule's value (four agents on G10 barely do), more show the spreading (docs/learner.md)."""
    family: str = "paper,perfect,braid,rooms,open"
    """Maze families trained on, comma-separated (:mod:`bamax.maze.families`); every round plays
    ``mazes_per_round`` mazes of each family, shape and team size."""
    shape: str = "rect,hexagon,ring,lshape,blob"
    """Maze shapes trained on, comma-separated (:mod:`bamax.maze.shapes`)."""
    seed: int = 1
    """Seed of everything: network init, training maze seeds, decision sampling, minibatches."""
    rounds: int = 3
    """Policy-iteration rounds (play, rollouts, fit)."""
    mazes_per_round: int = 96
    """Training mazes played per round, size, family, shape and team size (96 x 125 = 12 000)."""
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
    features: int = 13
    """Input columns of the network: the first ``features`` of :mod:`bamax.features.moves`'s table
    (10: the 0.3 release's inputs; 14 adds the communication signal, for ``comm_range`` training)."""
    comm_range: str = "inf"
    """Communication ranges played, comma-separated (integers >= 0 and ``inf``, SPEC section 10):
    every round plays ``mazes_per_round`` mazes of each kind, team size and range, and the ``mix``
    validation covers every range. A finite range plays step by step (several times slower)."""
    stall: float = 0.0
    """Probability that a chosen move is not executed (SPEC section 10), in every episode played."""
    init: str = ""
    """A ``bamax`` checkpoint to start from (``shipped``: the shipped model): round 0 plays it and
    the fit goes on from its weights; columns it does not read start at 0, so the started network
    plays exactly as the checkpoint. Empty: fresh weights, round 0 plays the pocket rule."""
    target_scale: str = "steps"
    """``steps``: targets in steps of the team's episode; ``relative``: divided by the played
    episode's length (percent), so that every maze kind and team size weighs alike in the fit."""
    validation: str = "mix"
    """``paper``: mean steps on ``paper`` mazes with the first team size; ``mix``: the mean over every
    trained family x shape and every ``validation_agents`` team size of the steps relative to the
    pocket rule's (``pocket-assigned``) on the same mazes (below 1: better than the rule)."""
    validation_agents: str = "1,4,16"
    """Team sizes of the ``mix`` validation."""
    rollout_batch: int = 2000
    """Rollout episodes stepped in one lockstep world (memory bound)."""
    eval_mazes: int = 8
    """Validation mazes per evaluation and validation cell (``paper``: in all)."""

    @property
    def team_sizes(self) -> list[int]:
        return _integers("agents", self.agents)

    @property
    def validation_team_sizes(self) -> list[int]:
        return _integers("validation_agents", self.validation_agents)

    @property
    def training_sizes(self) -> list[int]:
        return _integers("sizes", self.sizes) if str(self.sizes).strip() else [self.size]

    @property
    def comm_ranges(self) -> list[int | str]:
        from bamax.core.conditions import check_comm_range

        return [check_comm_range(r.strip()) for r in str(self.comm_range).split(",")]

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
        for name in ("agents", "family", "shape", "comm_range"):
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
            "features": (1, NUM_FEATURES, True),
            "rollout_batch": (1, 1_000_000, True),
            "eval_mazes": (1, 100_000, True),
        }
        check_numbers(self, ranges)
        from bamax.core.conditions import check_stall

        check_stall(self.stall)
        self.comm_ranges  # noqa: B018  (checks every range)
        if self.init:
            _init_weights(self)  # a missing, damaged or mismatched checkpoint fails here, before any write
        for name, allowed in (("target_scale", ("steps", "relative")), ("validation", ("paper", "mix"))):
            if getattr(self, name) not in allowed:
                raise BamaxError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        for size in self.training_sizes:
            check_number("sizes", size, 1, 200, True)
        for size, (family, shape) in itertools.product(self.training_sizes + [self.size], self.maze_kinds):
            cells = int(make_generator(family, size, size, shape).mask_of(0).sum())
            validating = self.validation_team_sizes if self.validation == "mix" else []
            for k in self.team_sizes + validating:
                check_agents(k, cells)


def _integers(name: str, text: str) -> list[int]:
    """The comma-separated integers of a ``RolloutConfig`` field."""
    try:
        values = [int(part) for part in str(text).split(",")]
    except ValueError:
        raise BamaxError(f"{name} must be integers separated by commas, got {text!r}") from None
    return values


# -- one round ----------------------------------------------------------------------------
def _scorer(params: ScorerParams | None):
    """What plays: the pocket rule (round 0, ``None``) or the network's float32 weights."""
    return "pocket" if params is None else params.weights()


def play(
    config: RolloutConfig,
    params: ScorerParams | None,
    seeds: np.ndarray,
    agents: int,
    rng: np.random.Generator,
    family: str = "paper",
    shape: str = "rect",
    size: int | None = None,
    comm_range: int | str = "inf",
):
    """Step 1: play ``seeds`` (grid ``size``, default ``config.size``) with ``agents`` agents and the
    current policy, under ``comm_range`` and ``config.stall``; returns (world, keys, records).

    ``records`` ``(maze, step, agent, options, views)``: each decision with two or more open
    unexplored sides free of lower-index agents' claims, kept with probability ``record_prob``.
    """
    from bamax.core.rng import method_keys
    from bamax.runner import play_assigned
    from bamax.world.lockstep import World

    size = config.size if size is None else size
    world = World.from_seeds(
        size, size, seeds.tolist(), agents, family, shape, comm_range=comm_range, stall=config.stall
    )
    keys = method_keys(config.seed, seeds, "bamax")
    world, found = play_assigned(world, keys, _scorer(params), record=True)
    keep = rng.random(len(found.maze)) < config.record_prob
    if not keep.any():
        return world, keys, None
    return world, keys, tuple(field[keep] for field in found)


def rollouts(config: RolloutConfig, params: ScorerParams | None, world, keys, records) -> np.ndarray:
    """Step 2: ``(n, 6)`` team episode length after each allowed move of each decision (0 elsewhere).

    Each rollout replays its decision's maze from the start with the same policy and tie-break
    streams, except that at that step that agent plays that move (the kernel's override).
    """
    from bamax.runner import play_assigned
    from bamax.world.lockstep import World

    b, step, agent, options, _ = records
    d_index, move = np.nonzero(options)
    lengths = np.zeros(options.shape, dtype=np.float64)
    scorer = _scorer(params)
    threads = rollout_threads()
    # one batch per thread at least, each at most rollout_batch episodes
    batch = max(1, min(config.rollout_batch, -(-d_index.size // threads)))

    def play_batch(part: slice) -> np.ndarray:
        dec, mv = d_index[part], move[part]
        copy = World(  # the same mazes, starts and conditions (the stall draws follow the maze seeds)
            [world.mazes[j] for j in b[dec]], world.starts[b[dec]], comm_range=world.comm_range, stall=world.stall
        )
        override = np.stack([step[dec], agent[dec], mv], axis=1)
        play_assigned(copy, keys[b[dec]], scorer, override=override)
        return copy.steps

    parts = [slice(start, start + batch) for start in range(0, d_index.size, batch)]
    # every episode is played alone (no state shared between batches), so threads change no length
    with ThreadPoolExecutor(threads) as pool:
        for part, steps in zip(parts, pool.map(play_batch, parts)):
            lengths[d_index[part], move[part]] = steps
    return lengths


def rollout_threads() -> int:
    """Threads that play rollout batches at once: the machine's cores (``BAMAX_THREADS`` overrides);
    the compiled episodes release the GIL. The result is the same for any number."""
    import os

    value = os.environ.get("BAMAX_THREADS", "")
    return max(1, int(value)) if value.isdigit() else max(1, len(os.sched_getaffinity(0)))


def fit(params, views, options, targets, config: RolloutConfig, rng) -> np.ndarray:
    """Step 3: ``epochs`` passes (minibatches in ``rng``'s order) of :func:`bamax.learner.fit.fit_epoch`;
    returns every update's loss."""
    from bamax.learner.fit import fit_epoch

    losses = [
        fit_epoch(params, views, options, targets, rng.permutation(len(views)), config.batch_size, config.learning_rate)
        for _ in range(config.epochs)
    ]
    return np.concatenate(losses)


def centred_targets(lengths: np.ndarray, options: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """``-(T_a - mean_a T)`` over each decision's allowed moves, 0 elsewhere; divided by ``scale``
    ``(n,)`` when given (``target_scale="relative"``: 100 / the played episode's length)."""
    mean = (lengths * options).sum(1, keepdims=True) / options.sum(1, keepdims=True)
    targets = np.where(options, mean - lengths, 0.0)
    return targets if scale is None else targets / scale[:, None]


def validate(config: RolloutConfig, params: ScorerParams | None, baseline: np.ndarray | None = None) -> float:
    """Step 4, the checkpoint choice (lower is better): ``validation="paper"``, the mean steps on the
    ``paper`` validation mazes with the first team size; ``"mix"``, the mean over every trained
    family x shape, ``validation_agents`` team size and communication range of mean steps / the
    pocket rule's (``baseline``, :func:`validation_steps` of ``None``)."""
    if config.validation == "paper":
        return float(validation_steps(config, params, [("paper", "rect")], config.team_sizes[:1])[0])
    steps = validation_steps(config, params, config.maze_kinds, config.validation_team_sizes, config.comm_ranges)
    assert baseline is not None
    return float(np.mean(steps / baseline))


def validation_steps(
    config: RolloutConfig, params: ScorerParams | None, kinds, team_sizes, comm_ranges=("inf",)
) -> np.ndarray:
    """Mean steps of the greedy policy (``None``: the pocket rule) on the validation mazes of each
    ``kinds`` x ``team_sizes`` x ``comm_ranges`` cell, at grid ``size``, with ``config.stall``."""
    from bamax.core.seeds import validation_seeds
    from bamax.explorers.learned import assigned_explorer
    from bamax.runner import run_method

    means = []
    for (family, shape), agents, comm_range in itertools.product(kinds, team_sizes, comm_ranges):
        explorer = assigned_explorer(_scorer(params))
        seeds = validation_seeds(config.eval_mazes)
        world = run_method(
            explorer, config.size, config.size, seeds, agents, family=family, shape=shape, comm_range=comm_range,
            stall=config.stall,
        )  # fmt: skip
        means.append(float(world.steps.mean()))
    return np.array(means)


# -- the command --------------------------------------------------------------------------
STATE_FORMAT = "bamax-rollouts-state/1"


@dataclass
class RunState:
    """Everything a run carries from one round to the next (saved after every round, for ``--resume``)."""

    params: ScorerParams
    """The network's weights and Adam state."""
    rng: np.random.Generator
    """The one stream of mazes, decision sampling and minibatch orders."""
    replay: list = dataclasses.field(default_factory=list)
    """``(views, options, targets)`` of every round so far."""
    rounds_done: int = 0
    updates: int = 0
    rollouts: int = 0
    best: float = float("inf")
    evals: list = dataclasses.field(default_factory=list)
    recent_losses: list = dataclasses.field(default_factory=list)
    """The last (at most 100) losses, for the TensorBoard means."""
    wall_seconds: float = 0.0


def save_state(out: Path, state: RunState) -> None:
    """Write ``out/state`` atomically: the arrays first, then ``latest.json`` naming them (the commit)."""
    import io

    from bamax.core.files import atomic_write_bytes

    state_dir = ensure_dir(out / "state")
    tag = f"round{state.rounds_done}"
    views, options, targets = (np.concatenate(f) for f in zip(*state.replay))
    p = state.params
    buf = io.BytesIO()
    np.savez(buf, theta=p.theta, adam_m=p.adam_m, adam_v=p.adam_v, views=views, options=options, targets=targets)
    atomic_write_bytes(state_dir / f"state-{tag}.npz", buf.getvalue())
    latest = {
        "format": STATE_FORMAT,
        "tag": tag,
        "rng": state.rng.bit_generator.state,
        "adam": [p.adam_t, *p.adam_powers],
        **{
            name: getattr(state, name)
            for name in ("rounds_done", "updates", "rollouts", "best", "evals", "recent_losses", "wall_seconds")
        },
    }
    atomic_write_text(state_dir / "latest.json", json.dumps(latest) + "\n")
    for old in state_dir.glob("state-*.npz"):
        if old.name != f"state-{tag}.npz":
            old.unlink(missing_ok=True)


def load_state(out: Path, config: RolloutConfig) -> RunState:
    """The state :func:`save_state` wrote last; a missing or damaged one is a CheckpointError."""
    from bamax.core.errors import CheckpointError

    state_dir = out / "state"
    try:
        latest = json.loads((state_dir / "latest.json").read_text())
        if latest.get("format") != STATE_FORMAT:
            raise ValueError(f"format {latest.get('format')!r}")
        with np.load(state_dir / f"state-{latest['tag']}.npz", allow_pickle=False) as saved:
            arrays = {k: saved[k] for k in saved.files}
        adam_t, *powers = latest["adam"]
        params = ScorerParams(
            config.features, (config.hidden, config.hidden), arrays["theta"], arrays["adam_m"], arrays["adam_v"]
        )
        params.adam_t, params.adam_powers = int(adam_t), (float(powers[0]), float(powers[1]))
        rng = np.random.default_rng()
        rng.bit_generator.state = latest["rng"]
        replay = [(arrays["views"], arrays["options"], arrays["targets"])]
        counters = {k: latest[k] for k in ("rounds_done", "updates", "rollouts", "best", "evals", "wall_seconds")}
        return RunState(params, rng, replay, recent_losses=list(latest["recent_losses"]), **counters)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CheckpointError(f"no complete training state to resume from in {state_dir} ({exc})") from None


def initial_params(config: RolloutConfig) -> ScorerParams:
    """Round 0's weights: drawn from the run's seed, or the ``init`` checkpoint's, widened to
    ``config.features`` inputs with zero weights on the columns it does not read."""
    hidden = (config.hidden, config.hidden)
    if not config.init:
        return ScorerParams.initial(config.features, hidden, np.random.default_rng([config.seed, INIT_STREAM]))
    weights = _init_weights(config)
    w1 = np.zeros((config.hidden, config.features))
    w1[:, : weights.w1.shape[1]] = weights.w1
    parts = [w1, weights.b1, weights.w2, weights.b2, weights.w3, weights.b3]
    return ScorerParams(config.features, hidden, np.concatenate([np.asarray(p, np.float64).reshape(-1) for p in parts]))


def _init_weights(config: RolloutConfig):
    """The ``init`` checkpoint's weights (validated as any checkpoint), or a BamaxError when its
    shape does not fit the run's ``hidden`` and ``features``."""
    from bamax.explorers.learned import load_move_weights

    if not isinstance(config.init, str):
        raise BamaxError(f"init must be a checkpoint path, shipped or empty, got {type(config.init).__name__}")
    weights, _ = load_move_weights(None if config.init == "shipped" else config.init)
    features, widths = weights.w1.shape[1], (weights.w1.shape[0], weights.w2.shape[0])
    if widths != (config.hidden, config.hidden) or features > config.features:
        raise BamaxError(
            f"init {config.init}: its network has {features} inputs and hidden widths {widths}; this run trains "
            f"{config.features} inputs and hidden {config.hidden} (set hidden and features to match)"
        )
    return weights


def train(
    config: RolloutConfig, out: str | Path, progress: bool = True, resume: bool = False, stop_after: int | None = None
) -> dict:
    """Run every round into folder ``out``; returns the summary (also ``out/summary.json``).

    ``resume`` continues from the last finished round saved in ``out/state`` (the same tensors
    as a run never stopped); ``stop_after`` ends the run after that many rounds, as if killed.
    """
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from bamax.core.seeds import training_seeds
    from bamax.models.checkpoint import save_policy

    config.check()
    out = ensure_dir(out)
    if resume and (out / "state" / "latest.json").exists():
        state = load_state(out, config)
    else:  # a run killed before its first round kept nothing: start afresh
        atomic_write_text(out / "config.json", json.dumps(dataclasses.asdict(config), indent=2) + "\n")
        rng = np.random.default_rng(config.seed)
        state = RunState(initial_params(config), rng)
    rng, params = state.rng, state.params
    writer = SummaryWriter(str(out / "tb"))
    start = time.perf_counter() - state.wall_seconds
    policy_config = {"recipe": "bamax", **dataclasses.asdict(config), "mask": "unexplored", "assistance": "assigned"}

    def log_losses(losses: np.ndarray) -> None:
        for loss in losses.tolist():
            state.updates += 1
            state.recent_losses = [*state.recent_losses[-99:], loss]
            if state.updates % 100 == 0:
                writer.add_scalar("losses/q_loss", float(np.mean(state.recent_losses)), state.updates)

    bar = tqdm(total=config.rounds, initial=state.rounds_done, unit="round", disable=not progress, dynamic_ncols=True)
    baseline = None
    if config.validation == "mix":  # the pocket rule's steps on the validation cells: computed, not saved
        baseline = validation_steps(config, None, config.maze_kinds, config.validation_team_sizes, config.comm_ranges)
    sizes, ranges = config.training_sizes, config.comm_ranges
    combos = list(itertools.product(sizes, config.maze_kinds, config.team_sizes, ranges))
    for round_index in range(state.rounds_done, config.rounds if stop_after is None else stop_after):
        playing = None if round_index == 0 and not config.init else params
        for size, (family, shape), agents, comm_range in combos:
            seeds = training_seeds(rng, config.mazes_per_round)
            world, keys, records = play(config, playing, seeds, agents, rng, family, shape, size, comm_range)
            tag = f"k{agents}" if (family, shape) == ("paper", "rect") else f"{family}_{shape}_k{agents}"
            tag = tag if len(sizes) == 1 else f"g{size}_{tag}"
            tag = tag if ranges == ["inf"] else f"{tag}_r{comm_range}"
            writer.add_scalar(f"charts/episode_steps_{tag}", float(world.steps.mean()), round_index)
            if records is not None:
                lengths = rollouts(config, playing, world, keys, records)
                state.rollouts += int(records[3].sum())
                scale = world.steps[records[0]] / 100.0 if config.target_scale == "relative" else None
                state.replay.append((records[4], records[3], centred_targets(lengths, records[3], scale)))
        writer.add_scalar("charts/rollouts", state.rollouts, round_index)
        views, options, targets = (np.concatenate(f) for f in zip(*state.replay))
        state.replay = [(views, options, targets)]
        writer.add_scalar("charts/decisions", len(views), round_index)
        log_losses(fit(params, views, options, targets, config, rng))
        steps = validate(config, params, baseline)
        state.evals.append([round_index, steps])
        writer.add_scalar("eval/steps", steps, round_index)
        if steps < state.best:
            state.best = steps
            save_policy(
                out / "best.safetensors", params, {**policy_config, "eval_steps": steps, "eval_round": round_index}
            )
        save_policy(out / "model.safetensors", params, policy_config)
        state.rounds_done = round_index + 1
        state.wall_seconds = time.perf_counter() - start
        save_state(out, state)
        bar.update(1)
        bar.set_postfix(val=f"{steps:.2f}", best=f"{state.best:.2f}")
    bar.close()
    writer.close()
    summary = {
        "rounds": state.rounds_done,
        "decisions": int(sum(len(r[0]) for r in state.replay)),
        "rollouts": state.rollouts,
        "updates": state.updates,
        "best_eval": state.best,
        "evals": state.evals,
        "wall_seconds": time.perf_counter() - start,
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def config_from_args(args, size: int, seed: int) -> RolloutConfig:
    """The checked :class:`RolloutConfig` of ``bamax train`` flags (bad input: BamaxError)."""
    from bamax.learner.config import parse_overrides

    for flag in ("episodes", "reward"):
        if getattr(args, flag, None):
            raise BamaxError(f"--{flag} belongs to the paper recipe (--recipe paper); the bamax recipe has rounds")
    config = RolloutConfig(size=size, seed=seed)
    if args.agents is not None:
        config.agents = str(args.agents)
    for flag in ("family", "shape", "comm_range", "stall"):
        if getattr(args, flag, None) is not None:
            setattr(config, flag, getattr(args, flag))
    parse_overrides(config, args.set)
    config.check()
    return config


def resumed_config(args) -> RolloutConfig:
    """``--resume``: the run folder's own ``config.json``, with ``--set`` overrides (e.g. more rounds)."""
    from bamax.learner.config import parse_overrides

    saved = Path(args.out) / "config.json"
    try:
        fields = json.loads(saved.read_text())
        config = RolloutConfig(**fields)
    except FileNotFoundError:
        raise BamaxError(f"nothing to resume in {args.out} (no config.json)") from None
    except (OSError, ValueError, TypeError) as exc:
        raise BamaxError(f"cannot read {saved}: {exc}") from None
    parse_overrides(config, args.set)
    config.check()
    return config


def main(args) -> int:
    """``bamax train`` (recipe ``bamax``): flags -> :class:`RolloutConfig` -> :func:`train` (or resume)."""
    # bad input fails before anything is written
    size = RolloutConfig.size if args.size is None else args.size
    config = resumed_config(args) if args.resume else config_from_args(args, size, args.seed)
    summary = train(config, args.out, resume=args.resume)
    print(
        f"trained {config.rounds} rounds in {summary['wall_seconds']:.0f} s ({summary['decisions']} decisions, "
        f"{summary['rollouts']} rollouts, {summary['updates']} updates); best validation steps "
        f"{summary['best_eval']:.2f}; weights in {Path(args.out) / 'best.safetensors'}"
    )
    return 0

"""The learned explorers: ``bamax-paper`` (the paper's system), ``bamax`` (this project's best).

``bamax-paper`` (SPEC section 5): the paper's Q-network (:mod:`bamax.models.paper_network`,
its six sub-states and 18-value local observation, trained by the paper's DQN with its
reward) picks the move while an agent has an open side onto an unexplored cell;
otherwise **backtrack assistance** takes over: A* over the shared known graph to the
nearest unexplored cell. It is :class:`~bamax.explorers.assisted.AssistedExplorer`
with the network as its policy, so it shares the stuck, give-way and convoy rules of
``nearest-frontier`` and ``pocket`` and their coverage guarantee for any weights.

**A finite communication range** (SPEC section 10, docs/conditions.md): every learned
method decides from each agent's own map. The network's inputs (images, local
observation, move features) are computed on ``World.as_seen_by(i)`` per agent
(:func:`bamax.explorers.assisted.own_views`); the searches read the agent's own row;
``bamax``'s claims and coordinated assistance stay within a merge group
(:mod:`bamax.explorers.assisted`).

``bamax``: the move scorer :class:`~bamax.models.move_scorer.MoveQNetwork` (egocentric,
rotation-aligned views of each move, :mod:`bamax.features.moves`; trained by
counterfactual rollouts, :mod:`bamax.learner.rollouts`) picks among the open unexplored
sides, and the backtrack assistance is **coordinated**: stuck agents are matched to
distinct frontier cells (:func:`~bamax.explorers.assisted.assigned_assistance`).
``pocket-assigned`` and ``random-assigned`` are the same explorer with the network
replaced by the pocket rule or a seeded random choice (the ablation that shows what the
network adds).

``bamax-no-backtrack``: the paper's network decides every move (the paper's argument for
the assistance made measurable; it may loop and hit the step cap).

**Action masking (the paper is silent).** ``mask="unexplored"`` (the default) restricts
the network's argmax to open sides onto unexplored cells, so the network only chooses
*which* unexplored neighbour to take; every move it makes then explores a new cell (or
bumps into an agent that took the cell first in the same step), which is also what makes
full coverage certain for any weights. ``mask="open"`` restricts it to open sides
(walls are visible: the agent stands on an explored cell), ``mask="none"`` is the raw
argmax over all six. Where the chosen mask allows nothing (no-backtrack variant with no
unexplored neighbour), the open sides are used. docs/learner.md gives the measurements.

Inference. ``bamax`` needs no torch: its weights are read with ``safetensors.numpy``
(:func:`load_move_weights`, checked against the file's architecture) and whole episodes
run compiled (:mod:`bamax.explorers.assigned_episodes`); the step-by-step path
(:class:`MovePolicy`, used by the environments' teammates, agent failures and the stress
test) calls the same compiled features and scorer, so both paths agree exactly. A torch
``MoveQNetwork`` (training) is accepted too and turned into arrays
(:func:`bamax.models.move_weights.weights_from_network`). ``bamax-paper`` runs one batched
forward pass per step (``torch.inference_mode``) over the deciding agents that have two or
more allowed moves (one allowed move is taken whatever Q says), with the numbers of
:meth:`~bamax.models.paper_network.BamaxQNetwork.forward_parts` bit for bit
(:func:`scored_q`, :mod:`bamax.models.paper_inference`): the per-maze branches (explored,
unexplored, walls are shared by a maze's agents) once per maze, the position branches
straight from the agents' cells, every sum torch's own call on the same operands.
:func:`network_inputs` is the plain path the tests compare it with.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import cast

import numpy as np

from bamax.explorers.assigned_episodes import NETWORK, Recorder, Scorer
from bamax.explorers.assisted import PATIENCE, AssistedExplorer, own_views
from bamax.explorers.base import Explorer
from bamax.models.move_weights import as_weights, move_scores
from bamax.search.bfs import STAY, nearest_unexplored_step

MASKS = ("unexplored", "open", "none")
MODELS = Path(__file__).resolve().parent.parent / "models"
#: ``bamax``'s shipped move scorer and ``bamax-paper``'s shipped network (both trained on G10).
SHIPPED_MODEL = MODELS / "bamax_g12.safetensors"
#: ``bamax``'s shipped move scorer for a communication range ``1 <= R < inf`` (trained under
#: ranges 0-8 and inf; docs/conditions.md, "Training with a communication range").
RANGE_MODEL = MODELS / "bamax_g12_comm.safetensors"


def uses_range_model(comm_range: object) -> bool:
    """Whether ``bamax``'s default model under ``comm_range`` is :data:`RANGE_MODEL`: a finite
    range of at least 1. With ``R = 0`` nobody ever merges, and the shipped model, whose agents
    keep apart, explores faster than the range model (measured; docs/conditions.md)."""
    return comm_range != "inf" and int(cast(int, comm_range)) >= 1


PAPER_MODEL = MODELS / "bamax_paper_g10.safetensors"


@lru_cache(maxsize=8)
def _cached_policy(path: str, mtime: float):
    from bamax.models.checkpoint import load_policy

    return load_policy(path)


def load_network(checkpoint=None, default: Path = PAPER_MODEL, architecture: str = "bamax-q"):
    """``(network, config)`` of ``checkpoint`` (default: ``default``), cached per file.

    The network must be of ``architecture`` (``bamax-q``: the paper's; ``bamax-move-q``:
    ``bamax``'s), else a :class:`~bamax.core.errors.CheckpointError` says which method it fits.
    """
    from bamax.core.errors import CheckpointError

    network, config = _read(default if checkpoint is None else checkpoint, shipped=checkpoint is None)
    found = network_architecture(network)
    if found != architecture:
        fits = {"bamax-q": "bamax-paper", "bamax-move-q": "bamax"}[found]
        path = default if checkpoint is None else checkpoint
        raise CheckpointError(f"checkpoint {path} holds a {found} network (a {fits} policy), not {architecture}")
    return network, config


def _read(path, shipped: bool = False):
    """``(network, config)`` of the checkpoint file ``path``, cached per file and change time."""
    path = _existing(path, shipped)
    return _cached_policy(str(path.resolve()), path.stat().st_mtime)


def _existing(path, shipped: bool) -> Path:
    from bamax.core.errors import CheckpointError

    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"{'the shipped model' if shipped else 'checkpoint'} {path} does not exist")
    return path


def load_move_weights(checkpoint=None):
    """``(weights, config)`` of ``bamax``'s move scorer (default: the shipped one) as numpy
    arrays, cached per file: no torch. A file of another architecture is a CheckpointError
    that says which method it fits."""
    from bamax.core.errors import CheckpointError

    path = Path(SHIPPED_MODEL if checkpoint is None else checkpoint)
    if not path.exists():
        raise CheckpointError(f"{'the shipped model' if checkpoint is None else 'checkpoint'} {path} does not exist")
    found = _architecture_name(path)
    if found != "bamax-move-q":
        _read(path)  # a defect of the file itself is reported first (a paper network: read with torch)
        raise CheckpointError(f"checkpoint {path} holds a {found} network (a bamax-paper policy), not bamax-move-q")
    return _cached_weights(str(path.resolve()), path.stat().st_mtime)


def _architecture_name(path) -> str:
    """The architecture a policy file declares, read once per file and change time."""
    path = Path(path)
    if not path.exists():
        from bamax.models.checkpoint import architecture_name

        return architecture_name(path)  # its CheckpointError names the missing file
    return _cached_architecture(str(path.resolve()), path.stat().st_mtime)


@lru_cache(maxsize=8)
def _cached_architecture(path: str, mtime: float) -> str:
    from bamax.models.checkpoint import architecture_name

    return architecture_name(path)


@lru_cache(maxsize=8)
def _cached_weights(path: str, mtime: float):
    from bamax.models.checkpoint import load_move_weights as load

    return load(path)


def network_architecture(network) -> str:
    """``bamax-move-q`` for ``bamax``'s move scorer, ``bamax-q`` for the paper's network."""
    return network.architecture()["name"] if hasattr(network, "architecture") else "bamax-q"


#: Each learned method's shipped checkpoint and the architecture it needs.
LEARNED = {
    "bamax": (SHIPPED_MODEL, "bamax-move-q"),
    "bamax-paper": (PAPER_MODEL, "bamax-q"),
    "bamax-no-backtrack": (PAPER_MODEL, "bamax-q"),
}


def checkpoint_for(method: str, checkpoint=None, comm_range: object = "inf") -> Path | None:
    """The checkpoint ``method`` runs on: ``checkpoint`` if it holds that method's kind of
    network (``--checkpoint`` serves every learned method it fits), else the shipped one
    (``bamax`` under a finite ``comm_range``: :data:`RANGE_MODEL`); None for a method that
    learns nothing. An unreadable file is a CheckpointError."""
    if method not in LEARNED:
        return None
    default, architecture = LEARNED[method]
    if method == "bamax" and uses_range_model(comm_range):
        default = RANGE_MODEL
    if checkpoint is None:
        return default
    found = _architecture_name(checkpoint)
    if found == "bamax-move-q":
        load_move_weights(checkpoint)  # the whole file checked, without torch
    else:
        _read(checkpoint)  # a paper network: checked by building it (torch)
    return Path(checkpoint) if found == architecture else default


def action_mask(world, mask: str) -> np.ndarray:
    """``(B, k, 6) bool``: the moves the network may choose under ``mask``."""
    sides = world.own_open_sides()
    if mask == "none":
        return np.ones_like(sides)
    if mask == "open":
        return sides
    unexplored = world.open_unexplored_sides()
    return np.where(unexplored.any(-1, keepdims=True), unexplored, sides)


def network_inputs(net, world, which: np.ndarray, wall_bytes: np.ndarray | None = None):
    """Inputs of :meth:`BamaxQNetwork.forward_parts` for agents ``which`` ``(B, k)``.

    ``shared (b, 8, S, S)`` for the mazes with a deciding agent, ``positions (n, 2, S, S)``
    (own, others), ``local (n, 18)`` and ``maze (n,)`` (row of ``shared``), agents in
    row-major order of ``which``. (The plain path, as training and the tests use it;
    :func:`greedy_actions` computes the same numbers with less work.)
    """
    import torch

    from bamax.features.observation import known_walls, local_observation, seen_cells, shared_images

    mazes = np.nonzero(which.any(1))[0]
    sub_which = which[mazes]
    shared = shared_images(seen_cells(world)[mazes], known_walls(world, wall_bytes)[mazes], world.rows, world.cols)
    shared = net.reshape(torch.from_numpy(shared))
    b_index, agent = np.nonzero(sub_which)
    pos = torch.from_numpy(world.pos[mazes].astype(np.int64))
    own_all = net.reshape.point_images(pos, world.rows, world.cols)  # (b, k, S, S)
    b_t, a_t = torch.from_numpy(b_index), torch.from_numpy(agent)
    own = own_all[b_t, a_t]
    other = own_all.sum(1)[b_t] - own
    positions = torch.stack([own, other], dim=1)
    local = torch.from_numpy(local_observation(world, net.local_size > 18)[mazes][sub_which])
    return shared, positions, local, b_t


def scored_q(net, world, which: np.ndarray, rows: np.ndarray, wall_bytes=None, work=None):
    """``(len(rows), 6)``: Q of rows ``rows`` of the agents ``which`` (row-major order), the
    values ``forward_parts(*network_inputs(...))`` gives them, bit for bit.

    The shared images are built only for the mazes of ``rows``, padded to
    :data:`~bamax.models.paper_inference.MIN_ROWS` mazes if there are more
    (:func:`~bamax.models.paper_inference.rows_to_score`), straight from the maps
    (:func:`~bamax.models.paper_inference.resized_shared`); the position branches straight
    from the agents' cells (:func:`~bamax.models.paper_inference.position_maps`).
    ``work``: a :class:`~bamax.models.paper_inference.Workspace` reused between calls.
    Call under ``torch.inference_mode()``.
    """
    import torch

    from bamax.features.observation import local_observation, maze_wall_bytes, seen_cells
    from bamax.models import paper_inference as fast

    work = fast.Workspace() if work is None else work
    mazes = np.nonzero(which.any(1))[0]
    b_index, agent = (index[rows] for index in np.nonzero(which[mazes]))
    local = local_observation(world, net.local_size > 18)[mazes[b_index], agent]
    used = fast.rows_to_score(np.isin(np.arange(len(mazes)), b_index))
    walls = maze_wall_bytes(world) if wall_bytes is None else wall_bytes
    shared = fast.resized_shared(net, seen_cells(world), walls, mazes[used], world.rows, world.cols, work)
    row_of = np.zeros(len(mazes), dtype=np.int64)
    row_of[used] = np.arange(len(used))
    pos = world.pos[mazes].astype(np.int64)
    maps_agent = fast.position_maps(net, pos, b_index, agent, world.rows, world.cols, work)
    maze = torch.from_numpy(row_of[b_index])
    return fast.q_from_agent_maps(net, shared, maps_agent, torch.from_numpy(local), maze, work)


def greedy_actions(net, world, which: np.ndarray, mask: str, wall_bytes=None, work=None) -> np.ndarray:
    """``(n,)`` the masked argmax of Q for agents ``which`` (row-major order of ``which``).

    Q is computed only where it is read: an agent with one allowed move takes it (the
    argmax of one finite value), the others' Q comes from :func:`scored_q` on a batch that
    gives each of them the bits of the full batch
    (:func:`~bamax.models.paper_inference.rows_to_score`), where this processor and torch's
    thread count keep a row's bits in any such batch
    (:func:`~bamax.models.paper_inference.dropping_rows_is_exact`); elsewhere every row.
    """
    import torch

    from bamax.models.paper_inference import dropping_rows_is_exact, rows_to_score

    if not which.any():
        return np.zeros(0, dtype=np.int64)
    allowed = action_mask(world, mask)[which]
    choice = allowed.argmax(-1)  # the one allowed move (0 where none: the argmax of all -inf)
    # Where a row's bits could depend on the batch (checked once per process: several torch
    # threads do, measured), every row is computed, the batch of the plain path.
    exact = dropping_rows_is_exact(net.image_size, net.local_size)
    needed = allowed.sum(-1) >= 2 if exact else np.ones(len(allowed), dtype=bool)
    rows = rows_to_score(needed)
    if len(rows):
        with torch.inference_mode():
            q = scored_q(net, world, which, rows, wall_bytes, work).numpy()
        choice[rows] = np.where(allowed[rows], q, -np.inf).argmax(-1)
    return choice


def backtrack_steps(world, which: np.ndarray, keys) -> np.ndarray:
    """Planner moves used while *training*: around other agents if possible, else through them.

    (Training predates the shared give-way rule; it is kept so that the documented
    command re-creates the shipped model exactly. Evaluation uses :meth:`BamaxExplorer.act`.)
    """
    around = nearest_unexplored_step(world, which, keys=keys, blocked=world.occupied)
    through = nearest_unexplored_step(world, which & (around == STAY), keys=keys)
    return np.where(around != STAY, around, through)


class NetworkPolicy:
    """The Q-network as a policy of :class:`AssistedExplorer`: masked argmax for ``deciding``."""

    def __init__(self, network, mask: str):
        self.network, self.mask = network, mask

    def reset(self, world, keys) -> None:
        from bamax.features.observation import maze_wall_bytes
        from bamax.models.paper_inference import Workspace

        self.wall_bytes = maze_wall_bytes(world)
        self.work = Workspace()  # the inference buffers, reused step after step

    def __call__(self, world, deciding: np.ndarray) -> np.ndarray:
        actions = np.full(deciding.shape, STAY, dtype=np.int64)
        for view, which in own_views(world, deciding):
            actions[which] = greedy_actions(self.network, view, which, self.mask, self.wall_bytes, self.work)
        return actions


class MovePolicy:
    """``bamax``'s move scorer as a policy: the best-scored open unexplored side of ``deciding`` agents.

    ``network``: :class:`~bamax.models.move_weights.MoveWeights` or a torch ``MoveQNetwork``
    (training's; its parameters are read again at each ``reset``, so a network trained in
    place plays its new weights). Scores are compiled (:func:`bamax.models.move_weights.move_scores`),
    the very numbers the compiled episodes compute (``compiled_scorer``).
    """

    def __init__(self, network):
        self.network = network
        self.weights = as_weights(network)

    def reset(self, world, keys) -> None:
        self.weights = as_weights(self.network)

    @property
    def compiled_scorer(self) -> Scorer:
        return Scorer(NETWORK, self.weights)

    def scores(self, world, deciding: np.ndarray) -> np.ndarray:
        """``(B, k, 6)`` float32: Q of every move of the ``deciding`` agents (0 elsewhere), each
        agent's features on its own map with a finite communication range
        (:func:`bamax.explorers.assisted.own_views`)."""
        if getattr(world, "known", None) is None:
            return move_scores(world, deciding, self.weights)
        scores = np.zeros((world.num_mazes, world.num_agents, 6), dtype=np.float32)
        for view, which in own_views(world, deciding):
            scores[which] = move_scores(view, which, self.weights)[which]
        return scores

    def __call__(self, world, deciding: np.ndarray) -> np.ndarray:
        allowed = world.open_unexplored_sides()
        best = np.where(allowed, self.scores(world, deciding), -np.inf).argmax(-1)
        return np.where(deciding & allowed.any(-1), best, STAY)


#: The move scorers of the assigned explorers by name (:func:`assigned_explorer`).
RULE_SCORERS = ("pocket", "pocket-one-step", "random")


def assigned_explorer(scorer, override: np.ndarray | None = None, record: bool = False, **options) -> AssistedExplorer:
    """The explorer of ``bamax`` / ``pocket-assigned`` / ``random-assigned`` with its training hooks.

    ``scorer``: :class:`~bamax.models.move_weights.MoveWeights` or a torch ``MoveQNetwork``
    (the network), ``"pocket"`` (round 0 of training), ``"pocket-one-step"`` or ``"random"``.
    ``override`` ``(B, 3)`` int64 rows ``(step, agent, move)``, step -1 for none: at that step,
    if that agent is deciding, it plays ``move`` (when no lower-index agent claimed that cell).
    ``record``: keep every decision with two or more free open unexplored sides in
    ``explorer.recorder`` (``explorer.recorder.records()`` after the episode). Compiled and
    step-by-step play (failure steps, ``on_step``) apply both hooks alike.
    Play it with :func:`bamax.runner.run_world` (or :func:`bamax.runner.play_assigned`).
    """
    from bamax.explorers.assisted import first_unexplored_policy
    from bamax.explorers.pocket import pocket_policy

    policy: MovePolicy | first_unexplored_policy | pocket_policy
    if isinstance(scorer, str):
        if scorer not in RULE_SCORERS:
            raise ValueError(f"unknown scorer {scorer!r}; choose from: network weights, {', '.join(RULE_SCORERS)}")
        policy = first_unexplored_policy() if scorer == "random" else pocket_policy(lookahead=scorer == "pocket")
    else:
        policy = MovePolicy(scorer)
    explorer = AssistedExplorer(policy, assistance="assigned", claims=True, name="bamax", **options)
    if override is not None:
        override = np.ascontiguousarray(override, dtype=np.int64)
        if override.ndim != 2 or override.shape[1] != 3:
            raise ValueError(f"override must be (B, 3) rows (step, agent, move), got shape {override.shape}")
    explorer.override = override
    explorer.recorder = Recorder() if record else None
    explorer.own_maps = True  # as bamax: every rule reads the agent's own map
    return explorer


def _policy_setup(checkpoint, network, mask, threads):
    from bamax.core.errors import BamaxError

    config: dict = {}
    if network is None:
        network, config = load_network(checkpoint)
    mask = mask or config.get("config", {}).get("mask", "unexplored")
    if mask not in MASKS:
        raise BamaxError(f"unknown action mask {mask!r}; choose from: {', '.join(MASKS)}")
    if threads is not None:
        import torch

        torch.set_num_threads(threads)
    return NetworkPolicy(network, mask), config


class BamaxPaperExplorer(AssistedExplorer):
    """``bamax-paper``: the paper's network explores, A* backtrack assistance gets agents unstuck.

    ``checkpoint=None`` loads the shipped model (``bamax/models/bamax_paper_g10.safetensors``),
    ``network=`` uses an in-memory :class:`~bamax.models.paper_network.BamaxQNetwork`.
    """

    name = "bamax-paper"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(
        self,
        checkpoint=None,
        network=None,
        mask: str | None = None,
        threads: int | None = 1,
        patience: int = PATIENCE,
        stall_limit: int | None = None,
    ):
        policy, self.config = _policy_setup(checkpoint, network, mask, threads)
        super().__init__(policy, patience=patience, stall_limit=stall_limit)
        self.network, self.mask = policy.network, policy.mask

    @classmethod
    def check_options(cls, checkpoint=None, mask: str | None = None, **others) -> None:
        """Refuse what building it would refuse (a missing, corrupt or other network's
        checkpoint, an unknown mask) without importing torch: ``bamax benchmark`` checks its
        methods in the process that then forks its workers, which must not hold torch."""
        from importlib.util import find_spec

        from bamax.core.errors import BamaxError, CheckpointError
        from bamax.models.checkpoint import architecture_name, check_paper_policy

        if others or find_spec("torch") is None:  # anything else: as building it decides
            cls(checkpoint=checkpoint, mask=mask, **others)
            return
        path = _existing(PAPER_MODEL if checkpoint is None else checkpoint, shipped=checkpoint is None)
        found = architecture_name(path)
        if found != "bamax-q":
            raise CheckpointError(f"checkpoint {path} holds a {found} network (a bamax policy), not bamax-q")
        mask = mask or check_paper_policy(path).get("config", {}).get("mask", "unexplored")
        if mask not in MASKS:
            raise BamaxError(f"unknown action mask {mask!r}; choose from: {', '.join(MASKS)}")


class BamaxExplorer(AssistedExplorer):
    """``bamax``: the move scorer explores, coordinated backtrack assistance gets agents unstuck.

    ``checkpoint=None`` loads the shipped models: ``bamax/models/bamax_g12.safetensors`` plays
    the shared map (``comm_range`` inf) and ``R = 0``, ``bamax/models/bamax_g12_comm.safetensors``,
    trained under communication ranges, a world with a range ``1 <= R < inf`` (chosen at
    ``reset``: :func:`uses_range_model`; docs/conditions.md). ``checkpoint=`` plays that file
    under every condition, ``network=`` an in-memory :class:`~bamax.models.move_scorer.MoveQNetwork`.
    """

    name = "bamax"
    compiled_code = "assigned_episodes"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(
        self,
        checkpoint=None,
        network=None,
        threads: int | None = 1,
        patience: int = PATIENCE,
        stall_limit: int | None = None,
    ):
        self.config: dict = {}
        #: whether the model follows the world's condition (the shipped pair, ``reset``)
        self.by_condition = network is None and checkpoint is None
        if network is None:
            network, self.config = load_move_weights(checkpoint)
        # (``threads``: kept for the command line; inference is compiled and single-threaded)
        super().__init__(
            MovePolicy(network), patience=patience, stall_limit=stall_limit, assistance="assigned", claims=True
        )
        self.network = network

    def reset(self, world, keys) -> None:
        if self.by_condition:
            network, self.config = load_move_weights(checkpoint_for("bamax", comm_range=world.comm_range))
            self.network = cast(MovePolicy, self.policy).network = network
        super().reset(world, keys)


class PocketAssignedExplorer(AssistedExplorer):
    """``pocket-assigned``: ``bamax`` with its network replaced by the pocket rule."""

    name = "pocket-assigned"
    compiled_code = "assigned_episodes"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(self, **options):
        from bamax.explorers.pocket import pocket_policy

        super().__init__(pocket_policy(), assistance="assigned", claims=True, **options)


class RandomAssignedExplorer(AssistedExplorer):
    """``random-assigned``: ``bamax`` with its network replaced by a seeded random choice."""

    name = "random-assigned"
    compiled_code = "assigned_episodes"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(self, **options):
        from bamax.explorers.assisted import first_unexplored_policy

        super().__init__(first_unexplored_policy(), assistance="assigned", claims=True, **options)


class BamaxNoBacktrackExplorer(Explorer):
    """BAMAX without the A* assistance: the network decides every move (capped)."""

    name = "bamax-no-backtrack"
    own_maps = True  # every rule reads the agent's own map (docs/conditions.md)

    def __init__(self, checkpoint=None, network=None, mask: str | None = None, threads: int | None = 1):
        self.policy, self.config = _policy_setup(checkpoint, network, mask, threads)
        self.network, self.mask = self.policy.network, self.policy.mask

    def reset(self, world, keys) -> None:
        super().reset(world, keys)
        self.policy.reset(world, self.keys)

    def act(self, world) -> np.ndarray:
        return self.policy(world, world.active)

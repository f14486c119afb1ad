"""The learned methods and their ablations under a finite communication range (SPEC section 10).

``bamax``, ``pocket-assigned``, ``random-assigned``, ``bamax-paper`` and ``bamax-no-backtrack``
decide from each agent's own map; claims and the coordinated assistance stay within a merge
group (docs/conditions.md, "What each method does").
"""

from __future__ import annotations

import numpy as np
import pytest

from bamax.core.rng import method_keys
from bamax.explorers import make_explorer
from bamax.explorers.assisted import assigned_targets, claimed_choices
from bamax.explorers.learned import RANGE_MODEL, SHIPPED_MODEL, greedy_actions
from bamax.models.move_weights import move_scores
from bamax.runner import run_method
from bamax.world.lockstep import World

SEEDS = list(range(4))
CONVERTED = ["bamax", "pocket-assigned", "random-assigned", "bamax-paper", "bamax-no-backtrack"]


def _metrics(world: World) -> list[dict]:
    return [world.metrics(b) for b in range(world.num_mazes)]


def _without_known(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "known_by_all_steps"} for r in records]


@pytest.mark.parametrize("method", CONVERTED)
def test_a_range_spanning_the_grid_is_the_shared_map(method):
    """One group always: own maps are the shared map, so the step-by-step own-map play (per-agent
    features, per-group claims and assignment) gives the episode of ``inf`` (compiled for the
    assigned explorers), and a short range gives another one."""
    # one network under every range (by default ``bamax`` plays its range model under a finite range)
    options = {"checkpoint": SHIPPED_MODEL} if method == "bamax" else {}
    shared = _metrics(run_method(method, 8, 8, SEEDS, 4, **options))
    assert _without_known(_metrics(run_method(method, 8, 8, SEEDS, 4, comm_range=15, **options))) == shared
    apart = _metrics(run_method(method, 8, 8, SEEDS, 4, comm_range=1, **options))
    assert _without_known(apart) != shared  # the range matters (the check can fail)


@pytest.mark.parametrize("method", CONVERTED[:4])
def test_range_zero_completes_with_a_failed_agent(method):
    """``R = 0``: nobody merges; every survivor explores until its own map is complete, so the
    episode ends ``complete`` (or ``unreachable``, cut off by the failed agent), never capped."""
    fail_at = np.full((len(SEEDS), 3), np.iinfo(np.int64).max)
    fail_at[:, 1] = 4
    world = run_method(method, 8, 8, SEEDS, 3, comm_range=0, fail_at=fail_at, max_steps=2000, record=True)
    for b, record in enumerate(_metrics(world)):
        assert record["end_reason"] in ("complete", "unreachable"), (method, record)
        assert all(g == [] for g in world.merge_groups(b))
    np.testing.assert_array_equal(world.known, world.visited)


def _states(method: str, comm_range, steps: int = 25, k: int = 5):
    """Worlds mid-episode (after steps 1..``steps``) of ``method``, played step by step."""
    seeds = [11, 12, 13]
    world = World.from_seeds(9, 9, seeds, k, comm_range=comm_range)
    explorer = make_explorer(method)
    explorer.reset(world, method_keys(0, np.array(seeds), method))
    for _ in range(steps):
        if world.done.all():
            return
        info = world.step(explorer.act(world))
        explorer.update(world, info)
        yield world, explorer


def _groups(world: World):
    """``(B, k)`` bool masks of every merge group of a running maze (groups of one included)."""
    for b in np.flatnonzero(~world.done):
        for root in np.unique(world.group_of[b][world.group_of[b] >= 0]):
            mask = np.zeros(world.group_of.shape, dtype=bool)
            mask[b] = world.group_of[b] == root
            yield mask


def _deciding(world: World) -> np.ndarray:
    return world.active & world.open_unexplored_sides().any(-1)


def _scores(world: World) -> np.ndarray:
    """A fixed preference every agent shares (so that claims bite): lower directions first."""
    return np.broadcast_to(-np.arange(6, dtype=np.float64), (world.num_mazes, world.num_agents, 6)).copy()


def test_claims_never_couple_agents_of_different_groups():
    """A group's choices are the same whether or not the agents outside it decide (and claim)."""
    checked = 0
    for world, _ in _states("random-assigned", comm_range=1):
        deciding = _deciding(world)
        everyone, _ = claimed_choices(world, _scores(world), deciding)
        for group in _groups(world):
            alone, _ = claimed_choices(world, _scores(world), deciding & group)
            np.testing.assert_array_equal(everyone[group], alone[group])
            checked += int(group.sum())
    assert checked > 0


def test_claims_couple_everyone_on_the_shared_map():
    """The contrast (the check above can fail): with ``inf`` one agent's choice does depend on
    whether lower-index agents claim."""
    coupled = False
    for world, _ in _states("random-assigned", comm_range="inf"):
        deciding = _deciding(world)
        everyone, _ = claimed_choices(world, _scores(world), deciding)
        for i in range(world.num_agents):
            only = deciding.copy()
            only[:, :i] = False
            alone, _ = claimed_choices(world, _scores(world), only)
            coupled |= bool((everyone[:, i] != alone[:, i]).any())
    assert coupled


def _copy(world: World) -> World:
    """A shallow copy of ``world`` whose attributes can be replaced."""
    view = world.as_seen_by(0)
    view.explored = world.explored
    return view


def _other_groups_changed(world: World, group: np.ndarray) -> World:
    """A copy of ``world`` in which every agent outside ``group`` knows its whole maze."""
    view = _copy(world)
    view.known = world.known.copy()
    outside = ~group & world.active
    view.known[outside] = world.exists[np.nonzero(outside)[0]]
    return view


def test_assignment_is_among_agents_that_can_talk():
    """A group's assigned targets depend neither on which agents outside it are assisted or
    deciding, nor on their maps."""
    checked = 0
    for world, _ in _states("pocket-assigned", comm_range=1):
        everyone = world.active
        for group in _groups(world):
            together = assigned_targets(world, everyone, np.zeros_like(everyone))
            alone = assigned_targets(world, group, np.zeros_like(everyone))
            np.testing.assert_array_equal(together[group], alone[group])
            changed = assigned_targets(_other_groups_changed(world, group), everyone, everyone & ~group)
            np.testing.assert_array_equal(changed[group], together[group])
            checked += int(group.sum())
    assert checked > 0


def test_assignment_couples_everyone_on_the_shared_map():
    coupled = False
    for world, _ in _states("pocket-assigned", comm_range="inf"):
        together = assigned_targets(world, world.active, np.zeros_like(world.active))
        for i in range(world.num_agents):
            one = np.zeros_like(world.active)
            one[:, i] = world.active[:, i]
            coupled |= bool((assigned_targets(world, one, np.zeros_like(one))[:, i] != together[:, i]).any())
    assert coupled


def test_move_features_read_the_own_map():
    """``bamax``'s scores of agent ``i`` are those of the world whose map is ``i``'s own: the
    shared map does not enter, other groups' maps do not enter, and they differ from the
    shared-map scores (the agents do not all know the same)."""
    differs = False
    for world, explorer in _states("bamax", comm_range=1):
        deciding = _deciding(world)
        scores = explorer.policy.scores(world, deciding)
        for i in range(world.num_agents):
            only = np.zeros_like(deciding)
            only[:, i] = deciding[:, i]
            expected = move_scores(world.as_seen_by(i), only, explorer.policy.weights)[:, i]
            np.testing.assert_array_equal(scores[:, i], expected)
        blind = _copy(world)
        blind.explored = world.exists.copy()  # the shared map says "all explored"
        np.testing.assert_array_equal(explorer.policy.scores(blind, deciding), scores)
        for group in _groups(world):
            again = explorer.policy.scores(_other_groups_changed(world, group), deciding)
            np.testing.assert_array_equal(again[group], scores[group])
        shared = _copy(world)
        shared.known = None
        differs |= bool((move_scores(shared, deciding, explorer.policy.weights) != scores)[deciding].any())
    assert differs


def test_paper_network_observes_the_own_map():
    """``bamax-paper``'s moves: the network's masked argmax on the images and local observation
    of the agent's own map, whatever the shared map says."""
    for world, explorer in _states("bamax-paper", comm_range=1, steps=12):
        deciding = _deciding(world)
        actions = explorer.policy(world, deciding)
        blind = _copy(world)
        blind.explored = world.exists.copy()
        np.testing.assert_array_equal(explorer.policy(blind, deciding), actions)
        for i in range(world.num_agents):
            only = np.zeros_like(deciding)
            only[:, i] = deciding[:, i]
            if only.any():
                own = greedy_actions(explorer.network, world.as_seen_by(i), only, explorer.mask)
                np.testing.assert_array_equal(actions[only], own)


def test_recorded_decisions_read_the_own_map():
    """The training hook (``record=True``) records each decision's features on the deciding
    agent's own map, the features its scores were computed from."""
    from bamax.explorers.learned import assigned_explorer
    from bamax.features.moves import move_features

    seeds = [5, 6]
    world = World.from_seeds(9, 9, seeds, 4, comm_range=1)
    explorer = assigned_explorer("pocket", record=True)
    explorer.reset(world, method_keys(0, np.array(seeds), "bamax"))
    recorder = explorer.recorder
    seen: list = []
    recorder_add = recorder.add

    def add(b, t, i, options, features):
        for row, (bb, ii) in enumerate(zip(b, i)):
            only = np.zeros((world.num_mazes, world.num_agents), dtype=bool)
            only[bb, ii] = True
            seen.append((features[row], move_features(world.as_seen_by(int(ii)), only)[0]))
        recorder_add(b, t, i, options, features)

    recorder.add = add
    for _ in range(20):
        info = world.step(explorer.act(world))
        explorer.update(world, info)
    assert seen
    for got, expected in seen:
        np.testing.assert_array_equal(got, expected)


def test_bamax_plays_its_range_model_under_a_finite_range():
    """The shipped pair: ``bamax_g12`` with the shared map and ``R = 0``, ``bamax_g12_comm``
    (trained under ranges, reading the communication column) with ``1 <= R < inf``; ``--checkpoint`` plays one
    file under every range, and the benchmark's policy fingerprint follows the model played."""
    from argparse import Namespace

    from bamax.experiments.benchmark import policy_fingerprint

    for comm_range, model in (("inf", SHIPPED_MODEL), (0, SHIPPED_MODEL), (2, RANGE_MODEL)):
        default = run_method("bamax", 10, 10, SEEDS, 4, comm_range=comm_range)
        chosen = run_method("bamax", 10, 10, SEEDS, 4, comm_range=comm_range, checkpoint=model)
        np.testing.assert_array_equal(default.steps, chosen.steps)
        np.testing.assert_array_equal(default.pos, chosen.pos)
    other = run_method("bamax", 10, 10, SEEDS, 4, comm_range=2, checkpoint=SHIPPED_MODEL)
    assert not np.array_equal(other.steps, default.steps)  # the two models play differently
    prints = {r: policy_fingerprint("bamax", Namespace(comm_range=r, checkpoint=None)) for r in ("inf", 0, 1, 8)}
    assert prints["inf"] == prints[0] != prints[1] == prints[8]


def test_the_range_model_records_its_recipe():
    import json

    sidecar = json.loads(RANGE_MODEL.with_suffix(".json").read_text())
    config = sidecar["config"]
    assert sidecar["architecture"]["name"] == "bamax-move-q" and sidecar["architecture"]["features"] == 14
    assert config["recipe"] == "bamax" and config["init"] == "shipped" and config["features"] == 14
    assert "inf" in config["comm_range"].split(",") and "0" in config["comm_range"].split(",")


@pytest.mark.parametrize("method", ["bamax", "pocket-assigned", "nearest-frontier"])
def test_two_agents_that_never_talk_do_not_block_each_other_in_a_dead_end(method):
    """Found by the stress test: at ``R = 0`` each agent wants the cell the other stands on (it
    is unexplored in its own map), one of them in a dead end; the convoy's path onto that cell
    stalled for good. The convoy now plans around the other agents' cells first."""
    world = run_method(
        method, 6, 9, [1127821338], 2, family="perfect", shape="ring", stall=0.45, comm_range=0, max_steps=393
    )
    assert world.metrics(0)["end_reason"] == "complete"

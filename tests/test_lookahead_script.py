"""scripts/lookahead.py: bamax's rollout policy, on the true maze and on the agents' map."""

import importlib.util
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parent.parent / "scripts" / "lookahead.py"
_SPEC = importlib.util.spec_from_file_location("lookahead", _PATH)
lookahead = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(lookahead)


def test_on_the_true_maze_the_rollout_policy_is_never_slower_and_often_faster():
    runs = [lookahead.rollout_episode(8, seed, 3, "true", 1) for seed in range(6)]
    assert all(rolled <= alone for alone, rolled, _ in runs)
    assert any(rolled < alone for alone, rolled, _ in runs)
    assert all(rolled >= bound for _, rolled, bound in runs)


def test_the_copies_keep_every_seen_side_and_change_only_unseen_ones():
    from bamax.explorers import make_explorer
    from bamax.maze.families import generate_maze
    from bamax.world import World

    world = World.from_mazes([generate_maze(10, 10, 3)], 2)
    explorer = make_explorer("bamax")
    explorer.reset(world, np.array([7], dtype=np.uint64))
    explorer.run_until(world, 12)
    hidden = lookahead.unseen_sides(world)
    assert hidden.any() and not hidden[world.explored[0]].any()
    for walls in ("open", "imagined"):
        for dream in lookahead.copies(world, walls, 3, key=5):
            assert np.array_equal(dream.open_sides[0][~hidden], world.open_sides[0][~hidden])
            assert lookahead.connected(dream)
            assert dream.explored is not world.explored
    (opened,) = lookahead.copies(world, "open", 3, key=5)
    assert opened.open_sides[0][hidden].all()

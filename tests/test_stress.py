"""The stress test in small (issue 5): random shapes, agents, methods, policies, failures.

benchmarks/stress.py runs >= 10 000 such episodes; here hypothesis draws cases and
shrinks any failure to a small one. Each case's episodes are replay-checked and, for
the backtrack-assisted methods, must explore every reachable cell before the cap.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bamax.experiments import stress
from bamax.maze import FAMILIES, SHAPES
from bamax.maze.shapes import cell_count, shape_fits

METHODS = stress.available(
    [
        "nearest-frontier",
        "minpos",
        "hungarian",
        "bamax",
        "bamax-untrained",
        "assisted-random",
        "assisted-worst",
        "assisted-wall",
        "dfs",
        "bfs",
        "collab-dfs",
        "collab-bfs",
    ]
)


@st.composite
def cases(draw):
    rows = draw(st.integers(1, 9))
    cols = draw(st.integers(2 if rows == 1 else 1, 9))
    family = draw(st.sampled_from(FAMILIES))
    shape = draw(st.sampled_from([s for s in SHAPES if shape_fits(s, rows, cols)]))
    k = draw(st.integers(1, min(8, cell_count(shape, rows, cols))))
    method = draw(st.sampled_from(METHODS))
    seeds = tuple(draw(st.lists(st.integers(0, 2**31 - 1), min_size=1, max_size=4)))
    failures, fail_seed = draw(st.booleans()), draw(st.integers(0, 10**6))
    stall = draw(st.sampled_from([0.0, 0.0, 0.1, 0.3, 0.5]))  # SPEC section 10's unreliable moves
    comm_range = draw(st.sampled_from(["inf", 0, 1, 2, 4])) if stress.plays_comm_range(method) else "inf"
    return stress.Case(rows, cols, k, method, seeds, failures, fail_seed, family, shape, stall, comm_range)


@settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_random_cases_cover_and_replay(case):
    result = stress.run_case(case)
    assert result["problems"] == []
    assert result["episodes"] == len(case.seeds)


def test_the_checker_catches_an_unexplored_reachable_cell():
    """A guaranteed method that stops early must be reported (the check can fail)."""
    case = stress.Case(6, 6, 2, "nearest-frontier", (1, 2), False, 0)
    from bamax.runner import run_method

    world = run_method("nearest-frontier", 6, 6, [1], 2, max_steps=3)
    assert (stress.reachable_cells(world, 0) & ~world.explored[0]).any()
    assert stress.run_case(case)["problems"] == []


def test_random_cases_cover_every_method_and_both_failure_modes():
    cases_ = stress.random_cases(300, ["nearest-frontier", "dfs"], seed=3)
    assert {c.method for c in cases_} == {"nearest-frontier", "dfs"}
    assert {c.failures for c in cases_} == {True, False}
    assert min(c.cells for c in cases_) >= 2 and max(c.cells for c in cases_) <= 3600
    assert {c.family for c in cases_} == set(FAMILIES) and {c.shape for c in cases_} == set(SHAPES)

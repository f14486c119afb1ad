"""Property-based fuzzing of every reader of untrusted files (SPEC section 7).

For any input hypothesis generates -- random bytes, valid files with bytes flipped, cut or
inserted, valid files with one field replaced by a hostile value (a wrong type, a
5 000-digit integer, 100 000 nested brackets, NaN) -- each reader either returns a valid
object or raises :class:`BamaxError`; any other exception fails the test. Examples are
bounded and derandomized, so the suite stays fast and CI sees the same inputs every run.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bamax
from bamax.core.untrusted import parse_json
from bamax.maze import Maze, generate_maze, load_mask_file
from bamax.world.episode_file import check_episode, episode_record, load_episode

FUZZ = settings(
    max_examples=120,
    deadline=30_000,  # ms per example: generous, so a loaded CI machine does not make it flaky
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# -- hostile values --------------------------------------------------------------------------
HOSTILE_TEXT = st.sampled_from(
    [
        "[" * 100_000,
        "{" + '"a":[' * 50_000,
        "1" * 5000,
        "-" + "9" * 5000,
        "1e999",
        "NaN",
        "Infinity",
        '{"a": ' + "[" * 70 + "]" * 70 + "}",
        "\ufeff{}",
        '"\\ud800"',
        "",
    ]
)
HOSTILE_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=20),
    st.sampled_from([[], {}, [[]], [None], {"a": None}, -1, 2**63, 2**64, 64, 10**6, "7", 1.5, [0, 1]]),
)
JSON_VALUES = st.recursive(
    HOSTILE_VALUES, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
)


def _huge(value: object) -> str:
    """JSON text of ``value`` where the marker ``HUGE`` becomes a 5 000-digit integer."""
    return json.dumps(value).replace('"HUGE"', "9" * 5000)


@st.composite
def mutated(draw, valid: dict) -> bytes:
    """A valid object with one field (at a random path) replaced, or its bytes damaged."""
    how = draw(st.sampled_from(["field", "field", "field", "bytes", "text"]))
    if how == "text":
        return draw(HOSTILE_TEXT).encode("utf-8", "surrogatepass")
    if how == "bytes":
        data = bytearray(json.dumps(valid).encode())
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, len(data) - 1))
            op = draw(st.sampled_from(["flip", "cut", "insert"]))
            if op == "flip":
                data[i] = draw(st.integers(0, 255))
            elif op == "cut":
                del data[i : i + draw(st.integers(1, 50))]
            else:
                data[i:i] = draw(st.binary(min_size=1, max_size=8))
            if not data:
                break
        return bytes(data)
    copy = json.loads(json.dumps(valid))
    node = copy
    while True:
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        key = draw(st.sampled_from(keys))
        child = node[key]
        if isinstance(child, (dict, list)) and child and draw(st.integers(0, 3)) > 0:  # mostly go deeper
            node = child
            continue
        if draw(st.integers(0, 9)) == 0 and isinstance(node, dict):
            del node[key]
        else:
            node[key] = draw(st.one_of(JSON_VALUES, st.just("HUGE")))
        break
    return _huge(copy).encode()


def _write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


def _bamax_error_or(check, *args):
    """Run a reader: a BamaxError is an accepted answer; any other exception propagates."""
    try:
        return check(*args)
    except bamax.BamaxError:
        return None


# -- the JSON layer --------------------------------------------------------------------------
@FUZZ
@given(st.one_of(st.binary(max_size=200), HOSTILE_TEXT.map(str.encode), JSON_VALUES.map(_huge).map(str.encode)))
def test_parse_json_gives_a_value_or_a_bamax_error(data):
    value = _bamax_error_or(parse_json, data, "fuzz")
    if value is not None:
        assert json.dumps(value, allow_nan=False)  # finite, plain JSON: nothing a reader cannot handle


# -- maze files ------------------------------------------------------------------------------
VALID_MAZE = generate_maze(4, 5, 3, "paper", "lshape").to_dict()


@FUZZ
@given(data=mutated(VALID_MAZE))
def test_maze_reader_gives_a_valid_maze_or_a_bamax_error(tmp_path_factory, data):
    path = _write(tmp_path_factory.getbasetemp(), "fuzz_maze.json", data)
    maze = _bamax_error_or(Maze.load, path)
    if maze is not None:
        assert isinstance(maze, Maze) and maze.walls.shape == (maze.rows, maze.cols)
        assert maze.family in ("paper", "perfect", "braid", "rooms", "open")


# -- episode files ---------------------------------------------------------------------------
def _valid_episode() -> dict:
    from bamax.runner import run_method

    world = run_method("nearest-frontier", 3, 3, [5], 2, record=True)
    return episode_record(world, 0, "nearest-frontier")


VALID_EPISODE = _valid_episode()


def _read_episode(path: Path) -> dict:
    record = load_episode(path)
    check_episode(record, seeded_starts=False)
    return record


@FUZZ
@given(data=mutated(VALID_EPISODE))
def test_episode_reader_gives_a_checked_episode_or_a_bamax_error(tmp_path_factory, data):
    path = _write(tmp_path_factory.getbasetemp(), "fuzz_episode.json", data)
    record = _bamax_error_or(_read_episode, path)
    if record is not None:
        assert isinstance(record["method"], str) and isinstance(record["positions"], list)


# -- results files ---------------------------------------------------------------------------
VALID_RECORD = {
    "method": "dfs",
    "rows": 3,
    "cols": 3,
    "maze_seed": 10_000_000,
    "agents": 2,
    "run_seed": 0,
    "family": "paper",
    "shape": "rect",
    "max_steps": 36,
    "steps": 3,
    "completed": True,
    "backtracks": 1,
    "backtrack_moves": 1,
    "collisions": 0,
    "coverage": [2, 4, 6, 9],
    "lower_bound": 3,
    "wall_s": 0.01,
}


@FUZZ
@given(data=mutated(VALID_RECORD), last=st.booleans())
def test_results_reader_gives_checked_records_or_a_bamax_error(tmp_path_factory, data, last):
    from bamax.experiments.benchmark import check_record, read_results

    good = json.dumps(VALID_RECORD).encode()
    lines = [good, data] if last else [data, good]
    path = _write(tmp_path_factory.getbasetemp(), "results.jsonl", b"\n".join(lines) + b"\n")
    records = _bamax_error_or(read_results, path)
    for record in records or []:
        assert check_record(record, "again") is record
        assert isinstance(record["steps"], int) and isinstance(record["completed"], bool)


# -- mask files ------------------------------------------------------------------------------
def _png(pixels: np.ndarray, **options) -> bytes:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG", **options)
    return buffer.getvalue()


VALID_PNG = _png(np.array([[255, 255, 0], [255, 255, 255]], dtype=np.uint8))
MASK_TEXTS = st.lists(st.sampled_from(["#", ".", "1", "0", "x", " ", "\ufeff", "\t", "é"]), max_size=30).map("".join)


@st.composite
def mask_bytes(draw) -> tuple[str, bytes]:
    kind = draw(st.sampled_from(["text", "png-damaged", "png-random", "png-animated", "bytes"]))
    if kind == "text":
        rows = draw(st.lists(MASK_TEXTS, min_size=0, max_size=6))
        return "m.txt", "\n".join(rows).encode()
    if kind == "bytes":
        return draw(st.sampled_from(["m.txt", "m.png"])), draw(st.binary(max_size=300))
    if kind == "png-random":
        shape = (draw(st.integers(1, 6)), draw(st.integers(1, 6)))
        dtype = draw(st.sampled_from([np.uint8, np.uint16, bool]))
        pixels = np.asarray(
            draw(st.lists(st.integers(0, 65535), min_size=shape[0] * shape[1], max_size=shape[0] * shape[1]))
        )
        pixels = (pixels.reshape(shape) % (2 if dtype is bool else 256 if dtype is np.uint8 else 65536)).astype(dtype)
        return "m.png", _png(pixels)
    if kind == "png-animated":
        from PIL import Image

        frames = [Image.fromarray(np.full((2, 3), v, dtype=np.uint8)) for v in (255, 0)]
        buffer = io.BytesIO()
        frames[0].save(buffer, format="PNG", save_all=True, append_images=frames[1:])
        return "m.png", buffer.getvalue()
    data = bytearray(VALID_PNG)
    i = draw(st.integers(0, len(data) - 1))
    data[i] = draw(st.integers(0, 255))
    return "m.png", bytes(data[: draw(st.integers(1, len(data)))])


@FUZZ
@given(item=mask_bytes())
def test_mask_reader_gives_a_valid_mask_or_a_bamax_error(tmp_path_factory, item):
    name, data = item
    path = _write(tmp_path_factory.getbasetemp(), name, data)
    mask = _bamax_error_or(load_mask_file, path)
    if mask is not None:
        assert mask.dtype == bool and mask.ndim == 2 and mask.sum() >= 2


# -- checkpoints -----------------------------------------------------------------------------
SHIPPED = Path(bamax.__file__).parent / "models" / "bamax_g12.safetensors"


@st.composite
def checkpoint_bytes(draw) -> bytes:
    good = SHIPPED.read_bytes()
    length = int.from_bytes(good[:8], "little")
    header = json.loads(good[8 : 8 + length])
    kind = draw(st.sampled_from(["header", "header", "bytes", "random"]))
    if kind == "random":
        return draw(st.binary(max_size=64))
    if kind == "bytes":
        data = bytearray(good)
        i = draw(st.integers(0, min(len(data) - 1, 8 + length + 16)))
        data[i] = draw(st.integers(0, 255))
        return bytes(data)
    text = draw(mutated(header))
    return len(text).to_bytes(8, "little") + text + good[8 + length :]


@FUZZ
@given(data=checkpoint_bytes())
def test_checkpoint_reader_gives_a_network_or_a_bamax_error(tmp_path_factory, data):
    from bamax.models.checkpoint import check_paper_policy, load_policy

    path = _write(tmp_path_factory.getbasetemp(), "fuzz.safetensors", data)
    loaded = _bamax_error_or(load_policy, path)
    if loaded is not None:
        net, _ = loaded
        assert all(bool(p.isfinite().all()) for p in net.parameters())
    # the torch-free check (bamax benchmark's parent process) accepts exactly the paper networks that load
    paper = loaded is not None and type(loaded[0]).__name__ == "BamaxQNetwork"
    assert (_bamax_error_or(check_paper_policy, path) is not None) == paper


# -- the fuzzing can fail --------------------------------------------------------------------
def test_the_hostile_values_reach_the_parsers():
    """Guards against a generator that never produces what the readers must reject."""
    assert math.isfinite(json.loads(json.dumps(VALID_RECORD))["wall_s"])
    with pytest.raises(bamax.BamaxError, match="digits"):
        parse_json(_huge({"a": "HUGE"}), "x")
    with pytest.raises(bamax.BamaxError, match="deep"):
        parse_json("[" * 100_000, "x")

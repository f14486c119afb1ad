"""Every bad input we know of, fed to the real ``bamax`` command: the table of docs/errors.md.

    python benchmarks/bad_inputs.py            # prints the markdown table
    python benchmarks/bad_inputs.py --check    # also exit 1 unless every case is clean
    python benchmarks/bad_inputs.py --match "class 2"   # only the cases so labelled

Each case runs ``bamax ...`` in a subprocess inside a scratch folder holding the crafted
files (:func:`make_files`), and must end with exit status 2, exactly one stderr line
``error: ...`` and no traceback; files that were there before (``keep.*``) must be
unchanged afterwards, and the code-running pickle's marker file must never appear.
tests/test_bad_input.py runs the same cases in-process.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pickle
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

MARKER = "pwned.marker"


class _Exploit:
    """Unpickling this creates ``MARKER`` in the current folder: it must never happen."""

    def __reduce__(self):
        return (open, (MARKER, "w"))


def _maze(rows=3, cols=3, seed=1) -> dict:
    from bamax.maze import generate_maze

    return generate_maze(rows, cols, seed).to_dict()


def _with_walls(edit) -> dict:
    data = _maze()
    edit(data["walls"])
    return data


def make_files(folder: Path) -> None:
    """The crafted inputs (and the files a failed run must not damage)."""
    from bamax.models.checkpoint import save_policy
    from bamax.models.paper_network import BamaxQNetwork

    f = folder
    (f / "garbage.json").write_text("{not json")
    (f / "binary.json").write_bytes(os.urandom(64) + b"\xff\xfe")
    (f / "empty.json").write_text("")
    (f / "list.json").write_text("[1, 2, 3]")
    (f / "tag.json").write_text(json.dumps({**_maze(), "format": "bamax-maze/9"}))
    (f / "nokey.json").write_text(json.dumps({k: v for k, v in _maze().items() if k != "walls"}))
    (f / "shape.json").write_text(json.dumps({**_maze(), "rows": 4}))
    (f / "ragged.json").write_text(json.dumps(_with_walls(lambda w: w[1].pop())))
    (f / "bits.json").write_text(json.dumps(_with_walls(lambda w: w[0].__setitem__(0, 64))))
    (f / "negative.json").write_text(json.dumps(_with_walls(lambda w: w[0].__setitem__(0, -1))))
    (f / "string.json").write_text(json.dumps(_with_walls(lambda w: w[0].__setitem__(0, "7"))))
    (f / "outside.json").write_text(json.dumps(_with_walls(lambda w: w[0].__setitem__(0, w[0][0] & ~8))))
    asym = _maze()
    asym["walls"][1][1] |= 1  # side 0 (E) of (1,1) closed, side 3 of (1,2) left open
    asym["walls"][1][2] &= ~8
    (f / "asym.json").write_text(json.dumps(asym))
    (f / "disconnected.json").write_text(json.dumps(_disconnected()))
    (f / "big.json").write_text(
        json.dumps({"format": "bamax-maze/1", "rows": 500, "cols": 2, "walls": [[63, 63]] * 500})
    )
    data = os.urandom(4096)
    (f / "random.safetensors").write_bytes(data)
    save_policy(f / "good.safetensors", BamaxQNetwork())
    good = (f / "good.safetensors").read_bytes()
    (f / "truncated.safetensors").write_bytes(good[: len(good) // 2])
    _wrong_architecture(f / "good.safetensors", f / "wrongarch.safetensors")
    (f / "exploit.pkl").write_bytes(pickle.dumps(_Exploit()))
    _torch_exploit(f / "exploit.pt")
    _mask_files(f)
    (f / "keep.json").write_text(json.dumps(_maze()))
    (f / "results").mkdir()
    (f / "results" / "results.jsonl").write_text('{"kept": true}\n')
    (f / "afile").write_text("a file, not a folder\n")
    (f / "adir").mkdir()
    _output_files(f)

    _hostile_reads(f)


def _mask_files(f: Path) -> None:
    """Custom shapes (SPEC section 9): one good, the bad ones, and a /2 maze file whose
    walls open a side toward a missing cell."""
    from bamax.maze import generate_maze

    (f / "plan.txt").write_text("####\n#..#\n####\n")
    (f / "mask_empty.txt").write_text("...\n...\n")
    (f / "mask_split.txt").write_text("##..##\n##..##\n")
    (f / "mask_one.txt").write_text("...\n.#.\n")
    (f / "mask_char.txt").write_text("#x#\n###\n")
    (f / "mask_fake.png").write_bytes(os.urandom(256))
    data = generate_maze(8, 8, 1, "open", "lshape").to_dict()
    data["walls"][0][3] &= ~1  # the E side of the L's top row faces the missing quadrant
    (f / "contradict.json").write_text(json.dumps(data))


#: A local HTTP server that is no Ray cluster (started by :func:`make_files`), for ``--ray``.
HTTP_PORT = 0


def _output_files(f: Path) -> None:
    """Issue 20's writing classes: a hostile but valid episode, a FIFO and a dangling symlink
    given as outputs, results folders with a bad record, masked results of another mask."""
    from bamax.experiments.benchmark import MaskSource, Unit, run_unit
    from bamax.maze.shapes import load_mask_file
    from bamax.runner import run_method
    from bamax.world.episode_file import episode_record, save_episode

    record = episode_record(run_method("dfs", 4, 4, [1], 2, record=True), 0, "dfs")
    save_episode({**record, "method": "</script><script>alert(1)</script>{{TITLE}}"}, f / "hostile.json")
    (f / "notname.json").write_text(json.dumps({**record, "method": {"<b>": 1}}))
    os.mkfifo(f / "pipe.fifo")
    (f / "fifo-out").mkdir()
    os.mkfifo(f / "fifo-out" / "results.jsonl")
    (f / "dangling.json").symlink_to(f / "nothing-here.json")
    records = run_unit(Unit("dfs", 4, 4, 2, 0, (1, 2)))
    lines = [json.dumps(r) for r in records]
    (f / "merged").mkdir()
    (f / "merged" / "results.jsonl").write_text("\n".join(lines) + "\n")
    (f / "badtype").mkdir()
    (f / "badtype" / "results.jsonl").write_text(
        "\n".join([lines[0], json.dumps({**records[1], "maze_seed": 99, "steps": "many"})]) + "\n"
    )
    (f / "badline").mkdir()
    (f / "badline" / "results.jsonl").write_text("\n".join([lines[0], "[1, 2]", lines[1]]) + "\n")
    (f / "noresults").mkdir()
    (f / "emptyresults").mkdir()
    (f / "emptyresults" / "results.jsonl").write_text("")
    mask = load_mask_file(f / "plan.txt")
    masked = run_unit(Unit("dfs", 3, 4, 2, 0, (1, 2), shape="custom", mask=MaskSource("plan.txt", mask)))
    for name, edit in (("masked", {"mask_sha256": "0" * 16}), ("masked_old", {"mask_sha256": None})):
        (f / name).mkdir()
        rows = [{k: v for k, v in {**r, **edit}.items() if v is not None} for r in masked]
        (f / name / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    _start_http_server()


def _start_http_server() -> None:
    """Serve HTTP on :data:`HTTP_PORT` (a daemon thread of this process) unless already serving."""
    import http.server
    import threading

    global HTTP_PORT
    if HTTP_PORT:
        return

    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args):  # the cases' stderr is theirs alone
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", _FREE_PORT), Quiet)
    HTTP_PORT = server.server_address[1]
    threading.Thread(target=server.serve_forever, daemon=True).start()


def _free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


_FREE_PORT = _free_port()


def _hostile_reads(f: Path) -> None:
    """Issue 20, classes 5 and 8: hostile JSON and numbers in every kind of file read, maze
    labels that lie, and images that are not one small frame."""
    from bamax.maze import generate_maze

    deep, huge = "[" * 100_000, "9" * 5000
    (f / "deep.json").write_text(deep)
    (f / "hugeint.json").write_text(json.dumps({**_maze(), "seed": "HUGE"}).replace('"HUGE"', huge))
    (f / "nan.json").write_text(json.dumps({**_maze(), "seed": "NAN"}).replace('"NAN"', "NaN"))
    (f / "family.json").write_text(json.dumps({**generate_maze(4, 4, 1).to_dict(), "family": "spiral"}))
    (f / "label.json").write_text(json.dumps({**generate_maze(6, 6, 1, shape="lshape").to_dict(), "shape": "rect"}))
    record = {
        "method": "dfs", "rows": 3, "cols": 3, "maze_seed": 1, "agents": 2, "run_seed": 0, "steps": 3,
        "completed": True, "backtracks": 0, "coverage": [2, 4, 6, 9], "lower_bound": 3,
    }  # fmt: skip
    for name, line in (
        ("res-deep", deep),
        ("res-type", json.dumps({**record, "steps": "many"})),
        ("res-huge", json.dumps({**record, "maze_seed": "HUGE"}).replace('"HUGE"', huge)),
    ):
        (f / name).mkdir()
        (f / name / "results.jsonl").write_text(json.dumps(record) + "\n" + line + "\n" + json.dumps(record) + "\n")
    _images(f)


def _images(f: Path) -> None:
    """A two-frame APNG and a 5000 x 5000 PNG (tiny on disk, 25 MB decoded)."""
    import numpy as np
    from PIL import Image

    frame = Image.fromarray(np.full((3, 4), 255, dtype=np.uint8))
    frame.save(f / "anim.png", format="PNG", save_all=True, append_images=[frame])
    Image.fromarray(np.zeros((5000, 5000), dtype=np.uint8)).save(f / "huge.png", format="PNG")


def _disconnected() -> dict:
    """A fully open 7x7 grid with a walled-off island of 7 cells (every cell keeps at
    least three open sides, so only the connectivity rule is broken)."""
    from bamax.maze.hexgrid import neighbour_table

    rows = cols = 7
    nbr = neighbour_table(rows, cols)
    centre = 3 * cols + 3
    island = {centre} | {int(n) for n in nbr[centre] if n >= 0}
    walls = [[63] * cols for _ in range(rows)]
    for cell in range(rows * cols):
        for d in range(6):
            n = int(nbr[cell, d])
            if n >= 0 and (cell in island) == (n in island):
                walls[cell // cols][cell % cols] &= ~(1 << d)
    return {"format": "bamax-maze/1", "rows": rows, "cols": cols, "walls": walls, "seed": 0}


def _wrong_architecture(source: Path, target: Path) -> None:
    """A valid safetensors file whose header claims the default architecture but whose
    tensors do not fit it (one layer twice as wide)."""
    import torch

    from bamax.models.checkpoint import read_safetensors, tensors_to_bytes

    tensors, meta = read_safetensors(source)
    name = sorted(tensors)[0]
    tensors[name] = torch.zeros((2 * tensors[name].shape[0],) + tuple(tensors[name].shape[1:]))
    target.write_bytes(tensors_to_bytes(tensors, meta))


def _torch_exploit(path: Path) -> None:
    import torch

    torch.save({"weights": _Exploit()}, path)


#: (what is wrong, argv) - ``{d}`` is the scratch folder.
CASES: list[tuple[str, list[str]]] = [
    ("no command", []),
    ("unknown command", ["fly"]),
    ("unknown flag", ["maze", "--size", "5", "--out", "m.json", "--colour", "red"]),
    ("size 0", ["maze", "--size", "0", "--out", "keep.json"]),
    ("negative size", ["maze", "--size", "-3", "--out", "keep.json"]),
    ("size too large (> 200)", ["maze", "--size", "201", "--out", "keep.json"]),
    ("non-integer size", ["maze", "--size", "ten", "--out", "keep.json"]),
    ("fractional size", ["maze", "--size", "2.5", "--out", "keep.json"]),
    ("1x1 grid", ["maze", "--rows", "1", "--cols", "1", "--out", "keep.json"]),
    ("--size with --rows", ["maze", "--size", "4", "--rows", "3", "--cols", "3", "--out", "keep.json"]),
    ("--rows without --cols", ["maze", "--rows", "3", "--out", "keep.json"]),
    ("negative seed", ["maze", "--size", "5", "--seed", "-1", "--out", "keep.json"]),
    ("maze --out missing", ["maze", "--size", "5"]),
    ("maze --out in a missing folder", ["maze", "--size", "5", "--out", "nowhere/m.json"]),
    ("maze --out is a folder", ["maze", "--size", "5", "--out", "adir"]),
    ("unknown family", ["maze", "--size", "5", "--family", "spiral", "--out", "keep.json"]),
    ("unknown shape", ["maze", "--size", "5", "--shape", "donut", "--out", "keep.json"]),
    ("shape does not fit the grid", ["maze", "--size", "2", "--shape", "ring", "--out", "keep.json"]),
    ("--shape with --mask", ["maze", "--mask", "plan.txt", "--shape", "ring", "--out", "keep.json"]),
    ("--mask disagrees with --size", ["maze", "--mask", "plan.txt", "--size", "5", "--out", "keep.json"]),
    ("mask file missing", ["maze", "--mask", "absent.txt", "--out", "keep.json"]),
    ("mask: empty", ["maze", "--mask", "mask_empty.txt", "--out", "keep.json"]),
    ("mask: disconnected", ["maze", "--mask", "mask_split.txt", "--out", "keep.json"]),
    ("mask: one cell", ["maze", "--mask", "mask_one.txt", "--out", "keep.json"]),
    ("mask: not # or .", ["maze", "--mask", "mask_char.txt", "--out", "keep.json"]),
    ("mask: PNG of random bytes", ["maze", "--mask", "mask_fake.png", "--out", "keep.json"]),
    (
        "more agents than the shape's cells",
        ["episode", "--size", "3", "--shape", "ring", "--method", "nearest-frontier", "--agents", "7"],
    ),
    ("--maze with --family", ["episode", "--maze", "keep.json", "--family", "perfect", "--method", "nearest-frontier"]),
    ("unknown method", ["episode", "--size", "5", "--method", "teleport"]),
    ("0 agents", ["episode", "--size", "5", "--method", "nearest-frontier", "--agents", "0"]),
    ("more agents than cells", ["episode", "--size", "3", "--method", "nearest-frontier", "--agents", "10"]),
    ("non-integer agents", ["episode", "--size", "5", "--method", "nearest-frontier", "--agents", "two"]),
    ("--max-steps 0", ["episode", "--size", "5", "--method", "nearest-frontier", "--max-steps", "0"]),
    ("--stall 1", ["episode", "--size", "5", "--method", "nearest-frontier", "--stall", "1"]),
    ("--comm-range -1", ["episode", "--size", "5", "--method", "nearest-frontier", "--comm-range", "-1"]),
    ("--comm-range not a number", ["episode", "--size", "5", "--method", "bamax", "--comm-range", "infinite"]),
    ("--fail not AGENT@STEP", ["episode", "--size", "5", "--method", "nearest-frontier", "--fail", "zero@one"]),
    ("--fail agent out of range", ["episode", "--size", "5", "--method", "nearest-frontier", "--fail", "4@3"]),
    ("--fail at step 0", ["episode", "--size", "5", "--method", "nearest-frontier", "--fail", "0@0"]),
    ("--maze with --size", ["episode", "--maze", "keep.json", "--size", "5", "--method", "nearest-frontier"]),
    ("maze file missing", ["episode", "--maze", "absent.json", "--method", "nearest-frontier"]),
    ("maze file is a folder", ["episode", "--maze", "adir", "--method", "nearest-frontier"]),
    ("maze file: malformed JSON", ["episode", "--maze", "garbage.json", "--method", "nearest-frontier"]),
    ("maze file: binary bytes", ["episode", "--maze", "binary.json", "--method", "nearest-frontier"]),
    ("maze file: empty", ["episode", "--maze", "empty.json", "--method", "nearest-frontier"]),
    ("maze file: not an object", ["episode", "--maze", "list.json", "--method", "nearest-frontier"]),
    ("maze file: wrong format tag", ["episode", "--maze", "tag.json", "--method", "nearest-frontier"]),
    ("maze file: missing key", ["episode", "--maze", "nokey.json", "--method", "nearest-frontier"]),
    ("maze file: rows disagree with walls", ["episode", "--maze", "shape.json", "--method", "nearest-frontier"]),
    ("maze file: ragged walls row", ["episode", "--maze", "ragged.json", "--method", "nearest-frontier"]),
    ("maze file: wall value 64", ["episode", "--maze", "bits.json", "--method", "nearest-frontier"]),
    ("maze file: wall value -1", ["episode", "--maze", "negative.json", "--method", "nearest-frontier"]),
    ("maze file: wall value a string", ["episode", "--maze", "string.json", "--method", "nearest-frontier"]),
    ("maze file: opening to the outside", ["episode", "--maze", "outside.json", "--method", "nearest-frontier"]),
    ("maze file: asymmetric walls", ["episode", "--maze", "asym.json", "--method", "nearest-frontier"]),
    ("maze file: disconnected", ["episode", "--maze", "disconnected.json", "--method", "nearest-frontier"]),
    ("maze file: 500 rows (> 200)", ["episode", "--maze", "big.json", "--method", "nearest-frontier"]),
    (
        "maze file /2: walls contradict the mask",
        ["episode", "--maze", "contradict.json", "--method", "nearest-frontier"],
    ),
    (
        "episode --out in a missing folder",
        ["episode", "--size", "5", "--method", "nearest-frontier", "--out", "nowhere/e.json"],
    ),
    ("episode --out is a folder", ["episode", "--size", "5", "--method", "nearest-frontier", "--out", "adir"]),
    (
        "episode --gif in a missing folder",
        ["episode", "--size", "5", "--method", "nearest-frontier", "--gif", "nowhere/e.gif"],
    ),
    (
        "checkpoint missing",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "absent.safetensors", "--out", "keep.json"],
    ),
    (
        "checkpoint is a folder",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "adir", "--out", "keep.json"],
    ),
    (
        "checkpoint: random bytes",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "random.safetensors", "--out", "keep.json"],
    ),
    (
        "checkpoint: truncated",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "truncated.safetensors", "--out", "keep.json"],
    ),
    (
        "checkpoint: wrong architecture",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "wrongarch.safetensors", "--out", "keep.json"],
    ),
    (
        "checkpoint: code-running pickle",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "exploit.pkl", "--out", "keep.json"],
    ),
    (
        "checkpoint: code-running torch.save file",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "exploit.pt", "--out", "keep.json"],
    ),
    ("benchmark: unknown method", ["benchmark", "--methods", "dfs,teleport", "--out", "results"]),
    ("benchmark: empty --methods", ["benchmark", "--methods", ",", "--out", "results"]),
    ("benchmark: size 0", ["benchmark", "--sizes", "0", "--out", "results"]),
    ("benchmark: size 201", ["benchmark", "--methods", "dfs", "--sizes", "201", "--out", "results"]),
    ("benchmark: 0 mazes", ["benchmark", "--mazes", "0", "--out", "results"]),
    ("benchmark: 0 agents", ["benchmark", "--agents", "0", "--out", "results"]),
    (
        "benchmark: more agents than cells",
        ["benchmark", "--methods", "dfs", "--sizes", "3", "--agents", "10", "--mazes", "2", "--out", "results"],
    ),
    ("benchmark: 0 workers", ["benchmark", "--workers", "0", "--out", "results"]),
    ("benchmark: --max-steps 0", ["benchmark", "--methods", "dfs", "--max-steps", "0", "--out", "results"]),
    ("benchmark: negative --stall", ["benchmark", "--methods", "dfs", "--stall", "-0.1", "--out", "results"]),
    ("generalise: non-number --stall", ["generalise", "--methods", "dfs", "--stall", "abc", "--out", "results"]),
    ("benchmark: --comm-range 2.5", ["benchmark", "--methods", "dfs", "--comm-range", "2.5", "--out", "results"]),
    (
        "generalise: negative --comm-range",
        ["generalise", "--methods", "bamax", "--comm-range", "-2", "--out", "results"],
    ),
    (
        "generalise: non-integer --max-steps",
        ["generalise", "--methods", "dfs", "--max-steps", "many", "--out", "results"],
    ),
    ("conditions: negative range", ["conditions", "--methods", "dfs", "--ranges", "0,-1,inf", "--out", "results"]),
    ("conditions: empty item in --ranges", ["conditions", "--methods", "dfs", "--ranges", "0,,2", "--out", "results"]),
    ("conditions: stall 1", ["conditions", "--methods", "dfs", "--stalls", "0,1", "--out", "results"]),
    (
        "benchmark: unknown family in a list",
        ["benchmark", "--methods", "dfs", "--family", "paper,spiral", "--out", "results"],
    ),
    (
        "benchmark: --mask with --sizes",
        ["benchmark", "--methods", "dfs", "--mask", "plan.txt", "--sizes", "5", "--out", "results"],
    ),
    (
        "benchmark: team larger than a ring",
        ["benchmark", "--methods", "dfs", "--shape", "ring", "--sizes", "3", "--agents", "2", "7", "--out", "results"],
    ),
    ("benchmark: bad --shard", ["benchmark", "--methods", "dfs", "--shard", "3/2", "--out", "results"]),
    ("benchmark: --out is a file", ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "2", "--out", "afile"]),
    (
        "benchmark: --out cannot be created",
        ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "2", "--out", "/proc/bamax-results"],
    ),
    (
        "benchmark: checkpoint is a code-running pickle",
        [
            "benchmark",
            "--methods",
            "bamax",
            "--sizes",
            "4",
            "--mazes",
            "2",
            "--checkpoint",
            "exploit.pkl",
            "--out",
            "results",
        ],
    ),
    (
        "benchmark: checkpoint random bytes",
        [
            "benchmark",
            "--methods",
            "bamax",
            "--sizes",
            "4",
            "--mazes",
            "2",
            "--checkpoint",
            "random.safetensors",
            "--out",
            "results",
        ],
    ),
    ("train: size 0", ["train", "--recipe", "paper", "--size", "0", "--episodes", "2", "--out", "run"]),
    ("train: size 201", ["train", "--recipe", "paper", "--size", "201", "--episodes", "2", "--out", "run"]),
    ("train: 0 episodes", ["train", "--recipe", "paper", "--size", "4", "--episodes", "0", "--out", "run"]),
    (
        "train: non-integer episodes",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "many", "--out", "run"],
    ),
    (
        "train: 0 agents",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--agents", "0", "--out", "run"],
    ),
    (
        "train: more agents than cells",
        ["train", "--recipe", "paper", "--size", "2", "--episodes", "2", "--agents", "9", "--out", "run"],
    ),
    (
        "train: unknown reward",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--reward", "gold", "--out", "run"],
    ),
    (
        "train: unknown --set field",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--set", "warp=9", "--out", "run"],
    ),
    (
        "train: --set bad value",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--set", "lr=fast", "--out", "run"],
    ),
    (
        "train: --set without =",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--set", "lr", "--out", "run"],
    ),
    (
        "train: --resume with nothing to resume",
        ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--resume", "--out", "adir"],
    ),
    ("train: --out is a file", ["train", "--recipe", "paper", "--size", "4", "--episodes", "2", "--out", "afile"]),
    ("train: --out missing", ["train", "--recipe", "paper", "--size", "4", "--episodes", "2"]),
    ("train: unknown recipe", ["train", "--recipe", "magic", "--out", "run"]),
    ("train bamax: --episodes (a paper-recipe flag)", ["train", "--episodes", "5", "--out", "run"]),
    ("train bamax: bad team sizes", ["train", "--set", "agents=4,two", "--out", "run"]),
    ("train bamax: record_prob above 1", ["train", "--set", "record_prob=1.5", "--out", "run"]),
    ("train bamax: 0 rounds", ["train", "--set", "rounds=0", "--out", "run"]),
    ("train bamax: unknown family", ["train", "--family", "paper,gold", "--out", "run"]),
    ("train bamax: unknown shape", ["train", "--shape", "donut", "--out", "run"]),
    ("train paper: a family", ["train", "--recipe", "paper", "--family", "perfect", "--out", "run"]),
    ("train bamax: --out is a file", ["train", "--set", "rounds=1", "--set", "mazes_per_round=2", "--out", "afile"]),
    (
        "episode: bamax-paper checkpoint for bamax",
        ["episode", "--size", "5", "--method", "bamax", "--checkpoint", "good.safetensors"],
    ),
    (
        "episode: --checkpoint for a rule",
        ["episode", "--size", "5", "--method", "pocket", "--checkpoint", "good.safetensors"],
    ),
    (
        "benchmark: checkpoint fits no method run",
        [
            "benchmark",
            "--methods",
            "dfs",
            "--sizes",
            "4",
            "--mazes",
            "2",
            "--checkpoint",
            "good.safetensors",
            "--out",
            "results",
        ],
    ),
    ("episode --trail negative", ["episode", "--size", "5", "--method", "dfs", "--png", "keep.png", "--trail", "-2"]),
    ("episode --trail not a number", ["episode", "--size", "5", "--method", "dfs", "--gif", "e.gif", "--trail", "few"]),
    ("view: episode file missing", ["view", "absent.json", "--out", "v.html"]),
    ("view: malformed JSON", ["view", "garbage.json", "--out", "v.html"]),
    ("view: not an episode (a maze file)", ["view", "keep.json", "--out", "v.html"]),
    ("view: --out is a folder", ["view", "keep.json", "--out", "adir"]),
    ("view: --out in a missing folder", ["view", "keep.json", "--out", "nowhere/v.html"]),
    ("view: --out missing", ["view", "keep.json"]),
    ("view: --fps 0", ["view", "keep.json", "--out", "v.html", "--fps", "0"]),
    (
        "benchmark: --ray where no cluster listens",
        ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "1", "--ray", "127.0.0.1:9", "--out", "ray-out"],
    ),
    (
        "benchmark: --ray address without a port",
        ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "1", "--ray", "headnode", "--out", "ray-out"],
    ),
    ("train-seeds: no seeds", ["train-seeds", "--recipe", "paper", "--size", "4", "--episodes", "2", "--out", "seeds"]),
    ("train-seeds: negative seed", ["train-seeds", "--seeds", "-1", "--size", "4", "--out", "seeds"]),
    (
        "train-seeds: unknown --set field",
        [
            "train-seeds",
            "--recipe",
            "paper",
            "--seeds",
            "1",
            "2",
            "--size",
            "4",
            "--episodes",
            "2",
            "--set",
            "warp=9",
            "--out",
            "seeds",
        ],
    ),
    (
        "train-seeds: more agents than cells",
        ["train-seeds", "--seeds", "1", "--size", "2", "--agents", "9", "--out", "seeds"],
    ),
    # -- issue 20, the writing classes (1: viewer, 2: outputs, 3: records, 4: resume, 9: --ray) --
    ("class 1 view: method not a string", ["view", "notname.json", "--out", "v.html"]),
    ("class 1 view: hostile episode written over itself", ["view", "hostile.json", "--out", "hostile.json"]),
    (
        "class 2 maze --png in a missing folder (--out kept)",
        ["maze", "--size", "5", "--out", "keep.json", "--png", "nowhere/m.png"],
    ),
    ("class 2 maze --png same file as --out", ["maze", "--size", "5", "--out", "keep.json", "--png", "keep.json"]),
    ("class 2 maze --out is its --mask", ["maze", "--mask", "plan.txt", "--out", "plan.txt"]),
    ("class 2 maze --out is a FIFO", ["maze", "--size", "5", "--out", "pipe.fifo"]),
    ("class 2 maze --out is a dangling symlink", ["maze", "--size", "5", "--out", "dangling.json"]),
    ("class 2 view --out is a FIFO", ["view", "hostile.json", "--out", "pipe.fifo"]),
    (
        "class 2 episode --out is its --maze",
        ["episode", "--maze", "keep.json", "--method", "dfs", "--out", "keep.json"],
    ),
    (
        "class 2 episode --gif same file as --out",
        ["episode", "--size", "4", "--method", "dfs", "--out", "keep.json", "--gif", "keep.json"],
    ),
    (
        "class 2 episode --png in a missing folder (--out kept)",
        ["episode", "--size", "4", "--method", "dfs", "--out", "keep.json", "--png", "nowhere/e.png"],
    ),
    (
        "class 2 benchmark results.jsonl is a FIFO",
        ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "1", "--out", "fifo-out"],
    ),
    ("class 3 --merge: a record with steps 'many'", ["benchmark", "--merge", "badtype", "--out", "merged"]),
    ("class 3 --merge: a line that is no record", ["benchmark", "--merge", "badline", "--out", "merged"]),
    ("class 3 --merge: an empty results file", ["benchmark", "--merge", "emptyresults", "--out", "new-merge"]),
    ("class 3 --merge: a folder without results", ["benchmark", "--merge", "noresults", "--out", "merged"]),
    ("class 3 --report-only: a record with steps 'many'", ["benchmark", "--report-only", "--out", "badtype"]),
    (
        "class 4 --resume: the mask's cells changed",
        ["benchmark", "--methods", "dfs", "--mazes", "2", "--mask", "plan.txt", "--resume", "--out", "masked"],
    ),
    (
        "class 4 --resume: masked records without a hash",
        ["benchmark", "--methods", "dfs", "--mazes", "2", "--mask", "plan.txt", "--resume", "--out", "masked_old"],
    ),
    (
        "class 9 --ray at an HTTP server",
        [
            "benchmark",
            "--methods",
            "dfs",
            "--sizes",
            "4",
            "--mazes",
            "1",
            "--ray",
            f"127.0.0.1:{_FREE_PORT}",
            "--out",
            "ray-out",
        ],
    ),
    # -- issue 20, the reading half: classes 5 (hostile JSON and numbers), 6 (training values),
    # 8 (images as masks); class 7 (the Python API) is API_CASES below.
    ("5: maze file 100 000 brackets deep", ["episode", "--maze", "deep.json", "--method", "dfs"]),
    ("5: maze file with a 5 000-digit integer", ["episode", "--maze", "hugeint.json", "--method", "dfs"]),
    ("5: maze file with NaN", ["episode", "--maze", "nan.json", "--method", "dfs"]),
    ("5: maze file of an unknown family", ["episode", "--maze", "family.json", "--method", "dfs"]),
    ("5: maze file whose shape label contradicts its mask", ["episode", "--maze", "label.json", "--method", "dfs"]),
    ("5: episode file 100 000 brackets deep", ["view", "deep.json", "--out", "v.html"]),
    ("5: episode file with a 5 000-digit integer", ["view", "hugeint.json", "--out", "v.html"]),
    ("5: results 100 000 brackets deep", ["benchmark", "--report-only", "--out", "res-deep"]),
    ("5: results record of the wrong type", ["benchmark", "--report-only", "--out", "res-type"]),
    ("5: results record with a 5 000-digit integer", ["benchmark", "--report-only", "--out", "res-huge"]),
    ("5: merge of a record of the wrong type", ["benchmark", "--merge", "res-type", "--out", "results"]),
    ("5: --max-steps 2**63", ["episode", "--size", "5", "--method", "dfs", "--max-steps", "9223372036854775808"]),
    ("5: benchmark --max-steps 2**31", ["benchmark", "--methods", "dfs", "--max-steps", "2147483648", "--out", "r5"]),
    ("5: --seed 2**63", ["maze", "--size", "4", "--seed", "9223372036854775808", "--out", "keep.json"]),
    ("5: benchmark --seed 2**32", ["benchmark", "--methods", "dfs", "--seed", "4294967296", "--out", "r5"]),
    ("5: --agents of 5 000 digits", ["episode", "--size", "5", "--method", "dfs", "--agents", "9" * 5000]),
    ("5: --fail at step 2**64", ["episode", "--size", "5", "--method", "dfs", "--fail", "0@18446744073709551616"]),
    ("5: empty --methods", ["benchmark", "--methods", "", "--out", "r5"]),
    ("5: empty --family", ["benchmark", "--methods", "dfs", "--family", "", "--out", "r5"]),
    ("5: empty --shape", ["benchmark", "--methods", "dfs", "--shape", "", "--out", "r5"]),
    ("5: empty --out (maze)", ["maze", "--size", "4", "--out", ""]),
    ("5: empty --out (benchmark)", ["benchmark", "--methods", "dfs", "--sizes", "4", "--mazes", "1", "--out", ""]),
    ("5: empty --mask", ["maze", "--mask", "", "--out", "keep.json"]),
    ("5: empty episode file name", ["view", "", "--out", "v.html"]),
    ("6: bamax recipe learning_rate=inf", ["train", "--set", "learning_rate=inf", "--out", "r6"]),
    ("6: paper recipe learning_rate=inf", ["train", "--recipe", "paper", "--set", "learning_rate=inf", "--out", "r6"]),
    ("6: learning_rate=-1", ["train", "--recipe", "paper", "--set", "learning_rate=-1", "--out", "r6"]),
    ("6: target_update_interval=0", ["train", "--recipe", "paper", "--set", "target_update_interval=0", "--out", "r6"]),
    ("6: seed=-1", ["train", "--recipe", "paper", "--set", "seed=-1", "--out", "r6"]),
    ("6: updates_per_step=-1", ["train", "--recipe", "paper", "--set", "updates_per_step=-1", "--out", "r6"]),
    ("6: eps_start=5", ["train", "--recipe", "paper", "--set", "eps_start=5", "--out", "r6"]),
    ("6: eps_start below eps_end", ["train", "--recipe", "paper", "--set", "eps_start=0.01", "--out", "r6"]),
    ("6: gamma=nan", ["train", "--recipe", "paper", "--set", "gamma=nan", "--out", "r6"]),
    ("6: bamax recipe hidden=0", ["train", "--set", "hidden=0", "--out", "r6"]),
    ("8: mask a two-frame APNG", ["maze", "--mask", "anim.png", "--out", "keep.json"]),
    ("8: mask a 5000x5000 PNG", ["maze", "--mask", "huge.png", "--out", "keep.json"]),
    ("8: mask a folder", ["maze", "--mask", "adir", "--out", "keep.json"]),
]


#: Issue 20, class 7: the Python API. Each must raise BamaxError (``python benchmarks/bad_inputs.py``
#: runs them in-process after the commands; tests/test_bad_input.py too).
API_CASES = [
    ("7: parallel_env reset(seed=-1)", "bamax.parallel_env(5, 5).reset(seed=-1)"),
    ("7: parallel_env reset(seed='a')", "bamax.parallel_env(5, 5).reset(seed='a')"),
    ("7: parallel_env reset(seed=1.5)", "bamax.parallel_env(5, 5).reset(seed=1.5)"),
    ("7: parallel_env reset(seed=True)", "bamax.parallel_env(5, 5).reset(seed=True)"),
    ("7: parallel_env step([0, 1])", "e = bamax.parallel_env(5, 5, num_agents=2); e.reset(seed=0); e.step([0, 1])"),
    ("7: parallel_env step(None)", "e = bamax.parallel_env(5, 5, num_agents=2); e.reset(seed=0); e.step(None)"),
    ("7: parallel_env action None", "e = bamax.parallel_env(5, 5); e.reset(seed=0); e.step({'agent_0': None})"),
    ("7: parallel_env action 'E'", "e = bamax.parallel_env(5, 5); e.reset(seed=0); e.step({'agent_0': 'E'})"),
    ("7: mask of strings", "bamax.parallel_env(5, 5, mask=np.array([['1'] * 5] * 5))"),
    ("7: mask of floats", "bamax.parallel_env(5, 5, mask=np.ones((5, 5)))"),
    ("7: vector_env reset(seed=2**63)", "bamax.vector_env(2, 5, 5).reset(seed=2**63)"),
    ("7: vector_env reset(seed=[0, 'x'])", "bamax.vector_env(2, 5, 5).reset(seed=[0, 'x'])"),
    (
        "7: vector_env ragged actions",
        "v = bamax.vector_env(2, 5, 5, num_agents=2); v.reset(seed=0); v.step([[0, 1], [2]])",
    ),
    (
        "7: vector_env float actions",
        "v = bamax.vector_env(2, 5, 5, num_agents=2); v.reset(seed=0); v.step(np.zeros((2, 2)))",
    ),
    ("7: gym env reset(seed=-1)", "gymnasium.make('bamax/Explore-v0', size=5).unwrapped.reset(seed=-1)"),
    (
        "7: gym env step(None)",
        "g = gymnasium.make('bamax/Explore-v0', size=5).unwrapped; g.reset(seed=0); g.step(None)",
    ),
    ("7: max_steps=2**40", "bamax.parallel_env(5, 5, max_steps=2**40)"),
    ("7: parallel_env comm_range=-1", "bamax.parallel_env(5, 5, comm_range=-1)"),
    ("7: vector_env comm_range=2.5", "bamax.vector_env(2, 5, 5, comm_range=2.5)"),
    ("7: gym env comm_range=None", "gymnasium.make('bamax/Explore-v0', size=5, comm_range=None)"),
]


def run_api_case(code: str) -> str:
    """'' if ``code`` raised BamaxError, else what happened instead."""
    import gymnasium
    import numpy as np

    import bamax

    try:
        exec(code, {"bamax": bamax, "np": np, "gymnasium": gymnasium})  # noqa: S102 - our own cases
    except bamax.BamaxError as exc:
        return f"ok: {exc}"
    except Exception as exc:  # noqa: BLE001 - the verdict names it
        return f"{type(exc).__name__}: {exc}"
    return "no error"


def fingerprint(folder: Path) -> dict[str, str]:
    """Hashes of the files that a failed run must leave alone; for FIFOs, symlinks and other
    entries that are not regular files, their type (a run must not replace them either)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        mode = path.lstat().st_mode
        if stat.S_ISREG(mode) and path.name != MARKER:
            out[str(path.relative_to(folder))] = hashlib.sha256(path.read_bytes()).hexdigest()
        elif not stat.S_ISDIR(mode) and not stat.S_ISREG(mode):
            target = os.readlink(path) if stat.S_ISLNK(mode) else ""
            out[str(path.relative_to(folder))] = stat.filemode(mode)[0] + target
    return out


def verdict(code: int, stderr: str, before: dict, after: dict, folder: Path) -> str:
    """'' if the case was handled as promised, else what went wrong."""
    lines = [line for line in stderr.splitlines() if line.strip()]
    problems = []
    if code != 2:
        problems.append(f"exit {code}")
    if len(lines) != 1 or not lines[0].startswith("error: "):
        problems.append(f"{len(lines)} stderr lines")
    if "Traceback" in stderr:
        problems.append("traceback")
    changed = [name for name, digest in before.items() if after.get(name) != digest]
    if changed:
        problems.append(f"changed {', '.join(changed)}")
    if (folder / MARKER).exists():
        problems.append("PICKLE RAN CODE")
    return "; ".join(problems)


def _shown_arg(arg: str) -> str:
    """An argument as the table shows it: ``""`` for an empty one, a long one cut short."""
    if not arg:
        return '""'
    return arg if len(arg) <= 40 else f"{arg[:8]}...({len(arg)} characters)"


def run_case(argv: list[str], folder: Path) -> tuple[int, str]:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    proc = subprocess.run(
        [sys.executable, "-m", "bamax.cli", *argv], cwd=folder, capture_output=True, text=True, env=env, timeout=300
    )
    return proc.returncode, proc.stderr


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 unless every case is clean")
    parser.add_argument("--match", metavar="TEXT", help="run only the cases whose label contains TEXT")
    args = parser.parse_args(argv)
    cases = [(what, case) for what, case in CASES if args.match is None or args.match in what]
    rows, bad = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        make_files(folder)
        for what, case in cases:
            before = fingerprint(folder)
            code, stderr = run_case(case, folder)
            problem = verdict(code, stderr, before, fingerprint(folder), folder)
            bad += bool(problem)
            message = stderr.strip().splitlines()[-1] if stderr.strip() else "(nothing on stderr)"
            message = message.replace(str(folder) + os.sep, "")  # the scratch folder varies
            command = "bamax " + " ".join(_shown_arg(arg) for arg in case)
            rows.append(f"| {what} | `{command}` | {code} | `{message.replace('|', '/')}` | {problem or 'ok'} |")
    print("| bad input | command | exit | stderr | verdict |")
    print("|---|---|---:|---|---|")
    print("\n".join(rows))
    print(f"\n{len(cases)} cases, {bad} not handled as promised")

    api_rows = []
    for what, code in API_CASES:
        outcome = run_api_case(code)
        bad += not outcome.startswith("ok: ")
        message = outcome.removeprefix("ok: ")
        verdict_text = "ok" if outcome.startswith("ok: ") else "not a BamaxError"
        api_rows.append(f"| {what} | `{code}` | `{message.replace('|', '/')}` | {verdict_text} |")
    print("\nThe Python API (each must raise `BamaxError`):\n")
    print("| bad input | code | BamaxError | verdict |")
    print("|---|---|---|---|")
    print("\n".join(api_rows))
    print(f"\n{len(CASES) + len(API_CASES)} cases, {bad} not handled as promised")
    return 1 if (args.check and bad) else 0


if __name__ == "__main__":
    sys.exit(main())

"""``bamax view``: an episode file as one self-contained HTML page, played step by step.

The page (template ``viewer.html`` beside this module) holds the episode as inline JSON
and draws it with plain JavaScript on a ``<canvas>``: no network, no CDN, no files
beside it. It has play/pause, a step slider, agent trails, backtrack trips highlighted
(moves into cells already explored, the episode metric ``backtracks``) and the
coverage curve with the current step marked. The walls shown are those the team has
seen by that step (a checkbox shows the true maze).

An episode of a finite communication range (SPEC section 10: the file has ``comm_range``
and ``merge_groups``) adds a selector "map: shared / agent 0 / agent 1 ...": with an agent
chosen, the page draws that agent's own map at the current step -- cells explored by the
team but missing from its map are shaded, the walls are those it has seen -- and says
whom it merged with at that step.

What the page needs is computed here, once, from the checked record: per step the
agents' cells, whether each move was a backtrack move, and which trip it belongs to; with a
finite range, per agent and cell the first step the cell is in the agent's map (maps only
grow, so one number per cell gives every step), from the checker's own rebuild
(:func:`bamax.world.episode_file.rebuilt_maps`).
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import html
import json
import re
from importlib import resources
from pathlib import Path

import numpy as np

from bamax.core.conditions import UNLIMITED_RANGE
from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_text
from bamax.maze.types import Maze
from bamax.viz.render import agent_colour
from bamax.world.episode_file import check_episode, load_episode, positions_to_cells, rebuilt_maps

TEMPLATE = "viewer.html"
DATA_MARK = "/*EPISODE_DATA*/null"
TITLE_MARK = "{{TITLE}}"
CSP_MARK = "{{CSP}}"
_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029]")
_MARKS = re.compile("|".join(re.escape(mark) for mark in (DATA_MARK, TITLE_MARK, CSP_MARK)))


def backtrack_moves(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(T+1, k)`` flags of moves into explored cells and ``(T+1, k)`` trip numbers (0 = none).

    A backtrack trip is a maximal run of one agent's moves into already explored cells
    (cells stood on earlier, or earlier in the same step by a lower-index agent): the
    definition of the ``backtracks`` metric.
    """
    steps, k = cells.shape
    explored = np.zeros(cells.max() + 1, dtype=bool)
    explored[cells[0]] = True
    flags = np.zeros((steps, k), dtype=bool)
    trips = np.zeros((steps, k), dtype=np.int64)
    in_trip = np.zeros(k, dtype=bool)
    count = 0
    for t in range(1, steps):
        for i in range(k):
            moved = cells[t, i] != cells[t - 1, i]
            if not moved:
                continue
            back = bool(explored[cells[t, i]])
            explored[cells[t, i]] = True
            if back and not in_trip[i]:
                count += 1
            in_trip[i] = back
            flags[t, i] = back
            trips[t, i] = count if back else 0
    return flags, trips


def map_first_steps(record: dict, maze: Maze) -> list[list[int]]:
    """``[agent][cell]``: the first step at which the cell is in the agent's own map
    (``steps + 1``: never), rebuilt from positions and merge groups as the checker does."""
    positions = [[(int(r), int(c)) for r, c in step] for step in record["positions"]]
    never = len(positions)
    cols = maze.cols
    first = [[never] * (maze.rows * cols) for _ in positions[0]]
    for t, (_, gained) in enumerate(rebuilt_maps(positions, record["merge_groups"])):
        for i, cells in enumerate(gained):
            for r, c in cells:
                first[i][r * cols + c] = t
    return first


def _range_data(record: dict, maze: Maze) -> dict:
    """With a finite ``comm_range``: the range, each step's merge groups and the agents' maps."""
    comm_range = record.get("comm_range", UNLIMITED_RANGE)
    if comm_range == UNLIMITED_RANGE or "merge_groups" not in record:
        return {}
    groups = [[[int(i) for i in members] for members in step] for step in record["merge_groups"]]
    return {"comm_range": int(comm_range), "merge_groups": groups, "maps": map_first_steps(record, maze)}


def page_data(record: dict) -> dict:
    """The JSON the page draws: maze, colours, cells per step, backtrack flags, coverage."""
    maze = Maze.from_dict(record["maze"])
    cells = positions_to_cells(record["positions"], maze.cols)
    flags, trips = backtrack_moves(cells)
    return {
        "rows": maze.rows,
        "cols": maze.cols,
        "walls": np.asarray(maze.walls, dtype=int).tolist(),
        "exists": np.asarray(maze.exists, dtype=int).reshape(-1).tolist(),  # the maze's shape
        "method": record["method"],
        "seed": maze.seed,
        "agents": int(record["agents"]),
        "colours": ["#{:02x}{:02x}{:02x}".format(*agent_colour(i)) for i in range(int(record["agents"]))],
        "cells": cells.tolist(),
        "backtrack": flags.astype(int).tolist(),
        "trip": trips.tolist(),
        "coverage": [int(c) for c in record["metrics"]["coverage"]],
        "completed": bool(record["completed"]),
        "metrics": {key: record["metrics"][key] for key in ("steps", "backtracks", "backtrack_moves", "collisions")}
        | {"stalls": int(record["metrics"].get("stalls", 0))},
        "stall": float(record.get("stall", 0.0)),  # SPEC section 10 (checked by check_episode: a number)
    } | _range_data(record, maze)


def html_text(text: object) -> str:
    """``text`` safe as HTML text or a quoted attribute value: ``& < > " '`` escaped."""
    return html.escape(str(text), quote=True)


#: Characters that must not appear raw in JSON inside ``<script>``: ``<`` and ``>`` could
#: form ``</script>`` or ``<!--``, ``&`` an entity in XHTML, U+2028/2029 end a JS line.
_SCRIPT_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def script_json(data: object) -> str:
    """``data`` as JSON that stays data inside a ``<script>`` element whatever its strings hold."""
    text = json.dumps(data, separators=(",", ":"))
    return "".join(_SCRIPT_ESCAPES.get(char, char) for char in text)


def _sha256_source(source: str) -> str:
    """A CSP source allowing exactly the inline element whose text is ``source``."""
    return "'sha256-" + base64.b64encode(hashlib.sha256(source.encode()).digest()).decode() + "'"


def content_security_policy(template: str) -> str:
    """No network, no plugins, no forms, and only the template's own script and style block.

    Hashes (not ``'unsafe-inline'``) name the page's one ``<script>`` and one ``<style>``,
    so even markup that slipped into the page could not run script or restyle it.
    """
    script = re.search(r"<script>(.*?)</script>", template, re.S)
    style = re.search(r"<style>(.*?)</style>", template, re.S)
    assert script is not None and style is not None  # the template ships with the package
    return (
        "default-src 'none'; connect-src 'none'; img-src 'none'; base-uri 'none'; form-action 'none'; "
        f"script-src {_sha256_source(script.group(1))}; style-src {_sha256_source(style.group(1))}"
    )


def render_page(record: dict, fps: int = 8) -> str:
    """The whole HTML page for a checked episode record.

    Every marker is replaced in one pass over the template, so text from the file (the
    method's name in the title, the data) is never searched for markers again.
    """
    template = resources.files("bamax.viz").joinpath(TEMPLATE).read_text(encoding="utf-8")
    data = page_data(record)
    data["fps"] = int(fps)
    title = f"bamax: {data['method']} on {data['rows']}x{data['cols']}, {data['agents']} agents"
    values = {
        DATA_MARK: script_json(data),
        TITLE_MARK: html_text(title),
        CSP_MARK: html_text(content_security_policy(template)),
    }
    return _MARKS.sub(lambda match: values[match.group(0)], template)


def write_view(episode_path: str | Path, out_path: str | Path, fps: int = 8) -> dict:
    """Check the episode file, write the page atomically; return the page's data summary."""
    record = load_episode(episode_path)
    try:
        check_episode(record, seeded_starts=False)
    except BamaxError as exc:
        raise BamaxError(f"{episode_path}: {exc}") from None
    atomic_write_text(out_path, render_page(record, fps))
    return record


def main(args: argparse.Namespace) -> int:
    """``bamax view EPISODE --out FILE``."""
    if not 1 <= args.fps <= 60:
        raise BamaxError(f"--fps must be between 1 and 60, got {args.fps}")
    from bamax.core.files import check_outputs

    (out,) = check_outputs({"--out": args.out}, [args.episode])
    record = write_view(args.episode, out, args.fps)
    method = _CONTROL.sub("?", str(record["method"]))  # the file's text never drives the terminal
    print(f"wrote {out} ({method}, {record['steps']} steps, {record['agents']} agents)")
    return 0

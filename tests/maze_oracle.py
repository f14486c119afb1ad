"""An independent checker of maze files (SPEC sections 1, 2 and 9), for the tests.

It shares nothing with ``bamax``: the neighbour offsets are restated from SPEC section 1
and connectivity is networkx's. ``problems(data)`` lists every rule a parsed
``bamax-maze/1`` or ``/2`` object breaks (empty: the maze is valid).
"""

from __future__ import annotations

import networkx as nx

OFFSETS = (
    ((0, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0)),  # even rows
    ((0, 1), (-1, 1), (-1, 0), (0, -1), (1, 0), (1, 1)),  # odd rows
)


def neighbours(rows: int, cols: int, r: int, c: int):
    """``(d, (nr, nc))`` for the six sides; the cell may be off-grid."""
    for d, (dr, dc) in enumerate(OFFSETS[r % 2]):
        yield d, (r + dr, c + dc)


def cell_graph(data: dict) -> nx.Graph:
    """Existing cells joined through open sides."""
    rows, cols, walls = data["rows"], data["cols"], data["walls"]
    mask = data.get("mask") or [[1] * cols for _ in range(rows)]
    g = nx.Graph()
    g.add_nodes_from((r, c) for r in range(rows) for c in range(cols) if mask[r][c])
    for r, c in list(g.nodes):
        for d, other in neighbours(rows, cols, r, c):
            if not (walls[r][c] >> d) & 1 and other in g:
                g.add_edge((r, c), other)
    return g


def problems(data: dict) -> list[str]:
    found = []
    rows, cols, walls = data["rows"], data["cols"], data["walls"]
    version = data["format"]
    if version == "bamax-maze/2":
        for key in ("family", "shape", "mask"):
            if key not in data:
                found.append(f"missing {key}")
        mask = data["mask"]
    elif version == "bamax-maze/1":
        mask = [[1] * cols for _ in range(rows)]
    else:
        return [f"unknown format {version}"]
    exists = {(r, c) for r in range(rows) for c in range(cols) if mask[r][c]}
    for r in range(rows):
        for c in range(cols):
            w = walls[r][c]
            if (r, c) not in exists:
                if w != 63:
                    found.append(f"missing cell {(r, c)} is not walled all round ({w})")
                continue
            for d, (nr, nc) in neighbours(rows, cols, r, c):
                is_open = not (w >> d) & 1
                if (nr, nc) not in exists:
                    if is_open:
                        found.append(f"cell {(r, c)} side {d} is open toward a missing or outside cell")
                    continue
                back = not (walls[nr][nc] >> ((d + 3) % 6)) & 1
                if is_open != back:
                    found.append(f"asymmetric wall between {(r, c)} and {(nr, nc)}")
    if len(exists) < 2:
        found.append("fewer than two cells")
    elif not nx.is_connected(cell_graph(data)):
        found.append("not connected")
    return found


def in_shape_degree(data: dict, r: int, c: int) -> int:
    mask = data.get("mask") or [[1] * data["cols"] for _ in range(data["rows"])]
    return sum(
        1
        for _, (nr, nc) in neighbours(data["rows"], data["cols"], r, c)
        if 0 <= nr < data["rows"] and 0 <= nc < data["cols"] and mask[nr][nc]
    )

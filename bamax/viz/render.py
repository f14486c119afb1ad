"""Pictures of hex mazes: PNG stills and GIF animations, built with numpy (and Pillow for text).

The look follows the paper's Figure 1: pointy-top hexagons in odd-r layout, walls as
thick dark lines, unexplored cells grey, explored cells pale, each agent a smaller
hexagon in its own colour (green, blue, red, then more).

Speed: everything that depends only on the maze is drawn once into a
:class:`MazeCanvas` - a per-pixel *slot* image, where a slot is "rim of cell c",
"core of cell c", "wall" or "background". A frame is then one table lookup and one
gather, ``palette[colour_of_slot[slot_of_pixel]]``; no matplotlib, no per-frame drawing.

What an episode picture shows (:class:`PictureOptions`; :data:`PLAIN` is the bare drawing):
by default only the walls the team has seen by that step (a wall is seen once a cell it
borders is explored; ``true_maze`` draws them all), and a panel below the maze with the
step and coverage counter and each agent's id in its colour (``legend``); optionally each
agent's recent path (``trail``). Text and trail lines are drawn with Pillow straight into
palette indices (no anti-aliasing), so frames keep the exact palette.
:class:`Display` is what the environments' ``render()`` does with a picture.

Long episodes: a GIF shows at most ``max_frames`` frames (default
:data:`MAX_GIF_FRAMES`), evenly spaced over the episode and always including the first
and last; explored state in each frame is exact (cumulative up to that step), only
the in-between steps are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from bamax.core.errors import BamaxError
from bamax.core.files import atomic_write_bytes

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from matplotlib.image import AxesImage

SQRT3 = np.sqrt(3.0)
MAX_GIF_FRAMES = 300
#: Colours: background, wall, unexplored, explored, then the agents.
BACKGROUND, WALL, UNEXPLORED, EXPLORED, GRID = 0, 1, 2, 3, 4
_BASE_COLOURS = [(255, 255, 255), (30, 30, 40), (185, 185, 190), (250, 244, 222), (150, 150, 158)]
AGENT_COLOURS = [
    (40, 170, 60),  # green
    (40, 90, 220),  # blue
    (220, 40, 40),  # red
    (240, 150, 20),  # orange
    (150, 60, 190),  # purple
    (20, 180, 190),  # cyan
    (230, 70, 170),  # magenta
    (130, 90, 40),  # brown
    (120, 200, 30),  # lime
    (20, 40, 120),  # navy
]
#: Size of the agent token relative to its cell (hexagon radius ratio); below
#: ``_SMALL_RADIUS`` pixels an agent fills its whole cell and the faint outline of open
#: sides is left out, so that walls and agents stay legible on big mazes.
_AGENT_SCALE = 0.62
_SMALL_RADIUS = 8


def agent_colour(i: int) -> tuple[int, int, int]:
    """The colour of agent ``i``: the fixed list, then golden-angle hues for larger teams."""
    if i < len(AGENT_COLOURS):
        return AGENT_COLOURS[i]
    hue = (i * 0.618033988749895) % 1.0
    import colorsys

    return cast("tuple[int, int, int]", tuple(int(255 * x) for x in colorsys.hsv_to_rgb(hue, 0.85, 0.85)))


def default_radius(rows: int, cols: int) -> int:
    """Hexagon radius in pixels: about 700 px wide pictures, 3..18 px per cell."""
    return int(np.clip(700 / (SQRT3 * (max(cols, rows * 0.87) + 0.5)), 3, 18))


class MazeCanvas:
    """The static drawing of one maze; :meth:`frame` composes a picture in one gather."""

    def __init__(self, maze, radius: int | None = None):
        self.maze = maze
        self.num_cells = n = maze.num_cells
        self.radius = r = float(radius or default_radius(maze.rows, maze.cols))
        self.margin = m = max(2.0, r * 0.4)
        self.width = int(np.ceil(SQRT3 * r * (maze.cols + 0.5) + 2 * m))
        self.height = int(np.ceil(r * (1.5 * (maze.rows - 1) + 2) + 2 * m))
        cell, inside_core = self._pixel_cells()
        # A cell outside the maze's shape is background, with no walls (SPEC section 9).
        exists = np.asarray(getattr(maze, "exists", np.ones(n, bool)), dtype=bool)
        cell = np.where(exists[np.maximum(cell, 0)], cell, -1)
        # Slots: 0..n-1 rim of a cell, n..2n-1 core of a cell, 2n wall, 2n+1 background,
        # 2n+2 the faint outline of open sides (so that the hexagons show everywhere).
        slot = np.where(inside_core, cell + n, cell)
        slot = np.where(cell < 0, 2 * n + 1, slot)
        if r >= _SMALL_RADIUS:
            slot[self._side_mask(np.ones_like(maze.open_sides) & exists[:, None], thin=True) & (cell >= 0)] = 2 * n + 2
        # Walls of existing cells: each wall pixel with the cells whose sides it draws (seen
        # once one is explored) and the slot it would have without walls (how an unseen wall
        # is drawn). A missing cell is background, not walls.
        pixels, self._wall_owner = self._side_pixels(~maze.open_sides & exists[:, None])
        self._wall_pixels, self._owner_pixel = np.unique(pixels, return_inverse=True)
        self._under_wall = slot.reshape(-1)[self._wall_pixels].astype(np.int32)
        slot.reshape(-1)[self._wall_pixels] = 2 * n
        self.slot = slot.astype(np.int32)

    # -- static drawing ----------------------------------------------------------------
    def centres(self) -> np.ndarray:
        """``(N, 2)`` pixel centres ``(x, y)`` of every cell."""
        row, col = np.divmod(np.arange(self.num_cells), self.maze.cols)
        x = self.margin + SQRT3 * self.radius * (col + 0.5 * (row & 1) + 0.5)
        y = self.margin + self.radius * (1.0 + 1.5 * row)
        return np.stack([x, y], axis=1)

    def _pixel_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Per pixel: the cell it lies in (-1 outside) and whether it is in the agent core.

        Pixel -> axial hex coordinates -> cube rounding -> odd-r offset (the standard
        conversion for pointy-top hexagons).
        """
        r, m = self.radius, self.margin
        ys, xs = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64) + 0.5
        px = xs - m - SQRT3 * r * 0.5  # relative to the centre of cell (0, 0)
        py = ys - m - r
        q = (SQRT3 / 3 * px - py / 3) / r
        s = (2 / 3 * py) / r
        cq, cs = _cube_round(q, s)
        row = cs
        col = cq + (cs - (cs & 1)) // 2
        inside = (row >= 0) & (row < self.maze.rows) & (col >= 0) & (col < self.maze.cols)
        cell = np.where(inside, row * self.maze.cols + col, -1)
        centre = self.centres()[np.maximum(cell, 0)]
        scale = _AGENT_SCALE if r >= _SMALL_RADIUS else 1.0
        core = _inside_hexagon(xs - centre[..., 0], ys - centre[..., 1], r * scale)
        return cell, core & inside

    def _side_mask(self, which: np.ndarray, thin: bool = False) -> np.ndarray:
        """Lines along the sides ``which`` (N, 6): dense points on each, stamped as discs.

        Thick for walls; ``thin`` (about one pixel) for the outline of every hexagon.
        """
        mask = np.zeros(self.height * self.width, dtype=bool)
        mask[self._side_pixels(which, thin)[0]] = True
        return mask.reshape(self.height, self.width)

    def _side_pixels(self, which: np.ndarray, thin: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(flat pixel, cell)`` pairs (unique) of the lines along the sides ``which``."""
        r = self.radius
        cells, sides = np.nonzero(which)
        # Each inner wall appears on both of its cells; drawing it twice is harmless.
        centre = self.centres()[cells]
        a = np.deg2rad(-60.0 * sides - 30.0)
        b = np.deg2rad(-60.0 * sides + 30.0)
        start = centre + r * np.stack([np.cos(a), np.sin(a)], axis=1)
        end = centre + r * np.stack([np.cos(b), np.sin(b)], axis=1)
        samples = max(2, int(np.ceil(r)) + 1)
        u = np.linspace(0.0, 1.0, samples)[None, :, None]
        points = (start[:, None, :] * (1 - u) + end[:, None, :] * u).reshape(-1, 2)
        half = 0.5 if thin else max(1.0, r / 9.0)
        stamp = _disc_offsets(half)
        px = np.floor(points[:, None, 0] + stamp[None, :, 0]).astype(np.int64).ravel()
        py = np.floor(points[:, None, 1] + stamp[None, :, 1]).astype(np.int64).ravel()
        owner = np.repeat(np.repeat(cells, samples), len(stamp))
        keep = (px >= 0) & (px < self.width) & (py >= 0) & (py < self.height)
        pairs = np.unique(np.stack([py[keep] * self.width + px[keep], owner[keep]], axis=1), axis=0)
        return pairs[:, 0], pairs[:, 1]

    # -- frames ------------------------------------------------------------------------
    def colour_ids(self, explored: np.ndarray, positions: np.ndarray, true_maze: bool = True) -> np.ndarray:
        """``(H, W)`` uint8 palette index of every pixel for one state.

        ``true_maze=False`` draws only the walls the team has seen: a wall is seen once a
        cell it borders is explored (standing on a cell reveals its six sides); an unseen
        wall is drawn as if the side were open.
        """
        n = self.num_cells
        explored = np.asarray(explored, dtype=bool).reshape(-1)
        if explored.shape != (n,):
            raise BamaxError(f"explored must have {n} cells, got {explored.shape}")
        positions = np.asarray(positions, dtype=np.int64).reshape(-1)
        table = np.empty(2 * n + 3, dtype=np.uint8)
        table[:n] = np.where(explored, EXPLORED, UNEXPLORED)
        table[n : 2 * n] = table[:n]
        table[n + positions] = (len(_BASE_COLOURS) + np.arange(len(positions))).astype(np.uint8)
        table[2 * n], table[2 * n + 1], table[2 * n + 2] = WALL, BACKGROUND, GRID
        ids = table[self.slot]
        if not true_maze:
            seen = np.zeros(len(self._wall_pixels), dtype=bool)
            seen[self._owner_pixel[explored[self._wall_owner]]] = True
            ids.reshape(-1)[self._wall_pixels[~seen]] = table[self._under_wall[~seen]]
        return ids

    def frame(self, explored: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """``(H, W, 3)`` uint8 RGB picture of one state."""
        return palette(len(np.asarray(positions).reshape(-1)))[self.colour_ids(explored, positions)]


@lru_cache(maxsize=16)
def palette(num_agents: int) -> np.ndarray:
    """``(5 + k, 3)`` uint8: the base colours followed by the agents' colours."""
    if num_agents > 256 - len(_BASE_COLOURS):
        raise BamaxError(f"pictures support at most {256 - len(_BASE_COLOURS)} agents")
    colours = _BASE_COLOURS + [agent_colour(i) for i in range(num_agents)]
    table = np.array(colours, dtype=np.uint8)
    table.setflags(write=False)
    return table


def _cube_round(q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Round fractional axial coordinates to the hexagon that contains them."""
    x, z = q, s
    y = -x - z
    rx, ry, rz = np.round(x), np.round(y), np.round(z)
    dx, dy, dz = np.abs(rx - x), np.abs(ry - y), np.abs(rz - z)
    fix_x = (dx > dy) & (dx > dz)
    fix_z = ~fix_x & (dz >= dy)
    rx = np.where(fix_x, -ry - rz, rx)
    rz = np.where(fix_z, -rx - ry, rz)
    return rx.astype(np.int64), rz.astype(np.int64)


def _inside_hexagon(dx: np.ndarray, dy: np.ndarray, radius: float) -> np.ndarray:
    """Points within a pointy-top hexagon of ``radius`` (centre to corner) at the origin."""
    ax, ay = np.abs(dx), np.abs(dy)
    apothem = radius * SQRT3 / 2
    return (ax <= apothem) & (ax * 0.5 + ay * SQRT3 / 2 <= apothem)


@lru_cache(maxsize=32)
def _disc_offsets(half: float) -> np.ndarray:
    reach = int(np.ceil(half))
    dy, dx = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    inside = dx**2 + dy**2 <= half**2 + 0.25
    return np.stack([dx[inside], dy[inside]], axis=1).astype(np.float64)


_CANVASES: dict = {}
_MAX_CANVASES = 8


def canvas_for(maze) -> MazeCanvas:
    """The default-size canvas of a maze, cached by shape and walls (the last few mazes)."""
    key = (maze.rows, maze.cols, maze.walls.tobytes())
    canvas = _CANVASES.pop(key, None) or MazeCanvas(maze)
    _CANVASES[key] = canvas  # most recently used last
    while len(_CANVASES) > _MAX_CANVASES:
        del _CANVASES[next(iter(_CANVASES))]
    return canvas


def render_frame(maze, explored: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` uint8 picture: ``explored`` ``(N,)`` bool, ``positions`` ``(k,)`` cells."""
    return canvas_for(maze).frame(explored, positions)


# -- pictures a person reads: legend, counter, trails, seen walls --------------------------
@dataclass(frozen=True)
class PictureOptions:
    """What episode pictures (PNG, GIF, env render) show besides the maze and the agents."""

    legend: bool = True
    """a panel below the maze: step and coverage counter, each agent's id in its colour"""
    trail: int = 0
    """each agent's path behind it: the last ``trail`` steps; 0 none, ``TRAIL_ALL`` (-1) all"""
    true_maze: bool = False
    """draw every wall; default: only walls the team has seen (sides of explored cells)"""

    def __post_init__(self) -> None:
        if isinstance(self.trail, bool) or not isinstance(self.trail, (int, np.integer)) or self.trail < TRAIL_ALL:
            raise BamaxError(
                f"trail must be a number of steps >= 0 or {TRAIL_ALL} (the whole path), got {self.trail!r}"
            )


TRAIL_ALL = -1
#: The bare drawing (no panel, every wall): what :func:`render_frame` and maze maps show.
PLAIN = PictureOptions(legend=False, true_maze=True)


def options_from_args(args) -> PictureOptions:
    """The :class:`PictureOptions` of the ``--trail``, ``--true-maze``, ``--no-legend`` flags."""
    return PictureOptions(legend=not args.no_legend, trail=parse_trail(args.trail), true_maze=args.true_maze)


def parse_trail(text: str) -> int:
    """``--trail`` on the command line: ``N`` steps or ``all``."""
    if text == "all":
        return TRAIL_ALL
    try:
        value = int(text)
    except ValueError:
        value = -2
    if value < 0:
        raise BamaxError(f"--trail must be a number of steps >= 0 or 'all', got {text!r}")
    return value


def picture_ids(
    maze,
    cells: np.ndarray,
    t: int,
    options: PictureOptions = PictureOptions(),
    first: np.ndarray | None = None,
    total_steps: int | None = None,
) -> np.ndarray:
    """``(H', W)`` palette indices of the state after step ``t`` of ``(T+1, k)`` cells.

    ``first`` (:func:`explored_over_time`, computed once per episode) saves recomputing
    it per frame; ``total_steps`` is shown in the counter (``step t / T``).
    """
    canvas = canvas_for(maze)
    cells = np.asarray(cells, dtype=np.int64)
    first = explored_over_time(maze.num_cells, cells) if first is None else first
    explored = first <= t
    ids = canvas.colour_ids(explored, cells[t], true_maze=options.true_maze)
    if options.trail:
        start = 0 if options.trail == TRAIL_ALL else max(0, t - options.trail)
        draw_trails(canvas, ids, cells[start : t + 1])
    if not options.legend:
        return ids
    counter = f"step {t}" + ("" if total_steps is None else f"/{total_steps}")
    total = maze.cell_count  # cells of the maze's shape
    counter += f"   explored {int(explored.sum())}/{total} ({100 * explored.sum() / total:.0f}%)"
    return np.vstack([ids, legend_panel(canvas.width, cells.shape[1], counter)])


def draw_trails(canvas: MazeCanvas, ids: np.ndarray, path: np.ndarray) -> None:
    """Draw, in place, each agent's path ``(steps, k)`` as a line in its colour, under its token."""
    if len(path) < 2:
        return
    from PIL import Image, ImageDraw

    image = Image.fromarray(ids, mode="P")
    draw = ImageDraw.Draw(image)
    centres = canvas.centres()
    width = max(1, int(round(canvas.radius / 5)))
    for agent in range(path.shape[1]):
        points = [tuple(xy) for xy in centres[path[:, agent]]]
        draw.line(points, fill=len(_BASE_COLOURS) + agent, width=width, joint="curve")
    drawn = np.asarray(image)
    tokens = np.isin(canvas.slot, canvas.num_cells + path[-1])  # agents stay on top of trails
    ids[~tokens] = drawn[~tokens]


@lru_cache(maxsize=64)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def legend_panel(width: int, num_agents: int, counter: str) -> np.ndarray:
    """``(h, width)`` palette indices: the counter line, then ``agent_i`` in its colour."""
    from PIL import Image, ImageDraw

    size = 12 if width >= 240 else 10
    font, line = _font(size), size + 6
    entries = [f"agent_{i}" for i in range(num_agents)]
    widths = [int(font.getlength(text)) + size + 12 for text in entries]
    rows: list[list[tuple[int, int]]]
    rows, x = [[]], 4
    for i, w in enumerate(widths):
        if rows[-1] and x + w > width - 4:
            rows.append([])
            x = 4
        rows[-1].append((i, x))
        x += w
    image = Image.new("P", (width, line * (1 + len(rows)) + 4), BACKGROUND)
    draw = ImageDraw.Draw(image)
    draw.fontmode = "1"  # no anti-aliasing: pictures keep their exact palette
    draw.text((4, 3), counter, fill=WALL, font=font)
    for row, entries_in_row in enumerate(rows, start=1):
        y = 3 + row * line
        for i, x in entries_in_row:
            draw.rectangle((x, y + 1, x + size, y + size + 1), fill=len(_BASE_COLOURS) + i)
            draw.text((x + size + 4, y), entries[i], fill=WALL, font=font)
    return np.asarray(image)


def render_state(maze, history: list, t: int, options: PictureOptions = PictureOptions()) -> np.ndarray:
    """The picture after step ``t`` of a recorded world (``history``: ``(1, k)`` cells per step)."""
    cells = np.stack([h[0] for h in history[: t + 1]])
    return palette(cells.shape[1])[picture_ids(maze, cells, t, options)]


# -- files ------------------------------------------------------------------------------
def _encode(image_or_frames, extension: str, **kwargs) -> bytes:
    import imageio.v3 as iio

    return iio.imwrite("<bytes>", image_or_frames, extension=extension, **kwargs)


def save_png(image: np.ndarray, path: str | Path) -> None:
    atomic_write_bytes(path, _encode(image, ".png"))


def save_maze_png(maze, path: str | Path) -> None:
    """The bare maze as a map: every cell in the pale (explored) colour, no agents."""
    canvas = canvas_for(maze)
    save_png(canvas.frame(np.ones(maze.num_cells, bool), np.zeros(0, np.int64)), path)


def explored_over_time(num_cells: int, cells: np.ndarray) -> np.ndarray:
    """``(N,)`` first step at which each cell was stood on (``T + 1`` if never)."""
    cells = np.asarray(cells, dtype=np.int64)
    steps = len(cells)
    first = np.full(num_cells, steps, dtype=np.int64)
    times = np.broadcast_to(np.arange(steps)[:, None], cells.shape)
    np.minimum.at(first, cells.ravel(), times.ravel())
    return first


def save_episode_png(
    maze, cells: np.ndarray, path: str | Path, step: int | None = None, options: PictureOptions = PictureOptions()
) -> None:
    """The state after ``step`` (default: the last) of an episode given as ``(T+1, k)`` cells."""
    cells = np.asarray(cells, dtype=np.int64)
    t = len(cells) - 1 if step is None else int(step)
    ids = picture_ids(maze, cells, t, options, total_steps=len(cells) - 1)
    save_png(palette(cells.shape[1])[ids], path)


def frame_steps(num_steps: int, max_frames: int = MAX_GIF_FRAMES) -> np.ndarray:
    """Which of steps ``0..num_steps`` an animation shows: all, or ``max_frames`` evenly spaced."""
    if max_frames < 2:
        raise BamaxError("an animation needs at least 2 frames")
    if num_steps + 1 <= max_frames:
        return np.arange(num_steps + 1)
    return np.unique(np.round(np.linspace(0, num_steps, max_frames)).astype(np.int64))


def episode_frames(
    maze, cells: np.ndarray, max_frames: int = MAX_GIF_FRAMES, options: PictureOptions = PictureOptions()
) -> np.ndarray:
    """``(F, H, W, 3)`` uint8 frames of an episode (subsampled to ``max_frames``)."""
    colours = palette(np.asarray(cells).shape[1])
    return colours[_episode_colour_ids(maze, cells, max_frames, options)]


def _episode_colour_ids(maze, cells: np.ndarray, max_frames: int, options: PictureOptions) -> np.ndarray:
    """``(F, H, W)`` palette indices of the frames an animation shows."""
    cells = np.asarray(cells, dtype=np.int64)
    first = explored_over_time(maze.num_cells, cells)
    steps = frame_steps(len(cells) - 1, max_frames)
    total = len(cells) - 1
    return np.stack([picture_ids(maze, cells, t, options, first, total) for t in steps])


def save_episode_gif(
    maze,
    cells: np.ndarray,
    path: str | Path,
    fps: float = 12.0,
    max_frames: int = MAX_GIF_FRAMES,
    options: PictureOptions = PictureOptions(),
) -> None:
    """An animated GIF of an episode given as ``(T+1, k)`` flat cells (looping forever).

    Frames are written as palette images with the exact palette of :func:`palette`
    (Pillow, which imageio's GIF writer uses underneath): nothing to quantise, so the
    colours are exact and writing is several times faster than handing imageio RGB
    frames (``optimize`` lets Pillow store only the changed part of each frame,
    about 7x smaller). Frame durations are in milliseconds (``1000 / fps``); the last frame is
    held for a second so the final state can be seen.
    """
    import io

    from PIL import Image

    if fps <= 0:
        raise BamaxError(f"fps must be positive, got {fps}")
    cells = np.asarray(cells, dtype=np.int64)
    ids = _episode_colour_ids(maze, cells, max_frames, options)
    flat_palette = palette(cells.shape[1]).reshape(-1).tolist()
    images = []
    for frame in ids:
        image = Image.fromarray(frame, mode="P")
        image.putpalette(flat_palette)
        images.append(image)
    per_frame = max(20, int(round(1000 / fps)))
    durations = [per_frame] * len(images)
    durations[-1] = max(per_frame, 1000)
    buffer = io.BytesIO()
    images[0].save(
        buffer, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0, optimize=True
    )
    atomic_write_bytes(path, buffer.getvalue())


RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: object) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise BamaxError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
    return render_mode


class Display:
    """An env's ``render()``: return the picture (``rgb_array``) or show it in a :class:`Window` (``human``)."""

    def __init__(self, render_mode: str | None, title: str, fps: float):
        self.render_mode = check_render_mode(render_mode)
        self.title, self.fps = title, fps
        self._window: Window | None = None

    def render(self, image: np.ndarray) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return image
        if self._window is None:
            self._window = Window(self.title, self.fps)
        self._window.show(image)
        return None

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None


class Window:
    """A matplotlib window showing frames (``render_mode="human"``).

    Where no window can open (no display, or a non-interactive matplotlib backend, as on
    a headless server) it warns once and shows nothing: environments stay usable there.
    """

    def __init__(self, title: str, fps: float):
        self.title, self.pause = title, 1.0 / fps
        self._figure: Figure | None
        self._image: AxesImage | None
        self._figure = self._image = None
        self.available = _interactive_display()
        if not self.available:
            import warnings

            warnings.warn(
                "render_mode='human': no display here, nothing is shown "
                "(use render_mode='rgb_array' or env.frame() for the picture)",
                stacklevel=3,
            )

    def show(self, image: np.ndarray) -> None:
        if not self.available:
            return
        import matplotlib.pyplot as plt

        if self._figure is None:
            plt.ion()
            self._figure, axes = plt.subplots(num=self.title)
            axes.set_axis_off()
            self._image = axes.imshow(image)
        else:
            assert self._image is not None  # set with _figure
            self._image.set_data(image)
        plt.pause(self.pause)

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None


def _interactive_display() -> bool:
    """Whether a matplotlib window can open here (a display and an interactive backend)."""
    import os
    import sys

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    import matplotlib
    from matplotlib.backends import BackendFilter, backend_registry

    interactive = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    return matplotlib.get_backend().lower() in {name.lower() for name in interactive}

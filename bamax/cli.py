"""The ``bamax`` command line (SPEC section 7).

Each subcommand's arguments are declared here (cheap to import: ``bamax --help`` never
loads torch); its work lives in the module named in ``_COMMANDS``. Bad input of any
kind ends with exit status 2 and one ``error: ...`` line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from importlib import import_module

from bamax.core import startup
from bamax.core.errors import BamaxError
from bamax.core.untrusted import MAX_STEPS as UNTRUSTED_MAX_STEPS
from bamax.maze.flags import maze_kind_from_args, shape_from_args

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one ``error:`` line (not usage + message)."""

    def error(self, message: str):  # noqa: D401 - argparse's hook
        raise BamaxError(message)


#: Every integer flag is at most this (seeds and counts live in int64 arrays).
MAX_INT = 2**63 - 1
#: Largest ``--max-steps`` (:data:`bamax.core.untrusted.MAX_STEPS`, the Python API's limit too).
MAX_STEPS = UNTRUSTED_MAX_STEPS
#: Largest ``--seed S`` of a sweep: its maze seeds ``30_000_000 + S * 100_000 + i`` stay in int64.
MAX_SWEEP_SEED = 2**32 - 1
#: Largest ``--agents``: the cells of the largest grid (200 x 200).
MAX_AGENTS = 40_000
#: Flags whose text names a file, a folder or a list: given, they must not be empty
#: (``--out ""`` would write into the current folder, ``--methods ""`` run the defaults).
NONEMPTY_FLAGS = (
    "out", "png", "gif", "mask", "maze", "checkpoint", "methods", "family", "shape", "reward", "episode", "merge",
)  # fmt: skip


def int_in(low: int, high: int):
    """An argparse type: an integer ``low..high``, range-checked before any use of its value."""

    def parse(text: str) -> int:
        digits = text.strip().lstrip("+-")
        if len(digits) > 20 and digits.isdigit():  # beyond int64: no need to convert it
            value = low - 1 if text.strip().startswith("-") else high + 1
        else:
            value = _integer(text)
        if value < low:
            kind = "positive" if low == 1 else "non-negative" if low == 0 else f">= {low}"
            shown = text if len(text) <= 30 else f"a {len(text.strip())}-digit number"
            raise argparse.ArgumentTypeError(f"must be a {kind} integer, got {shown!r}")
        if value > high:
            shown = text if len(text) <= 30 else f"a {len(text.strip())}-digit number"
            raise argparse.ArgumentTypeError(f"must be at most {high}, got {shown!r}")
        return value

    parse.__name__ = "integer"  # what argparse names in "invalid integer value"
    return parse


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None


positive_int = int_in(1, MAX_INT)
nonnegative_int = int_in(0, MAX_INT)
step_cap = int_in(1, MAX_STEPS)
sweep_seed = int_in(0, MAX_SWEEP_SEED)
agent_count = int_in(1, MAX_AGENTS)


def stall_probability(text: str) -> float:
    """``--stall P``: a probability ``0 <= P < 1`` that a chosen move is not executed (SPEC section 10)."""
    from bamax.core.conditions import check_stall

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number 0 <= P < 1, got {text[:40]!r}") from None
    try:
        return check_stall(value)
    except BamaxError:
        raise argparse.ArgumentTypeError(f"must be a probability 0 <= P < 1, got {text[:40]!r}") from None


def comm_range_value(text: str) -> int | str:
    """``--comm-range R``: an integer hex distance ``>= 0`` or ``inf`` (SPEC section 10)."""
    from bamax.core.conditions import check_comm_range

    try:
        return check_comm_range(text)
    except BamaxError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0 or inf, got {text[:40]!r}") from None


COMM_RANGE_HELP = (
    "agents share maps only within hex distance R, relayed through agents in range; 0: never; "
    "default inf (the paper's shared map; SPEC section 10, docs/conditions.md)"
)
STALL_HELP = "each chosen move is, with probability P, not executed that step (default 0; SPEC section 10)"


def fail_spec(text: str) -> str:
    """``--fail AGENT@STEP``: both parts checked to be in range here (parsed by the command)."""
    agent, sep, step = text.strip().partition("@")
    if not sep or not agent.isdigit() or not step.isdigit():
        return text  # the command's own message names the format
    if len(agent) > 6 or int(agent) >= MAX_AGENTS or len(step) > 7 or int(step) > MAX_STEPS:
        raise argparse.ArgumentTypeError(f"AGENT must be below {MAX_AGENTS} and STEP at most {MAX_STEPS}, got {text!r}")
    return text


def check_nonempty(args: argparse.Namespace) -> None:
    """Refuse an empty file name or list (:data:`NONEMPTY_FLAGS`) instead of a silent default."""
    for name in NONEMPTY_FLAGS:
        value = getattr(args, name, None)
        values = value if isinstance(value, list) else [value]
        if any(isinstance(v, str) and not v.strip() for v in values):
            flag = "the episode file name" if name == "episode" else "--" + name
            raise BamaxError(f"{flag} is empty; give a non-empty value")


def add_shape_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """``--size D`` (square G_D) or ``--rows R --cols C``."""
    parser.add_argument("--size", type=positive_int, help="square grid G_D (D x D cells)")
    parser.add_argument("--rows", type=positive_int, help="rows of a rectangular grid")
    parser.add_argument("--cols", type=positive_int, help="columns of a rectangular grid")


def add_maze_kind_arguments(parser: argparse.ArgumentParser, several: bool = False) -> None:
    """``--family``, ``--shape`` and ``--mask FILE`` (SPEC section 9)."""
    from bamax.maze.names import FAMILY_NAMES as FAMILIES
    from bamax.maze.names import SHAPE_NAMES as SHAPES

    many = " (comma-separated list: a sweep)" if several else ""
    parser.add_argument("--family", help=f"maze family{many}: {', '.join(FAMILIES)} (default paper)")
    parser.add_argument("--shape", help=f"maze shape{many}: {', '.join(SHAPES)} (default rect)")
    parser.add_argument(
        "--mask",
        metavar="FILE",
        help="custom shape: a text file of '#'/'.' rows or a black-and-white PNG (white = cell)",
    )


# -- maze -------------------------------------------------------------------------------
def _add_maze(sub) -> None:
    p = sub.add_parser("maze", help="generate a maze file (bamax-maze/2)")
    add_shape_arguments(p)
    add_maze_kind_arguments(p)
    p.add_argument("--seed", type=nonnegative_int, default=0, help="maze seed (default 0)")
    p.add_argument("--out", required=True, help="output JSON file")
    p.add_argument("--png", help="also draw the maze to this PNG file")


def run_maze(args: argparse.Namespace) -> int:
    from bamax.core.files import check_outputs
    from bamax.maze.families import make_generator

    # Both outputs are checked before either is written (and neither may be the --mask).
    check_outputs({"--out": args.out, "--png": args.png}, [args.mask])
    family, shape, mask = maze_kind_from_args(args)
    rows, cols = mask.shape if mask is not None else shape_from_args(args)
    maze = make_generator(family, rows, cols, shape, mask)(args.seed)
    maze.save(args.out)
    if args.png:
        from bamax.viz.render import save_maze_png

        save_maze_png(maze, args.png)
    print(f"wrote {args.out} ({rows}x{cols}, {family} {shape}, {maze.cell_count} cells, seed {args.seed})")
    return 0


# -- episode ----------------------------------------------------------------------------
def _add_episode(sub) -> None:
    p = sub.add_parser("episode", help="run one episode; write its file and/or an animation")
    add_shape_arguments(p)
    add_maze_kind_arguments(p)
    # default None (meaning 0) so that --seed together with --maze can be refused
    p.add_argument("--seed", type=nonnegative_int, help="maze seed (default 0)")
    p.add_argument("--maze", help="run on this maze file instead of a generated one")
    p.add_argument("--method", required=True, help="explorer name (see `bamax benchmark --help`)")
    p.add_argument("--agents", type=agent_count, default=4, help="number of agents (default 4)")
    p.add_argument("--stall", type=stall_probability, default=0.0, metavar="P", help=STALL_HELP)
    p.add_argument("--comm-range", type=comm_range_value, default="inf", metavar="R", help=COMM_RANGE_HELP)
    p.add_argument("--run-seed", type=nonnegative_int, default=0, help="tie-break and stall seed (default 0)")
    p.add_argument("--max-steps", type=step_cap, help=f"step cap (default 4 * cells, at most {MAX_STEPS})")
    p.add_argument("--checkpoint", help="policy checkpoint for learned methods (default: shipped model)")
    p.add_argument(
        "--fail",
        action="append",
        default=[],
        type=fail_spec,
        metavar="AGENT@STEP",
        help="agent AGENT fails at step STEP and stays as an obstacle (repeatable)",
    )
    p.add_argument("--out", help="episode JSON file (bamax-episode/1)")
    p.add_argument("--gif", help="animation of the episode (GIF)")
    p.add_argument("--png", help="picture of the final state (PNG)")
    add_picture_arguments(p)


def add_picture_arguments(parser: argparse.ArgumentParser) -> None:
    """What PNG/GIF pictures show besides the maze and agents (:class:`bamax.viz.render.PictureOptions`)."""
    parser.add_argument(
        "--trail",
        default="0",
        metavar="N|all",
        help="draw each agent's last N steps (or its whole path) behind it (default 0: none)",
    )
    parser.add_argument(
        "--true-maze", action="store_true", help="draw every wall (default: only walls the team has seen by that step)"
    )
    parser.add_argument(
        "--no-legend",
        action="store_true",
        help="leave out the panel with the step and coverage counter and the agent legend",
    )


# -- view -------------------------------------------------------------------------------
def _add_view(sub) -> None:
    p = sub.add_parser("view", help="write an episode file as one self-contained HTML page (play it in a browser)")
    p.add_argument("episode", help="episode JSON file (bamax-episode/1, from `bamax episode --out`)")
    p.add_argument("--out", required=True, help="HTML file to write (no network needed to open it)")
    p.add_argument("--fps", type=positive_int, default=8, help="initial playback speed, steps per second (default 8)")


# -- benchmark --------------------------------------------------------------------------
def add_sweep_arguments(parser: argparse.ArgumentParser, out: str) -> None:
    """What every sweep of episodes takes: seeds, output folder, workers, checkpoint, resume."""
    parser.add_argument(
        "--seed", type=sweep_seed, help="derive maze seeds from S (default: the documented evaluation set)"
    )
    parser.add_argument("--out", default=out, help=f"output folder (default {out}/)")
    parser.add_argument("--workers", type=int_in(1, 1024), help="worker processes (default: CPU cores)")
    parser.add_argument("--checkpoint", help="policy checkpoint for learned methods (default: shipped model)")
    parser.add_argument("--resume", action="store_true", help="skip episodes already in the folder's results.jsonl")
    parser.add_argument(
        "--max-steps",
        type=step_cap,
        metavar="N",
        help=f"cap every episode at N steps (default 4 * rows * cols, SPEC section 3; at most {MAX_STEPS})",
    )


def _add_benchmark(sub) -> None:
    p = sub.add_parser("benchmark", help="run methods x sizes x mazes; write results, table and plots")
    p.add_argument("--methods", help="comma-separated method names (default: all available)")
    p.add_argument("--sizes", type=positive_int, nargs="+", help="square grid sizes (default 10 20 40 60)")
    p.add_argument("--mazes", type=int_in(1, 100_000), default=100, help="mazes per size (default 100)")
    p.add_argument(
        "--agents",
        type=agent_count,
        nargs="+",
        default=[4],
        help="agents per maze; several values sweep the team size (default 4)",
    )
    p.add_argument("--stall", type=stall_probability, default=0.0, metavar="P", help=STALL_HELP)
    p.add_argument("--comm-range", type=comm_range_value, default="inf", metavar="R", help=COMM_RANGE_HELP)
    add_maze_kind_arguments(p, several=True)
    add_sweep_arguments(p, "results")
    p.add_argument("--no-plots", action="store_true", help="skip the coverage plots")
    p.add_argument("--shard", metavar="I/N", help="run only the mazes whose index is I mod N (0 <= I < N)")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="rebuild summary, table and plots from --out's results.jsonl; run nothing",
    )
    p.add_argument(
        "--merge",
        nargs="+",
        metavar="PATH",
        help="merge these results.jsonl files (or folders) into --out, then report",
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run the work as Ray tasks: on a local Ray instance, or on the cluster at ADDRESS "
        "(auto, ray://HEAD:10001); needs pip install 'bamax[ray]'",
    )
    add_verbose_argument(p)


# -- generalise -------------------------------------------------------------------------
def _add_generalise(sub) -> None:
    p = sub.add_parser("generalise", help="every method across families x shapes x team sizes; one report")
    p.add_argument("--methods", help="comma-separated method names (default: every default benchmark method)")
    p.add_argument("--family", help="comma-separated families (default: all)")
    p.add_argument("--shape", help="comma-separated shapes (default: all built-in)")
    p.add_argument("--agents", type=agent_count, nargs="+", default=[1, 4, 16], help="team sizes (default 1 4 16)")
    p.add_argument("--stall", type=stall_probability, default=0.0, metavar="P", help=STALL_HELP)
    p.add_argument("--comm-range", type=comm_range_value, default="inf", metavar="R", help=COMM_RANGE_HELP)
    p.add_argument("--size", type=positive_int, default=20, help="square grid G_D (default 20)")
    p.add_argument("--mazes", type=int_in(1, 100_000), default=20, help="mazes per cell (default 20)")
    add_sweep_arguments(p, "generalisation")


# -- conditions -------------------------------------------------------------------------
def _add_conditions(sub) -> None:
    # The defaults live in bamax.experiments.conditions (not imported here: `bamax --help` stays light).
    p = sub.add_parser(
        "conditions", help="every method under every communication range x stall probability; one table and plot"
    )
    p.add_argument("--sizes", type=positive_int, nargs="+", help="square grid sizes (default 20 40)")
    p.add_argument(
        "--ranges",
        "--comm-range",
        dest="ranges",
        help="comma-separated communication ranges R, integers >= 0 or inf (default 0,1,2,4,8,inf)",
    )
    p.add_argument(
        "--stalls",
        "--stall",
        dest="stalls",
        help="comma-separated stall probabilities 0 <= P < 1 (default 0,0.1,0.3)",
    )
    p.add_argument("--mazes", type=int_in(1, 100_000), help="mazes per size (default 20: the study in 15 minutes)")
    p.add_argument(
        "--methods", help="comma-separated method names (default: every default benchmark method and pocket-assigned)"
    )
    p.add_argument("--agents", type=agent_count, default=4, help="agents per maze (default 4)")
    p.add_argument("--seed", type=sweep_seed, help="derive maze seeds from S (default: the documented evaluation set)")
    p.add_argument("--out", default="results/conditions", help="output folder (default results/conditions/)")
    p.add_argument("--workers", type=int_in(1, 1024), help="worker processes (default: CPU cores)")
    p.add_argument("--checkpoint", help="policy checkpoint for learned methods (default: shipped model)")
    p.add_argument("--resume", action="store_true", help="skip the conditions and episodes already in --out")
    p.add_argument("--no-plots", action="store_true", help="skip conditions.png")


# -- train ------------------------------------------------------------------------------
def _add_train(sub) -> None:
    p = sub.add_parser("train", help="train a learned policy: bamax (rollouts) or bamax-paper (the paper's DQN)")
    p.add_argument(
        "--recipe",
        choices=("bamax", "paper"),
        default="bamax",
        help="bamax: the move scorer, counterfactual rollouts (default); paper: the paper's DQN",
    )
    p.add_argument(
        "--size", type=positive_int, help="training grid G_D (default: the recipe's, 12 for bamax, 10 for paper)"
    )
    p.add_argument("--episodes", type=int_in(1, 100_000_000), help="training episodes (paper recipe)")
    p.add_argument("--seed", type=nonnegative_int, default=1, help="training seed (default 1)")
    p.add_argument("--out", required=True, help="run folder (checkpoints, config, TensorBoard logs)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run folder's last finished round (bamax) or checkpoint (paper)",
    )
    p.add_argument("--reward", help="reward function of the paper recipe: paper (default), pocket or team")
    p.add_argument("--agents", type=agent_count, help="agents per maze")
    p.add_argument("--family", help="maze families to train on, comma-separated (bamax recipe; default all)")
    p.add_argument("--shape", help="maze shapes to train on, comma-separated (bamax recipe; default all built-in)")
    p.add_argument(
        "--comm-range",
        metavar="R[,R...]",
        help="communication ranges to train under, comma-separated, inf = the shared map (bamax recipe; "
        "default inf; SPEC section 10, docs/conditions.md)",
    )
    p.add_argument(
        "--stall", type=stall_probability, metavar="P", help="stall probability of every move (bamax recipe; default 0)"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override any training hyperparameter (repeatable)",
    )


def _add_train_seeds(sub) -> None:
    p = sub.add_parser("train-seeds", help="one `bamax train` run per seed, locally or as Ray tasks")
    p.add_argument("--seeds", type=nonnegative_int, nargs="+", required=True, help="training seeds")
    p.add_argument("--recipe", choices=("bamax", "paper"), default="bamax", help="as bamax train --recipe")
    p.add_argument("--out", required=True, help="folder of the runs (OUT/seed-S each)")
    p.add_argument("--size", type=positive_int, help="training grid G_D (bamax train's default)")
    p.add_argument("--episodes", type=int_in(1, 100_000_000), help="training episodes")
    p.add_argument("--reward", help="reward function (see bamax train --help)")
    p.add_argument("--agents", type=agent_count, help="agents per maze")
    p.add_argument("--comm-range", metavar="R[,R...]", help="as bamax train --comm-range (bamax recipe)")
    p.add_argument("--stall", type=stall_probability, metavar="P", help="as bamax train --stall (bamax recipe)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override any training hyperparameter (repeatable)",
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run each seed as a Ray task: on a local Ray instance, or on the cluster at ADDRESS; "
        "needs pip install 'bamax[ray]' and an OUT every node can write",
    )
    add_verbose_argument(p)


def add_verbose_argument(parser: argparse.ArgumentParser) -> None:
    """``--verbose``: let Ray's own log lines through to the terminal (kept in a log file otherwise)."""
    parser.add_argument(
        "--verbose", action="store_true", help="with --ray: show Ray's own log lines (default: kept in a log file)"
    )


_COMMANDS = {
    "maze": (_add_maze, "bamax.cli:run_maze"),
    "episode": (_add_episode, "bamax.experiments.episode:main"),
    "benchmark": (_add_benchmark, "bamax.experiments.benchmark:main"),
    "generalise": (_add_generalise, "bamax.experiments.generalise:main"),
    "conditions": (_add_conditions, "bamax.experiments.conditions:main"),
    "train": (_add_train, "bamax.learner.recipes:main"),
    "view": (_add_view, "bamax.viz.viewer:main"),
    "train-seeds": (_add_train_seeds, "bamax.experiments.train_seeds:main"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bamax", description="Backtrack Assisted Multi-Agent Exploration in hexagonal mazes")
    from bamax import __version__

    parser.add_argument("--version", action="version", version=f"bamax {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for add, _ in _COMMANDS.values():
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    own_process = argv is None  # the console script or python -m bamax.cli (bamax/core/startup.py)
    if own_process:
        startup.hold_collector()
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            raise BamaxError("give a command: " + ", ".join(_COMMANDS))
        check_nonempty(args)
        module, function = _COMMANDS[args.command][1].split(":")
        command = getattr(import_module(module), function)
        if own_process:
            startup.load_compiler_context()
            startup.release_collector()
        return int(command(args) or 0)
    except BamaxError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    finally:
        if own_process:
            startup.skip_final_collections()


if __name__ == "__main__":
    sys.exit(main())

"""The one way to read a file someone else made (SPEC section 7: every file read is untrusted).

Maze, episode, results, mask and checkpoint files are shared between people, so a reader
must survive any bytes. Every reader of the package goes through this module, which
checks, in this order and before any parser sees the data:

1. **the path**: it exists and is a regular file (a folder is "is a folder", not "no such
   file"); its size is at most the reader's limit (a 10 GB file is refused, not read);
2. **the text**: UTF-8, a leading byte-order mark dropped (editors on Windows add one);
3. **the JSON**: bracket nesting at most :data:`MAX_JSON_DEPTH` deep and number literals
   of at most :data:`MAX_INT_DIGITS` digits, both found by one scan *before*
   :func:`json.loads` (which would recurse and raise ``RecursionError`` on 100 000 ``[``;
   a 5 000-digit integer would make ``int()`` raise, and no field needs 64 bits), no
   ``NaN``/``Infinity``/overflowing floats (not JSON, and never a valid value here);
4. **the fields**: :func:`field_int`, :func:`field_str`, ... check a parsed value's type
   and range before the caller uses it, so a wrong type is a message, not a
   ``TypeError`` deep inside numpy.

Every failure is an :class:`UntrustedFileError` (a :class:`~bamax.core.errors.BamaxError`):
one ``error:`` line that names the file and what is wrong with it.
"""

from __future__ import annotations

import json
import math
import re
import stat
from pathlib import Path

from bamax.core.errors import BamaxError

#: Deepest bracket nesting any bamax file needs is 4 (an episode's positions); 64 leaves room.
MAX_JSON_DEPTH = 64
#: An integer literal longer than this cannot be a 64-bit value (2**63 has 19 digits).
MAX_INT_DIGITS = 20
#: Largest integer any field may hold (seeds, counts): the int64 range numpy works in.
MAX_INT = 2**63 - 1
#: Largest step cap (``--max-steps``, ``max_steps=``): 6x the default cap of the largest grid
#: (4 x 200 x 200), small enough that the per-step buffers of a 100-maze unit fit in memory.
MAX_STEPS = 1_000_000
#: Size limits per kind of file (bytes); generous for real files, small next to memory.
MAX_MAZE_BYTES = 8 * 2**20  # a 200x200 maze file is ~0.4 MB
MAX_EPISODE_BYTES = 256 * 2**20  # 160 000 steps x 16 agents at G200 fits
MAX_RESULTS_BYTES = 2 * 2**30  # a full sweep's results.jsonl is tens of MB
MAX_MASK_BYTES = 16 * 2**20  # a 200x200 text mask is 40 kB; PNGs compress
MAX_CHECKPOINT_BYTES = 512 * 2**20  # the shipped checkpoints are 6 kB and 1.3 MB
MAX_CONFIG_BYTES = 2**20  # config.json, a checkpoint's sidecar, latest.json

_BOM = "\ufeff"
#: A JSON string literal (escapes included): brackets inside strings do not nest.
_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


class UntrustedFileError(BamaxError):
    """A file that was read is missing, too large, not text, not JSON or holds a bad field."""


# -- paths and bytes ----------------------------------------------------------------------
def check_readable(path: str | Path, what: str) -> Path:
    """``path`` as a :class:`Path` if it names an existing regular file, else a clear error."""
    path = Path(path)
    if str(path) == "":
        raise UntrustedFileError(f"{what}: the file name is empty")
    try:
        info = path.stat()
    except FileNotFoundError:
        raise UntrustedFileError(f"cannot read {what} {path}: no such file") from None
    except OSError as exc:
        raise UntrustedFileError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise UntrustedFileError(f"cannot read {what} {path}: it is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise UntrustedFileError(f"cannot read {what} {path}: not a regular file")
    return path


def read_bytes(path: str | Path, what: str, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (checked before and while reading)."""
    path = check_readable(path, what)
    try:
        size = path.stat().st_size
        if size > limit:
            raise UntrustedFileError(f"{what} {path} is {size} bytes; at most {limit} are allowed")
        with path.open("rb") as handle:
            data = handle.read(limit + 1)  # the file may have grown since stat()
    except OSError as exc:
        raise UntrustedFileError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise UntrustedFileError(f"{what} {path} is more than {limit} bytes")
    return data


def decode_text(data: bytes, what: str) -> str:
    """UTF-8 text with a leading byte-order mark removed."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise UntrustedFileError(f"{what} is not text (not UTF-8)") from None
    return text.removeprefix(_BOM)


def read_text(path: str | Path, what: str, limit: int) -> str:
    """The UTF-8 text of a file (BOM dropped), size-limited as :func:`read_bytes`."""
    return decode_text(read_bytes(path, what, limit), f"{what} {path}")


# -- JSON ---------------------------------------------------------------------------------
def json_depth(data: bytes) -> int:
    """Deepest ``[``/``{`` nesting of JSON bytes, not counting brackets inside strings."""
    return _scan(data)[0]


def _scan(data: bytes) -> tuple[int, int]:
    """``(deepest nesting, longest run of digits)`` outside string literals.

    Linear and recursion-free, so it is safe on any input: string literals are removed by
    one regular expression, the running count of the remaining brackets is a cumsum, and
    the longest digit run is found without converting a number (a run of more than
    :data:`MAX_INT_DIGITS` digits is refused before ``int()`` would raise on it).
    """
    import numpy as np

    outside = _STRING.sub(b"", data)
    long_run = _LONG_DIGITS.search(outside)
    digits = max((len(run) for run in _DIGITS.findall(outside)), default=0) if long_run else 0
    brackets = outside.translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0, digits
    codes = np.frombuffer(brackets, dtype=np.uint8)
    steps = np.where((codes == 0x5B) | (codes == 0x7B), 1, -1).astype(np.int64)
    return int(np.cumsum(steps).max()), digits


#: Every byte but the four brackets (deleted before counting).
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")
#: A run of digits longer than any 64-bit integer (then every run is measured).
_LONG_DIGITS = re.compile(rb"[0-9]{%d,}" % (MAX_INT_DIGITS + 1))
_DIGITS = re.compile(rb"[0-9]+")


def _parse_float(text: str) -> float:
    if len(text) > 100:
        raise _Refused(f"a number written with {len(text)} characters")
    value = float(text)
    if not math.isfinite(value):
        raise _Refused(f"a number too large for a float ({text[:30]})")
    return value


def _parse_constant(text: str) -> float:
    raise _Refused(f"{text} (not JSON)")


class _Refused(Exception):
    """Raised inside the JSON hooks; turned into one UntrustedFileError by :func:`parse_json`."""


def parse_json(
    data: bytes | str,
    what: str,
    max_depth: int = MAX_JSON_DEPTH,
    max_digits: int = MAX_INT_DIGITS,
    finite: bool = True,
) -> object:
    """Parse untrusted JSON after the depth and digit scan, with float literals checked.

    ``max_digits`` and ``finite=False`` are only for a format that needs them: a training
    state holds a 128-bit RNG state (39 digits) and ``Infinity`` (no best score yet)."""
    raw = data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data
    depth, digits = _scan(raw)
    if depth > max_depth:
        raise UntrustedFileError(f"{what} nests brackets {depth} deep; at most {max_depth} are allowed")
    if digits > max_digits:
        raise UntrustedFileError(f"{what} holds a number of {digits} digits (at most {max_digits} are allowed)")
    text = decode_text(raw, what) if isinstance(data, bytes) else data.removeprefix(_BOM)
    try:
        if not finite:
            return json.loads(text)
        return json.loads(text, parse_float=_parse_float, parse_constant=_parse_constant)
    except json.JSONDecodeError as exc:
        raise UntrustedFileError(f"{what} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except _Refused as exc:
        raise UntrustedFileError(f"{what} holds {exc}") from None
    except RecursionError:  # cannot happen after the depth scan; kept as a last guard
        raise UntrustedFileError(f"{what} nests too deep") from None


def read_json(path: str | Path, what: str, limit: int, max_digits: int = MAX_INT_DIGITS, finite: bool = True) -> object:
    """A file's JSON value, through every check above (the value's fields are the caller's)."""
    data = read_bytes(path, what, limit)
    return parse_json(data, f"{what} {path}", max_digits=max_digits, finite=finite)


# -- fields -------------------------------------------------------------------------------
def _shown(value: object) -> str:
    """A value for an error message: short, whatever it is."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def is_int(value: object) -> bool:
    """A JSON integer (``true`` is not 1), or a numpy integer."""
    import numpy as np

    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))


def field_int(value: object, what: str, low: int = 0, high: int = MAX_INT) -> int:
    """An integer in ``low..high``, else an :class:`UntrustedFileError` naming ``what``."""
    if not is_int(value):
        raise UntrustedFileError(f"{what} must be an integer, got {_shown(value)}")
    number = int(value)  # type: ignore[call-overload]  # is_int checked the type
    if not low <= number <= high:
        raise UntrustedFileError(f"{what} must be between {low} and {high}, got {number}")
    return number


def field_number(value: object, what: str, low: float = -math.inf, high: float = math.inf) -> float:
    """A finite number (int or float, not bool) in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UntrustedFileError(f"{what} must be a finite number, got {_shown(value)}")
    if not low <= value <= high:
        raise UntrustedFileError(f"{what} must be between {low} and {high}, got {value}")
    return float(value)


def field_str(value: object, what: str, max_len: int = 200) -> str:
    """A non-empty string of at most ``max_len`` characters."""
    if not isinstance(value, str) or not value:
        raise UntrustedFileError(f"{what} must be a non-empty string, got {_shown(value)}")
    if len(value) > max_len:
        raise UntrustedFileError(f"{what} is {len(value)} characters long; at most {max_len} are allowed")
    return value


def field_bool(value: object, what: str) -> bool:
    if not isinstance(value, bool):
        raise UntrustedFileError(f"{what} must be true or false, got {_shown(value)}")
    return value


def field_list(value: object, what: str, max_len: int | None = None) -> list:
    if not isinstance(value, list):
        raise UntrustedFileError(f"{what} must be a list, got {type(value).__name__}")
    if max_len is not None and len(value) > max_len:
        raise UntrustedFileError(f"{what} has {len(value)} entries; at most {max_len} are allowed")
    return value


def field_dict(value: object, what: str) -> dict:
    if not isinstance(value, dict):
        raise UntrustedFileError(f"{what} must be a JSON object, got {type(value).__name__}")
    return value

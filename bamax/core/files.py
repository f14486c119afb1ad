"""One way to write outputs: check every output of a command first, then write each atomically.

A command names all its outputs (and its inputs) to :func:`check_outputs` before it
writes anything, so a bad second output (``--png missing_dir/m.png``) fails the
command before the first (``--out kept.json``) is touched. Each output must be:

* absent or a regular file (never a folder, FIFO, device node or socket: the old
  write-then-rename would have replaced ``/dev/null`` or a pipe with a regular file);
* in a folder that exists and can be written;
* not the same file as any input (``bamax view e.json --out e.json``) nor as another
  output (``--out x.json --png x.json``): compared by resolved path and, for files that
  exist, by ``os.stat`` device and inode (hard links too).

Symlinks are written *through*, on purpose: an output that is a symlink to a regular
file replaces that file (the link stays a link, pointing at the new contents), which is
what ``ln -s /data/run/results.jsonl`` means. A dangling link, or a link to anything
but a regular file, is refused. The checks follow the link, so a link to an input is
"the same file as an input".

Every write goes to a temporary file in the destination's folder, is flushed and
fsynced, and is moved into place with ``os.replace`` (atomic on POSIX): readers see the
old file or the new one, never a mixture, and a failed or killed run leaves the old
file as it was. :func:`atomic_write_bytes` repeats the per-file checks right before it
writes (the file system may have changed since), so writers that no command plans for
(training checkpoints, plots) get them too.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path

from bamax.core.errors import BamaxError

PathLike = str | Path


def _kind(mode: int) -> str:
    """A file type in words, for the error message."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def write_target(path: PathLike) -> Path:
    """The file a write to ``path`` replaces: ``path`` itself, or the regular file its symlink
    points at. Raises :class:`BamaxError` for anything that must not be replaced."""
    if str(path) == "":  # before Path(), which reads "" as "."
        raise BamaxError("an output file name is empty")
    path = Path(path)
    try:
        link = path.lstat()
    except FileNotFoundError:
        return _check_folder(path)
    except OSError as exc:
        raise BamaxError(f"cannot write {path}: {exc.strerror or exc}") from None
    target = path
    if stat.S_ISLNK(link.st_mode):
        target = Path(os.path.realpath(path))
        try:
            info = target.stat()
        except OSError:
            raise BamaxError(f"cannot write {path}: it is a symlink to nothing ({target})") from None
        if not stat.S_ISREG(info.st_mode):
            raise BamaxError(f"cannot write {path}: it is a symlink to {_kind(info.st_mode)} ({target})")
    else:
        info = link
    if not stat.S_ISREG(info.st_mode):
        raise BamaxError(f"cannot write {path}: it is {_kind(info.st_mode)}, not a regular file")
    if not os.access(target, os.W_OK):
        raise BamaxError(f"cannot write {path}: the file is read-only")
    return _check_folder(target)


def _check_folder(path: Path) -> Path:
    """``path`` back, after checking its folder exists and can take a new file."""
    folder = path.parent
    if not folder.is_dir():
        what = "does not exist" if not folder.exists() else "is not a folder"
        raise BamaxError(f"cannot write {path}: folder {folder} {what}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise BamaxError(f"cannot write {path}: folder {folder} is not writable")
    return path


def _identity(path: Path) -> tuple[str, tuple[int, int] | None]:
    """Resolved path and, for an existing file, its (device, inode)."""
    try:
        info = path.stat()
        inode: tuple[int, int] | None = (info.st_dev, info.st_ino)
    except OSError:
        inode = None
    return os.path.realpath(path), inode


def _same(a: tuple[str, tuple[int, int] | None], b: tuple[str, tuple[int, int] | None]) -> bool:
    return a[0] == b[0] or (a[1] is not None and a[1] == b[1])


def check_outputs(
    outputs: Mapping[str, PathLike | None] | Iterable[PathLike | None], inputs: Iterable[PathLike | None] = ()
) -> list[Path]:
    """Check every output of a command before any is written; returns them (``None`` left out).

    ``outputs`` is a list of paths, or a mapping from the flag that named each (``--png``)
    to its path, for the messages; ``inputs`` are the files the command reads.
    """
    pairs = list(outputs.items()) if isinstance(outputs, Mapping) else [("", p) for p in outputs]
    read = [(Path(p), _identity(Path(p))) for p in inputs if p is not None and str(p) != ""]
    seen: list[tuple[str, tuple[str, tuple[int, int] | None]]] = []
    given = []
    for flag, path in pairs:
        if path is None:
            continue
        name = f"{flag} {path}".strip()
        write_target(path)
        me = _identity(Path(path))
        for source, identity in read:
            if _same(me, identity):
                raise BamaxError(f"output {name} is the same file as the input {source}; write it elsewhere")
        for other, identity in seen:
            if _same(me, identity):
                raise BamaxError(f"output {name} is the same file as the output {other}; give two names")
        seen.append((name, me))
        given.append(Path(path))
    return given


def check_output_folder(folder: PathLike, names: Iterable[str] = (), inputs: Iterable[PathLike | None] = ()) -> Path:
    """An output folder (created later by :func:`ensure_dir`) and the files ``names`` a command
    writes in it: the folder must be a folder or absent, the files pass :func:`check_outputs`."""
    if str(folder) == "":  # before Path(), which reads "" as "."
        raise BamaxError("an output folder name is empty")
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise BamaxError(f"cannot write to {folder}: it is not a folder")
    if folder.is_dir():
        check_outputs([folder / name for name in names], inputs)
    return folder


def atomic_write_bytes(path: PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` (or through its symlink) atomically; see the module docstring."""
    target = write_target(path)
    folder = target.parent
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise BamaxError(f"cannot write {path}: {exc.strerror}") from None
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; outputs are ordinary files
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise BamaxError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def ensure_dir(path: PathLike) -> Path:
    """Create an output folder (and parents); a clear error if that is impossible."""
    if str(path) == "":  # before Path(), which reads "" as "."
        raise BamaxError("an output folder name is empty")
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise BamaxError(f"cannot write to {path}: it is not a folder") from None
    except OSError as exc:
        raise BamaxError(f"cannot create output folder {path}: {exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise BamaxError(f"cannot write to output folder {path}")
    return path

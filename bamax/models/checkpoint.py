"""Policy checkpoints: safetensors weights + a JSON config, loaded without running code.

A policy is two files side by side:

* ``NAME.safetensors`` -- the Q-network's tensors (float32: the paper's ``bamax-q`` network
  or ``bamax``'s ``bamax-move-q`` move scorer) in the safetensors format,
  whose header metadata also holds ``{"format": "bamax-policy/1", "architecture": {...}}``
  so the weights file alone is enough to rebuild the network;
* ``NAME.json`` -- the same format tag and architecture plus the training config and
  results (human-readable; not needed to load).

Loading parses the safetensors header (plain JSON) and the raw tensor bytes; nothing is
ever unpickled or executed, so a crafted pickle is just an unreadable file. Any file
that is missing, truncated, random bytes, of another format or of another architecture
raises :class:`~bamax.core.errors.CheckpointError` saying which. Both files are written
atomically (temp file + ``os.replace``, :mod:`bamax.core.files`).
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bamax.core.errors import CheckpointError
from bamax.core.files import atomic_write_bytes, atomic_write_text
from bamax.core.untrusted import (
    MAX_CHECKPOINT_BYTES,
    MAX_CONFIG_BYTES,
    UntrustedFileError,
    parse_json,
    read_bytes,
    read_json,
)

if TYPE_CHECKING:  # torch is imported where a torch network is built or saved, never for inference
    import torch

    from bamax.models.move_weights import MoveWeights

POLICY_FORMAT = "bamax-policy/1"
MAX_HEADER_BYTES = 10_000_000
#: A safetensors header is an object of objects of lists (depth 3); the architecture, 2.
HEADER_DEPTH = 8


def config_path(weights: str | Path) -> Path:
    return Path(weights).with_suffix(".json")


def tensors_to_bytes(tensors: dict, metadata: dict[str, str]) -> bytes:
    """The safetensors bytes of ``tensors`` (torch tensors, or numpy arrays: no torch needed)."""
    if all(isinstance(v, np.ndarray) for v in tensors.values()):
        from safetensors.numpy import save as save_numpy

        return save_numpy({k: np.ascontiguousarray(v) for k, v in tensors.items()}, metadata=metadata)
    from safetensors.torch import save

    return save({k: v.detach().contiguous().cpu() for k, v in tensors.items()}, metadata=metadata)


def save_policy(path: str | Path, net, config: dict | None = None) -> Path:
    """Write ``path`` (.safetensors) and its ``.json`` beside it; returns the weights path."""
    from bamax.models.paper_network import architecture

    path = Path(path)
    arch = net.architecture() if hasattr(net, "architecture") else architecture(net)
    meta = {"format": POLICY_FORMAT, "architecture": json.dumps(arch, sort_keys=True)}
    tensors = net.tensors() if hasattr(net, "tensors") else net.state_dict()  # numpy weights, or a torch module
    atomic_write_bytes(path, tensors_to_bytes(tensors, meta))
    sidecar = {"format": POLICY_FORMAT, "architecture": arch, "config": config or {}}
    atomic_write_text(config_path(path), json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    return path


def read_safetensors(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """Tensors and header metadata of a safetensors file; any defect is a CheckpointError."""
    from safetensors.torch import load

    return _read_tensors(Path(path), load)


def _read_tensors(path: Path, load):
    """``(load(bytes), metadata)`` of a checkpoint file; any defect is a CheckpointError."""
    data = _checkpoint_bytes(path)
    metadata = _header_metadata(path, data)
    try:
        tensors = load(data)
    except Exception as exc:  # safetensors raises its own error types for bad bytes
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated ({exc})") from None
    return tensors, metadata


def _checkpoint_bytes(path: Path) -> bytes:
    """The file's bytes through the untrusted-file reader (size limit, regular file only)."""
    if not path.exists() and not path.is_symlink():
        raise CheckpointError(f"checkpoint {path} does not exist")
    try:
        return read_bytes(path, "checkpoint", MAX_CHECKPOINT_BYTES)
    except UntrustedFileError as exc:
        raise CheckpointError(str(exc)) from None


def _architecture_dict(arch_text: object) -> dict:
    """The metadata's architecture (a JSON object in a string), parsed with the untrusted reader's limits."""
    if not isinstance(arch_text, str):
        raise ValueError("not a string")
    arch = parse_json(arch_text, "architecture", max_depth=HEADER_DEPTH)
    if not isinstance(arch, dict):
        raise ValueError("not an object")
    return arch


def _check_format(path: Path, metadata: dict[str, str]) -> None:
    if metadata.get("format") != POLICY_FORMAT:
        raise CheckpointError(
            f"checkpoint {path} is not a BAMAX policy (format {metadata.get('format')!r}, expected {POLICY_FORMAT!r})"
        )


def _header_metadata(path: Path, data: bytes) -> dict[str, str]:
    if len(data) < 8:
        raise CheckpointError(f"checkpoint {path} is truncated or not a safetensors file ({len(data)} bytes)")
    (length,) = struct.unpack("<Q", data[:8])
    if length > min(MAX_HEADER_BYTES, len(data) - 8):
        raise CheckpointError(f"checkpoint {path} is not a safetensors file (bad header length) or is truncated")
    try:
        header = parse_json(data[8 : 8 + length], "header", max_depth=HEADER_DEPTH)
    except UntrustedFileError:
        raise CheckpointError(f"checkpoint {path} is not a safetensors file (unreadable header)") from None
    if not isinstance(header, dict):
        raise CheckpointError(f"checkpoint {path} is not a safetensors file (header is not an object)")
    metadata = header.get("__metadata__") or {}
    if not isinstance(metadata, dict) or not all(isinstance(v, str) for v in metadata.values()):
        raise CheckpointError(f"checkpoint {path} has malformed metadata (not an object of strings)")
    return metadata


def load_policy(path: str | Path) -> tuple[torch.nn.Module, dict]:
    """The network stored at ``path`` (eval mode) and its sidecar config (``{}`` if absent)."""
    path = Path(path)
    tensors, metadata = read_safetensors(path)
    _check_format(path, metadata)
    net = _build(path, metadata.get("architecture", ""))
    _check_tensors(path, net, tensors)
    net.load_state_dict(tensors)
    net.eval()
    return net, _sidecar(path)


def _build(path: Path, arch_text: str) -> torch.nn.Module:
    """The paper's network (``bamax-q``) or ``bamax``'s move scorer (``bamax-move-q``)."""
    from bamax.models import move_scorer
    from bamax.models.paper_network import BamaxQNetwork

    try:
        arch = _architecture_dict(arch_text)
        if arch.get("name") == move_scorer.ARCHITECTURE:
            return move_scorer.build(arch)
        return BamaxQNetwork(*_paper_architecture(arch))
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        shown = str(exc)[:100]
        raise CheckpointError(f"checkpoint {path} has an unknown or malformed architecture ({shown})") from None


def _paper_architecture(arch: dict) -> tuple[int, int]:
    """``(image_size, local_size)`` of a ``bamax-q`` architecture, checked."""
    if arch.get("name") != "bamax-q":
        raise ValueError(f"architecture {arch.get('name')!r}")
    size = arch["image_size"]
    if not isinstance(size, int) or not 16 <= size <= 256:
        raise ValueError(f"image_size {size!r}")
    local = arch.get("local_size", 18)
    if local not in (18, 24):
        raise ValueError(f"local_size {local!r}")
    return size, local


def _check_tensors(path: Path, net: torch.nn.Module, tensors: dict[str, torch.Tensor]) -> None:
    import torch

    expected = {k: tuple(v.shape) for k, v in net.state_dict().items()}
    _check_arrays(path, expected, tensors, torch.float32, lambda t: bool(torch.isfinite(t).all()))


def _check_arrays(path: Path, expected: dict[str, tuple], arrays: dict, float32, finite) -> None:
    """The tensors of a checkpoint (torch or numpy: ``float32`` is that library's dtype,
    ``finite(x)`` whether all of ``x`` is) are exactly ``expected`` (name -> shape), float32, finite."""
    missing = sorted(set(expected) - set(arrays))
    extra = sorted(set(arrays) - set(expected))
    if missing or extra:
        raise CheckpointError(
            f"checkpoint {path} is of the wrong architecture (missing {missing[:3]}, unexpected {extra[:3]})"
        )
    for name, shape in expected.items():
        array = arrays[name]
        if tuple(array.shape) != shape or array.dtype != float32:
            raise CheckpointError(
                f"checkpoint {path} is of the wrong architecture: {name} is {tuple(array.shape)} "
                f"{array.dtype}, expected {tuple(shape)} float32"
            )
        if not finite(array):
            raise CheckpointError(f"checkpoint {path} holds non-finite weights in {name}")


def paper_shapes(image_size: int, local_size: int) -> dict[str, tuple]:
    """The tensor shapes of :class:`~bamax.models.paper_network.BamaxQNetwork` (``state_dict``
    names), without torch (``tests/test_checkpoint.py`` holds them to the network's own)."""
    flat = 4 * 32 * (image_size // 2) ** 2 + 64 * (image_size // 4 // 4) ** 2
    layers: dict[str, tuple[int, ...]] = {"maps": (128, 1, 1, 1), "walls1": (32, 6, 5, 5), "walls2": (64, 32, 5, 5)}
    layers |= {"local1": (62, local_size), "local2": (32, 62), "aggregate": (32, flat + 32), "action": (6, 32)}
    shapes: dict[str, tuple[int, ...]] = {}
    for layer, weight in layers.items():
        shapes[f"{layer}.weight"], shapes[f"{layer}.bias"] = weight, weight[:1]
    return shapes


def check_paper_policy(path: str | Path) -> dict:
    """What :func:`load_policy` checks of a ``bamax-q`` file, without torch (the benchmark's
    process checks its methods before its workers start, and stays free of torch so that
    they fork): its sidecar config, or a :class:`~bamax.core.errors.CheckpointError`."""
    path = Path(path)
    arrays, metadata = read_numpy(path)
    _check_format(path, metadata)
    try:
        size, local = _paper_architecture(_architecture_dict(metadata.get("architecture", "")))
    except (ValueError, TypeError, KeyError, AttributeError, UntrustedFileError) as exc:
        shown = str(exc)[:100]
        raise CheckpointError(f"checkpoint {path} has an unknown or malformed architecture ({shown})") from None
    _check_arrays(path, paper_shapes(size, local), arrays, np.float32, lambda a: bool(np.isfinite(a).all()))
    return _sidecar(path)


def read_numpy(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """:func:`read_safetensors` as numpy arrays (``safetensors.numpy``): no torch import."""
    from safetensors.numpy import load

    return _read_tensors(Path(path), load)


def load_move_weights(path: str | Path) -> tuple[MoveWeights, dict]:
    """``bamax``'s move scorer at ``path`` as numpy arrays (inference without torch) and its
    sidecar config: names, shapes, dtypes and finite values checked against the architecture
    in the file's metadata; any defect is a :class:`~bamax.core.errors.CheckpointError`."""
    from bamax.models.move_weights import check_architecture, check_weights

    path = Path(path)
    arrays, metadata = read_numpy(path)
    _check_format(path, metadata)
    try:
        features, hidden = check_architecture(_architecture_dict(metadata.get("architecture", "")))
        weights = check_weights(arrays, features, hidden)
    except (ValueError, TypeError, UntrustedFileError) as exc:
        raise CheckpointError(f"checkpoint {path} is not a usable bamax-move-q network ({exc})") from None
    return weights, _sidecar(path)


def architecture_name(path: str | Path) -> str:
    """The ``name`` of the architecture a policy file declares (header only; no torch)."""
    path = Path(path)
    metadata = _header_metadata(path, _checkpoint_bytes(path))
    _check_format(path, metadata)
    try:
        name = _architecture_dict(metadata.get("architecture", "")).get("name")
    except (ValueError, UntrustedFileError):
        name = None
    if name not in ("bamax-q", "bamax-move-q"):
        raise CheckpointError(f"checkpoint {path} has an unknown or malformed architecture ({name!r})")
    return str(name)


def _sidecar(path: Path) -> dict:
    sidecar = config_path(path)
    if not sidecar.exists():
        return {}
    try:
        config = read_json(sidecar, "policy config", MAX_CONFIG_BYTES)
    except UntrustedFileError as exc:
        raise CheckpointError(f"policy config {sidecar} is unreadable ({exc})") from None
    if not isinstance(config, dict):
        raise CheckpointError(f"policy config {sidecar} must hold a JSON object")
    return config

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

from bamax.core.errors import CheckpointError
from bamax.core.files import atomic_write_bytes, atomic_write_text

if TYPE_CHECKING:  # torch is imported where a torch network is built or saved, never for inference
    import numpy as np
    import torch

    from bamax.models.move_weights import MoveWeights

POLICY_FORMAT = "bamax-policy/1"
MAX_HEADER_BYTES = 10_000_000


def config_path(weights: str | Path) -> Path:
    return Path(weights).with_suffix(".json")


def tensors_to_bytes(tensors: dict[str, torch.Tensor], metadata: dict[str, str]) -> bytes:
    from safetensors.torch import save

    return save({k: v.detach().contiguous().cpu() for k, v in tensors.items()}, metadata=metadata)


def save_policy(path: str | Path, net, config: dict | None = None) -> Path:
    """Write ``path`` (.safetensors) and its ``.json`` beside it; returns the weights path."""
    from bamax.models.paper_network import architecture

    path = Path(path)
    arch = net.architecture() if hasattr(net, "architecture") else architecture(net)
    meta = {"format": POLICY_FORMAT, "architecture": json.dumps(arch, sort_keys=True)}
    atomic_write_bytes(path, tensors_to_bytes(net.state_dict(), meta))
    sidecar = {"format": POLICY_FORMAT, "architecture": arch, "config": config or {}}
    atomic_write_text(config_path(path), json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    return path


def read_safetensors(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """Tensors and header metadata of a safetensors file; any defect is a CheckpointError."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} does not exist") from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror}") from None
    metadata = _header_metadata(path, data)
    from safetensors.torch import load

    try:
        tensors = load(data)
    except Exception as exc:  # safetensors raises its own error types for bad bytes
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated ({exc})") from None
    return tensors, metadata


def _header_metadata(path: Path, data: bytes) -> dict[str, str]:
    if len(data) < 8:
        raise CheckpointError(f"checkpoint {path} is truncated or not a safetensors file ({len(data)} bytes)")
    (length,) = struct.unpack("<Q", data[:8])
    if length > min(MAX_HEADER_BYTES, len(data) - 8):
        raise CheckpointError(f"checkpoint {path} is not a safetensors file (bad header length) or is truncated")
    try:
        header = json.loads(data[8 : 8 + length].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise CheckpointError(f"checkpoint {path} is not a safetensors file (unreadable header)") from None
    if not isinstance(header, dict):
        raise CheckpointError(f"checkpoint {path} is not a safetensors file (header is not an object)")
    metadata = header.get("__metadata__") or {}
    if not isinstance(metadata, dict):
        raise CheckpointError(f"checkpoint {path} has malformed metadata")
    return metadata


def load_policy(path: str | Path) -> tuple[torch.nn.Module, dict]:
    """The network stored at ``path`` (eval mode) and its sidecar config (``{}`` if absent)."""
    path = Path(path)
    tensors, metadata = read_safetensors(path)
    if metadata.get("format") != POLICY_FORMAT:
        raise CheckpointError(
            f"checkpoint {path} is not a BAMAX policy (format {metadata.get('format')!r}, expected {POLICY_FORMAT!r})"
        )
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
        arch = json.loads(arch_text)
        if arch.get("name") == move_scorer.ARCHITECTURE:
            return move_scorer.build(arch)
        if arch.get("name") != "bamax-q":
            raise ValueError(f"architecture {arch.get('name')!r}")
        size = arch["image_size"]
        if not isinstance(size, int) or not 16 <= size <= 256:
            raise ValueError(f"image_size {size!r}")
        local = arch.get("local_size", 18)
        if local not in (18, 24):
            raise ValueError(f"local_size {local!r}")
        return BamaxQNetwork(image_size=size, local_size=local)
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise CheckpointError(f"checkpoint {path} has an unknown or malformed architecture ({exc})") from None


def _check_tensors(path: Path, net: torch.nn.Module, tensors: dict[str, torch.Tensor]) -> None:
    import torch

    expected = {k: v.shape for k, v in net.state_dict().items()}
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        raise CheckpointError(
            f"checkpoint {path} is of the wrong architecture (missing {missing[:3]}, unexpected {extra[:3]})"
        )
    for name, shape in expected.items():
        tensor = tensors[name]
        if tensor.shape != shape or tensor.dtype != torch.float32:
            raise CheckpointError(
                f"checkpoint {path} is of the wrong architecture: {name} is {tuple(tensor.shape)} "
                f"{tensor.dtype}, expected {tuple(shape)} float32"
            )
        if not torch.isfinite(tensor).all():
            raise CheckpointError(f"checkpoint {path} holds non-finite weights in {name}")


def read_numpy(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """:func:`read_safetensors` as numpy arrays (``safetensors.numpy``): no torch import."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} does not exist") from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror}") from None
    metadata = _header_metadata(path, data)
    from safetensors.numpy import load

    try:
        arrays = load(data)
    except Exception as exc:  # safetensors raises its own error types for bad bytes
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated ({exc})") from None
    return arrays, metadata


def load_move_weights(path: str | Path) -> tuple[MoveWeights, dict]:
    """``bamax``'s move scorer at ``path`` as numpy arrays (inference without torch) and its
    sidecar config: names, shapes, dtypes and finite values checked against the architecture
    in the file's metadata; any defect is a :class:`~bamax.core.errors.CheckpointError`."""
    from bamax.features.moves import NUM_FEATURES
    from bamax.models.move_weights import check_architecture, check_weights

    path = Path(path)
    arrays, metadata = read_numpy(path)
    if metadata.get("format") != POLICY_FORMAT:
        raise CheckpointError(
            f"checkpoint {path} is not a BAMAX policy (format {metadata.get('format')!r}, expected {POLICY_FORMAT!r})"
        )
    try:
        hidden = check_architecture(json.loads(metadata.get("architecture", "")), NUM_FEATURES)
        weights = check_weights(arrays, NUM_FEATURES, hidden)
    except (ValueError, TypeError) as exc:  # (json.JSONDecodeError is a ValueError)
        raise CheckpointError(f"checkpoint {path} is not a usable bamax-move-q network ({exc})") from None
    return weights, _sidecar(path)


def architecture_name(path: str | Path) -> str:
    """The ``name`` of the architecture a policy file declares (header only; no torch)."""
    path = Path(path)
    try:
        metadata = _header_metadata(path, path.read_bytes())
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path} does not exist") from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint {path}: {exc.strerror}") from None
    if metadata.get("format") != POLICY_FORMAT:
        raise CheckpointError(
            f"checkpoint {path} is not a BAMAX policy (format {metadata.get('format')!r}, expected {POLICY_FORMAT!r})"
        )
    try:
        name = json.loads(metadata.get("architecture", "")).get("name")
    except (ValueError, AttributeError):
        name = None
    if name not in ("bamax-q", "bamax-move-q"):
        raise CheckpointError(f"checkpoint {path} has an unknown or malformed architecture ({name!r})")
    return str(name)


def _sidecar(path: Path) -> dict:
    sidecar = config_path(path)
    if not sidecar.exists():
        return {}
    try:
        return json.loads(sidecar.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        raise CheckpointError(f"policy config {sidecar} is unreadable (not JSON)") from None

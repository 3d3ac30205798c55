"""Checkpoints: everything a run needs to go on, in files that are safe to open.

A checkpoint is a folder ``checkpoints/step_<N>/`` holding
  ``weights.safetensors``  online (``online.*``) and target (``target.*``) network tensors
  ``state.safetensors``    optimizer tensors (``optim.*``) and torch's RNG state
  ``state.json``           counters, NumPy RNG state, optimizer hyperparameters, versions
  ``replay.npz``           the replay buffer (optional), read back with ``allow_pickle=False``
  ``loop.npz``             the loop's current observations and episode tallies, and the environments' inner
                           state where it is known (envs/snapshot.py), so a resume continues exactly
It is written under a temporary name and renamed whole; then ``checkpoints/latest.json`` is replaced to point at
it, and all but the newest ``keep`` are removed. Nothing here ever unpickles.
"""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from dqnlab._version import __version__
from dqnlab.io import atomic_write_json

FORMAT_VERSION = 1
LATEST = "latest.json"


class CheckpointError(RuntimeError):
    """A run folder's checkpoint is missing or damaged. The message is meant for the user."""


# ---------------------------------------------------------------- tensors <-> files


def module_tensors(module: nn.Module, prefix: str) -> dict[str, torch.Tensor]:
    return {f"{prefix}.{k}": v.detach().cpu().contiguous() for k, v in module.state_dict().items()}


def load_module_tensors(module: nn.Module, tensors: dict[str, torch.Tensor], prefix: str, source: str) -> None:
    """Load ``prefix.*`` tensors into ``module``, naming any tensor that is missing or has the wrong shape."""
    own = module.state_dict()
    got = {k[len(prefix) + 1 :]: v for k, v in tensors.items() if k.startswith(prefix + ".")}
    missing = sorted(set(own) - set(got))
    extra = sorted(set(got) - set(own))
    if missing or extra:
        raise CheckpointError(
            f"{source}: the weights do not fit the configured network (missing: {missing or 'none'}; "
            f"unexpected: {extra or 'none'})"
        )
    for name, tensor in own.items():
        if tuple(got[name].shape) != tuple(tensor.shape):
            raise CheckpointError(
                f"{source}: tensor '{prefix}.{name}' has shape {tuple(got[name].shape)}, "
                f"the configured network needs {tuple(tensor.shape)}"
            )
    module.load_state_dict({k: got[k] for k in own})


def optimizer_to_files(optimizer: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Split an optimizer's state_dict into tensors (for safetensors) and plain values (for JSON)."""
    sd = optimizer.state_dict()
    tensors: dict[str, torch.Tensor] = {}
    plain: dict[str, Any] = {}
    for idx, slot in sd["state"].items():
        for key, value in slot.items():
            if isinstance(value, torch.Tensor):
                tensors[f"optim.{idx}.{key}"] = value.detach().cpu().contiguous()
            else:
                plain[f"{idx}.{key}"] = value
    return tensors, {"param_groups": sd["param_groups"], "plain_state": plain}


def optimizer_from_files(
    optimizer: torch.optim.Optimizer, tensors: dict[str, torch.Tensor], meta: dict[str, Any]
) -> None:
    state: dict[int, dict[str, Any]] = {}
    for name, value in tensors.items():
        if not name.startswith("optim."):
            continue
        _, idx, key = name.split(".", 2)
        state.setdefault(int(idx), {})[key] = value
    for name, value in meta.get("plain_state", {}).items():
        idx, key = name.split(".", 1)
        state.setdefault(int(idx), {})[key] = value
    groups = meta["param_groups"]
    for g in groups:
        if "betas" in g:
            g["betas"] = tuple(g["betas"])
    optimizer.load_state_dict({"state": state, "param_groups": groups})


# ---------------------------------------------------------------- writing


def _step_name(step: int) -> str:
    return f"step_{step:010d}"


def save_checkpoint(
    ckpt_dir: Path,
    step: int,
    weights: dict[str, torch.Tensor],
    state_tensors: dict[str, torch.Tensor],
    state: dict[str, Any],
    npz: dict[str, dict[str, np.ndarray]],
    keep: int,
) -> Path:
    """Write one checkpoint folder atomically, point ``latest.json`` at it, prune old ones. Returns its path."""
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    name = _step_name(step)
    final = ckpt_dir / name
    tmp = ckpt_dir / f".tmp-{name}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        save_file(weights, str(tmp / "weights.safetensors"))
        save_file(state_tensors, str(tmp / "state.safetensors"))
        for file_stem, arrays in npz.items():
            with open(tmp / f"{file_stem}.npz", "wb") as fh:
                np.savez(fh, **arrays)
        meta = {"format_version": FORMAT_VERSION, "dqnlab_version": __version__, "step": step,
                "npz": sorted(npz), **state}
        (tmp / "state.json").write_text(json.dumps(meta, indent=1))
    except BaseException:  # a failed write (full disk...) leaves no half checkpoint behind
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if final.exists():  # a checkpoint of this very step (e.g. end after a periodic one): replace it
        shutil.rmtree(final)
    tmp.rename(final)
    atomic_write_json(ckpt_dir / LATEST, {"checkpoint": name, "step": step})
    _prune(ckpt_dir, keep)
    return final


def _prune(ckpt_dir: Path, keep: int) -> None:
    for old in _step_folders(ckpt_dir)[keep:]:  # newest first: all but the newest `keep`
        shutil.rmtree(old, ignore_errors=True)


# ---------------------------------------------------------------- reading


def latest_name(ckpt_dir: Path) -> str | None:
    """The checkpoint folder latest.json names, or None if there is no readable latest.json."""
    try:
        name = json.loads((ckpt_dir / LATEST).read_text())["checkpoint"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return name if isinstance(name, str) else None


def _step_folders(ckpt_dir: Path) -> list[Path]:
    if not ckpt_dir.is_dir():
        return []
    return sorted((p for p in ckpt_dir.iterdir() if p.is_dir() and p.name.startswith("step_")), reverse=True)


def has_checkpoint(ckpt_dir: Path) -> bool:
    """Whether any checkpoint folder is there (readable or not: ``load_latest`` says which one can be used)."""
    return bool(_step_folders(ckpt_dir))


def _candidates(ckpt_dir: Path) -> list[Path]:
    """Checkpoint folders, the one latest.json names first, then the rest newest first."""
    folders = _step_folders(ckpt_dir)
    named = latest_name(ckpt_dir)
    if named is not None:
        folders.sort(key=lambda p: p.name != named)
    return folders


class Checkpoint:
    """A checkpoint read back from disk (weights, state tensors, metadata, optional replay)."""

    def __init__(self, path: Path):
        self.path = path
        self.meta = _read_meta(path)
        self.step = int(self.meta["step"])
        self.weights = _read_tensors(path / "weights.safetensors")
        self.state_tensors = _read_tensors(path / "state.safetensors")
        for name in self.meta.get("npz", []):  # a torn or foreign npz shows now, so an older checkpoint is used
            _check_npz(path / f"{name}.npz")

    def arrays(self, name: str) -> dict[str, np.ndarray] | None:
        """The arrays of ``<name>.npz`` ('replay', 'loop'), or None if this checkpoint has none."""
        if name not in self.meta.get("npz", []):
            return None
        file = self.path / f"{name}.npz"
        try:
            with np.load(file, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
            raise CheckpointError(f"{file}: missing or damaged ({err})") from None


def _read_meta(path: Path) -> dict[str, Any]:
    file = path / "state.json"
    try:
        meta = json.loads(file.read_text())
    except (OSError, ValueError) as err:
        raise CheckpointError(f"{file}: missing or damaged ({err})") from None
    if not isinstance(meta, dict) or "format_version" not in meta or "step" not in meta:
        raise CheckpointError(f"{file}: not a dqnlab checkpoint (no format_version / step)")
    if meta["format_version"] != FORMAT_VERSION:
        raise CheckpointError(
            f"{file}: checkpoint format {meta['format_version']!r} (written by dqnlab "
            f"{meta.get('dqnlab_version', '?')}); this dqnlab {__version__} reads format {FORMAT_VERSION}"
        )
    return meta


def _check_npz(file: Path) -> None:
    """Open the archive's directory (cheap, whatever its size) and each array's header, never unpickling."""
    try:
        with np.load(file, allow_pickle=False) as data:
            for key in data.files:
                data.zip.getinfo(f"{key}.npy")
    except (OSError, ValueError, EOFError, KeyError, AttributeError, zipfile.BadZipFile) as err:
        raise CheckpointError(f"{file}: missing or damaged ({err})") from None


def _read_tensors(file: Path) -> dict[str, torch.Tensor]:
    try:
        return load_file(str(file))
    except (OSError, SafetensorError, ValueError) as err:
        raise CheckpointError(f"{file}: missing or damaged ({err})") from None


def available_steps(ckpt_dir: Path) -> list[int]:
    """The env steps of the checkpoint folders kept (``train.keep_checkpoints`` of them), oldest first."""
    steps = []
    for p in _step_folders(ckpt_dir):
        try:
            steps.append(int(p.name.removeprefix("step_")))
        except ValueError:
            pass
    return sorted(steps)


def load_step(ckpt_dir: Path, step: int) -> Checkpoint:
    """The checkpoint of env step ``step``; CheckpointError naming the steps there are if it is not kept."""
    path = ckpt_dir / _step_name(step)
    if not path.is_dir():
        steps = available_steps(ckpt_dir)
        kept = ", ".join(map(str, steps)) if steps else "none"
        raise CheckpointError(f"{ckpt_dir.parent}: no checkpoint at env step {step}; the steps kept are: {kept} "
                              "(or ask for best or last)")
    return Checkpoint(path)


def load_latest(ckpt_dir: Path) -> Checkpoint:
    """The newest readable checkpoint; if the newest is damaged, the one before it. CheckpointError if none."""
    if not ckpt_dir.is_dir():
        raise CheckpointError(f"{ckpt_dir.parent}: no checkpoint found (no {ckpt_dir.name}/ folder)")
    candidates = _candidates(ckpt_dir)
    if not candidates:
        raise CheckpointError(f"{ckpt_dir.parent}: no checkpoint found in {ckpt_dir}")
    errors = []
    for path in candidates:
        try:
            return Checkpoint(path)
        except CheckpointError as err:
            errors.append(str(err))
    raise CheckpointError("no readable checkpoint:\n  " + "\n  ".join(errors))

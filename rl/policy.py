"""Trained policies as plain tensors plus a JSON of provenance; loading never unpickles code.

A policy is two files with one stem: ``<stem>.pt`` holds only tensors (``layer{i}.weight``,
``layer{i}.bias``), read with ``torch.load(weights_only=True)``; ``<stem>.json`` holds the
architecture (activations, output squashing, observation and action sizes) and the provenance
(command line, seed, commit, library versions, test-set result). The forward pass is a small
numpy MLP, so a loaded policy needs no stable-baselines3 class.
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planning.files import atomic_path, write_json_atomic

FORMAT = "textile-cell-policy/1"
#: Hidden-layer activations and output squashings a policy file may name.
HIDDEN_ACTIVATIONS = ("relu", "tanh")
OUTPUTS = ("tanh", "clip")


class PolicyFileError(ValueError):
    """A policy file is missing, damaged, or does not match its description."""


@dataclass
class PolicyNet:
    """Deterministic actor: an observation (``obs_dim``, 16 for a 6-joint arm) -> normalised joint
    increments in [-1, 1] (``action_dim``, one per joint)."""

    weights: list[np.ndarray]
    biases: list[np.ndarray]
    hidden_activation: str  # "relu" or "tanh"
    output: str  # "tanh" (squashed) or "clip"
    meta: dict
    #: The ``.pt`` file it was loaded from (None for one made in memory).
    source: Path | None = None

    @property
    def obs_dim(self) -> int:
        return self.weights[0].shape[1]

    @property
    def action_dim(self) -> int:
        return self.weights[-1].shape[0]

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action for one observation (float64 math on float32 weights)."""
        x = np.asarray(obs, dtype=np.float32).reshape(-1)
        if x.shape != (self.obs_dim,):
            raise ValueError(f"observation must have {self.obs_dim} entries, got {x.shape}.")
        n = len(self.weights)
        for i, (W, b) in enumerate(zip(self.weights, self.biases)):
            x = W @ x + b
            if i < n - 1:
                x = np.maximum(x, 0.0) if self.hidden_activation == "relu" else np.tanh(x)  # checked on load
        return np.tanh(x) if self.output == "tanh" else np.clip(x, -1.0, 1.0)


def _linear_layers(modules) -> list:
    import torch.nn as nn

    return [m for m in modules if isinstance(m, nn.Linear)]


def actor_layers(model) -> tuple[list, str, str]:
    """The deterministic actor of an SB3 model as (Linear layers, hidden activation, output)."""
    from stable_baselines3 import DDPG, PPO, SAC, TD3

    if isinstance(model, (DDPG, TD3)):
        return _linear_layers(model.actor.mu.modules()), "relu", "tanh"
    if isinstance(model, SAC):
        return _linear_layers(model.actor.latent_pi.modules()) + [model.actor.mu], "relu", "tanh"
    if isinstance(model, PPO):
        return _linear_layers(model.policy.mlp_extractor.policy_net.modules()) + [model.policy.action_net], "tanh", "clip"
    raise TypeError(f"cannot export a policy of type {type(model).__name__}.")


def library_versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for name in ("drake", "torch", "stable-baselines3", "gymnasium", "numpy", "ompl", "toppra"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def git_commit(cwd: Path | None = None) -> str:
    """The checkout's commit (with ``+dirty`` if it has uncommitted changes), or "unknown"."""
    try:
        root = cwd or Path(__file__).resolve().parent.parent
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True, text=True, timeout=10
        ).stdout.strip()
        return (sha + ("+dirty" if dirty else "")) or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def export_policy(model, stem: Path, provenance: dict) -> tuple[Path, Path]:
    """Write ``<stem>.pt`` (tensors only) and ``<stem>.json``, each atomically."""

    layers, act, out = actor_layers(model)
    tensors = {}
    for i, layer in enumerate(layers):
        tensors[f"layer{i}.weight"] = layer.weight.detach().cpu().float().clone()
        tensors[f"layer{i}.bias"] = layer.bias.detach().cpu().float().clone()
    meta = {
        "format": FORMAT,
        "layers": len(layers),
        "shapes": [list(layers[i].weight.shape) for i in range(len(layers))],
        "hidden_activation": act,
        "output": out,
        "observation_dim": int(layers[0].weight.shape[1]),
        "action_dim": int(layers[-1].weight.shape[0]),
        "action_scale_rad": float(np.radians(1.5)),
        "provenance": {"commit": git_commit(), "libraries": library_versions(), **provenance},
    }
    pt, js = policy_files(stem)
    pt.parent.mkdir(parents=True, exist_ok=True)
    from rl.checkpoint import save_tensors

    with atomic_path(pt) as tmp:
        save_tensors(tensors, tmp)
    write_json_atomic(js, meta)
    return pt, js


def policy_files(stem: str | Path) -> tuple[Path, Path]:
    """The ``.pt`` and ``.json`` of a policy, the stem's name taken literally: ``mypol.v2`` is
    ``mypol.v2.pt`` and ``mypol.v2.json``; a name given with ``.pt`` or ``.json`` names the pair."""
    stem = Path(stem)
    if stem.suffix in (".pt", ".json"):
        stem = stem.with_suffix("")
    return stem.with_name(stem.name + ".pt"), stem.with_name(stem.name + ".json")


def copy_policy(stem: str | Path, target: str | Path) -> tuple[Path, Path]:
    """Copy the policy ``stem`` (its ``.pt`` and ``.json``) to the stem ``target``, each file
    written atomically; the two files written."""
    import shutil

    from planning.files import atomic_path

    written = policy_files(target)
    for source, dest in zip(policy_files(stem), written):
        with atomic_path(dest) as tmp:
            shutil.copyfile(source, tmp)
    return written


def update_provenance(stem: Path, **fields) -> None:
    """Add fields (e.g. the test-set result) to a policy's JSON, atomically."""
    js = policy_files(stem)[1]
    meta = json.loads(js.read_text())
    meta["provenance"].update(fields)
    write_json_atomic(js, meta)


def load_policy(path: str | Path) -> PolicyNet:
    """Load ``<stem>.pt`` + ``<stem>.json`` (either name may be given) without unpickling code.

    Raises:
        PolicyFileError: a file is missing, unreadable, or its tensors do not match the JSON.
    """
    import torch

    if not str(path).strip():
        raise PolicyFileError("no policy file given (an empty name): give a policy stem or its .pt file.")
    pt, js = policy_files(path)
    for f in (pt, js):
        if not f.is_file():
            raise PolicyFileError(f"policy file {f} not found (a policy is a .pt of tensors plus a .json beside it).")
    try:
        meta = json.loads(js.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise PolicyFileError(f"{js}: not valid JSON ({exc}).") from exc
    if not isinstance(meta, dict):
        raise PolicyFileError(f"{js}: expected a JSON object describing the policy, got {type(meta).__name__}.")
    if meta.get("format") != FORMAT:
        raise PolicyFileError(f"{js}: format {meta.get('format')!r}, expected {FORMAT!r}.")
    missing = [k for k in ("shapes", "hidden_activation", "output", "observation_dim", "action_dim", "provenance") if k not in meta]
    if missing:
        raise PolicyFileError(f"{js}: missing {', '.join(missing)}; export the policy again with rl.policy.export_policy.")
    if not isinstance(meta["provenance"], dict):
        raise PolicyFileError(
            f"{js}: 'provenance' must be a JSON object (command, seed, commit, ...), got "
            f"{type(meta['provenance']).__name__}; export the policy again."
        )
    shapes = meta["shapes"]
    if (
        not isinstance(shapes, list)
        or not shapes
        or not all(isinstance(sh, list) and len(sh) == 2 and all(isinstance(n, int) and n > 0 for n in sh) for sh in shapes)
    ):
        raise PolicyFileError(f"{js}: 'shapes' must be a non-empty list of [out, in] layer sizes, got {shapes!r}.")
    if meta["hidden_activation"] not in HIDDEN_ACTIVATIONS:
        raise PolicyFileError(f"{js}: unknown hidden_activation {meta['hidden_activation']!r}; known: {', '.join(HIDDEN_ACTIVATIONS)}.")
    if meta["output"] not in OUTPUTS:
        raise PolicyFileError(f"{js}: unknown output {meta['output']!r}; known: {', '.join(OUTPUTS)}.")
    try:
        tensors = torch.load(pt, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for damaged or unsafe files
        raise PolicyFileError(f"{pt}: cannot be read as plain tensors ({type(exc).__name__}: {exc}).") from exc
    if not isinstance(tensors, dict):
        raise PolicyFileError(f"{pt}: expected a mapping of tensors, got {type(tensors).__name__}.")
    weights, biases = [], []
    for i, shape in enumerate(shapes):
        W, b = tensors.get(f"layer{i}.weight"), tensors.get(f"layer{i}.bias")
        if W is None or b is None or list(W.shape) != shape or list(b.shape) != [shape[0]]:
            raise PolicyFileError(f"{pt}: layer {i} does not match {js} (expected weight {shape}, bias [{shape[0]}]).")
        weights.append(W.numpy().astype(np.float32))
        biases.append(b.numpy().astype(np.float32))
    for a, b in zip(weights[:-1], weights[1:]):
        if a.shape[0] != b.shape[1]:
            raise PolicyFileError(f"{pt}: consecutive layers do not chain ({a.shape} then {b.shape}).")
    if weights[0].shape[1] != meta["observation_dim"] or weights[-1].shape[0] != meta["action_dim"]:
        raise PolicyFileError(f"{pt}: input/output sizes do not match {js}.")
    for arr in weights + biases:
        if not np.all(np.isfinite(arr)):
            raise PolicyFileError(f"{pt}: holds non-finite weights.")
    return PolicyNet(weights, biases, meta["hidden_activation"], meta["output"], meta, source=pt)


def command_line() -> str:
    """The command that is running, for provenance."""
    return " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])

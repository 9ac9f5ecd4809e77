"""The one adapter between a stable-baselines3 model's internals and a checkpoint folder.

A checkpoint folder holds, for an SB3 model (DDPG and its HM variants, SAC, PPO) and its env::

    params.pt    the policy's and optimisers' tensors (``model.get_parameters()``)
    rng.pt       torch's generator state; SAC's entropy coefficient
    state.json   format version, episodes done, timesteps, gradient updates, numpy's global
                 generator, the env's task sampler, the action noise's state, the memory's
                 generator
    memory.npz   the replay memory (the hierarchical one's pools, or SB3's buffer)

Everything SB3 keeps outside its documented ``get_parameters``/``set_parameters`` (the update
counter, the buffer's arrays and position, the entropy coefficient) is read and written here
only, so an SB3 upgrade that moves one of them breaks one module, which the round-trip test
(``tests/test_training.py``) checks. :data:`FORMAT` is the layout's version: a checkpoint of
another version is refused with a message, never half-read. Loading uses
``torch.load(weights_only=True)`` and ``numpy.load(allow_pickle=False)``: no code is unpickled.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from rl.memory import HierarchicalReplayBuffer

#: Version of the checkpoint layout above (checkpoints written before it had a number are 1).
FORMAT = 1
#: The files every complete checkpoint has (``memory.npz`` too, for models with a replay memory).
FILES = ("params.pt", "rng.pt", "state.json")
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


class CheckpointError(ValueError):
    """A checkpoint file is missing, damaged or of another format; the message names it."""


@dataclass(frozen=True)
class Counters:
    """Where a checkpoint's run stands: finished episodes and environment steps."""

    episodes_done: int
    timesteps: int


def is_complete(path: Path) -> bool:
    """Whether ``path`` is a checkpoint folder with all of :data:`FILES`."""
    return path.is_dir() and all((path / f).is_file() for f in FILES)


def save_tensors(obj, path: Path) -> None:
    """``torch.save`` of ``obj`` to ``path``, serialised in memory first and written with plain
    file I/O, so a full disk raises ``OSError`` (ENOSPC, naming the file) rather than the
    obscure ``RuntimeError`` of torch's own writer."""
    import io

    import torch

    buf = io.BytesIO()
    torch.save(obj, buf)
    Path(path).write_bytes(buf.getvalue())


def write(folder: Path, model, env, counters: Counters) -> None:
    """Write ``model``'s and ``env``'s training state into the (new, empty) ``folder``."""
    import torch

    folder = Path(folder)
    save_tensors(model.get_parameters(), folder / "params.pt")
    extra = {"torch_rng": torch.get_rng_state()}
    if hasattr(model, "log_ent_coef"):
        extra["log_ent_coef"] = model.log_ent_coef.detach().clone()
    save_tensors(extra, folder / "rng.pt")
    state = {
        "format": FORMAT,
        "episodes_done": int(counters.episodes_done),
        "timesteps": int(counters.timesteps),
        "n_updates": int(getattr(model, "_n_updates", 0)),
        "numpy_global": _np_global_state(),
        "env_sampler": env.sampler_state(),
        "action_space_rng": model.action_space.np_random.bit_generator.state,
    }
    noise = getattr(model, "action_noise", None)
    if noise is not None:
        state["noise"] = noise.get_state()
    buf = getattr(model, "replay_buffer", None)
    if isinstance(buf, HierarchicalReplayBuffer):
        _savez(folder / "memory.npz", buf.state_arrays())
        state["memory_rng"] = buf.rng.bit_generator.state
    elif buf is not None:
        n = buf.buffer_size if buf.full else buf.pos
        _savez(folder / "memory.npz", {k: getattr(buf, k)[:n] for k in _BUFFER_ARRAYS})
    (folder / "state.json").write_text(json.dumps(state))


def _savez(path: Path, arrays: dict) -> None:
    with Path(path).open("wb") as fh:
        np.savez(fh, **arrays)


def read(folder: Path, model, env) -> Counters:
    """Restore a checkpoint written by :func:`write` into a freshly built ``model`` and ``env``.

    Raises:
        CheckpointError: a file is missing or damaged, or the checkpoint is of another format.
    """
    import torch

    folder = Path(folder)

    def load(name: str, loader):
        return _load_file(folder, name, loader)

    state = load("state.json", lambda f: json.loads(f.read_text()))
    version = state.get("format", 1) if isinstance(state, dict) else None
    if version != FORMAT:
        raise CheckpointError(
            f"{folder / 'state.json'}: checkpoint format {version!r}, this version reads format {FORMAT}; "
            f"resume it with the version that wrote it, or start again with --overwrite."
        )
    load("params.pt", lambda f: load_parameters(model, f))
    extra = load("rng.pt", lambda f: torch.load(f, weights_only=True))
    try:
        torch.set_rng_state(extra["torch_rng"])
        if "log_ent_coef" in extra and hasattr(model, "log_ent_coef"):
            with torch.no_grad():
                model.log_ent_coef.copy_(extra["log_ent_coef"])
    except (KeyError, TypeError, RuntimeError) as exc:
        raise CheckpointError(f"{folder / 'rng.pt'} is damaged ({type(exc).__name__}: {exc}).") from exc
    buf = getattr(model, "replay_buffer", None)
    data = load("memory.npz", _load_arrays) if buf is not None else None
    try:
        model.num_timesteps = int(state["timesteps"])
        model._n_updates = int(state["n_updates"])
        _set_np_global_state(state["numpy_global"])
        env.set_sampler_state(state.get("env_sampler"))
        if "action_space_rng" in state:
            model.action_space.np_random.bit_generator.state = state["action_space_rng"]
        noise = getattr(model, "action_noise", None)
        if noise is not None:  # a model with exploration noise has it in every checkpoint
            # SB3's learn() resets the noise as it starts: that reset restores this state.
            noise.resume_at_next_reset(state["noise"])
        if data is not None and isinstance(buf, HierarchicalReplayBuffer):
            buf.rng.bit_generator.state = state["memory_rng"]
        counters = Counters(int(state["episodes_done"]), model.num_timesteps)
    except (KeyError, TypeError, ValueError) as exc:
        what = f"no {exc.args[0]!r} entry" if isinstance(exc, KeyError) else f"{type(exc).__name__}: {exc}"
        raise CheckpointError(
            f"{folder / 'state.json'} is damaged ({what}). Resume from an older checkpoint "
            f"(delete {folder}) or start again with --overwrite."
        ) from exc
    if data is not None:
        _restore_memory(buf, data, folder)
    return counters


def _load_file(folder: Path, name: str, loader):
    """``loader(folder / name)``, a missing or damaged file a :class:`CheckpointError` saying what to do."""
    f = folder / name
    if not f.is_file():
        raise CheckpointError(
            f"{f} is missing: the checkpoint is incomplete. Resume from an older one (delete {folder}) or start again with --overwrite."
        )
    try:
        return loader(f)
    except Exception as exc:  # torch, numpy and json raise several types on damaged files
        raise CheckpointError(
            f"{f} is damaged ({type(exc).__name__}: {exc}). Resume from an older checkpoint (delete {folder}) or start again with --overwrite."
        ) from exc


def _load_arrays(f: Path) -> dict[str, np.ndarray]:
    with np.load(f, allow_pickle=False) as arrays:
        return {k: arrays[k] for k in arrays.files}


def _restore_memory(buf, data: dict[str, np.ndarray], folder: Path) -> None:
    """Put a checkpoint's replay memory (``memory.npz``'s arrays) back into ``buf``."""
    try:
        if isinstance(buf, HierarchicalReplayBuffer):
            buf.load_state_arrays(data)
        else:
            n = len(data["rewards"])
            for k in _BUFFER_ARRAYS:
                getattr(buf, k)[:n] = data[k]
            buf.pos, buf.full = n % buf.buffer_size, n >= buf.buffer_size
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise CheckpointError(
            f"{folder / 'memory.npz'} does not fit this run's replay memory ({type(exc).__name__}: "
            f"{exc}). Resume from an older checkpoint (delete {folder}) or start again with --overwrite."
        ) from exc


def load_parameters(model, path: Path) -> None:
    """Load an SB3 model's parameter tensors saved by ``torch.save(model.get_parameters())``."""
    import torch

    params = torch.load(path, map_location=model.device, weights_only=True)
    model.set_parameters(params, exact_match=True, device=model.device)


def _np_global_state() -> list:
    name, keys, pos, has_gauss, cached = cast(tuple, np.random.get_state())
    return [name, keys.tolist(), int(pos), int(has_gauss), float(cached)]


def _set_np_global_state(s: list) -> None:
    np.random.set_state((s[0], np.asarray(s[1], dtype=np.uint32), s[2], s[3], s[4]))

"""A dataset from a stranger, read as data: bounded and checked before Minari opens it, never run.

Minari's ``load_dataset`` trusts the folder it reads. Given a ``metadata.json`` without its spaces, it
builds the environment named by the file's ``env_spec`` to find them (``gym.make``), which imports and
calls whatever entry point the file names (``os:system`` with ``kwargs: {"command": ...}`` runs a
command); a space declared with a huge shape, or an HDF5 array far longer than its episode, is allocated
as declared (a 94 KB file asked for 6 GiB). So every dataset is read here first, within bounds:

- ``metadata.json`` at most :data:`MAX_METADATA_BYTES`, a JSON object;
- both spaces given in the file (nothing is ever built to find them), each a ``Box`` of at most
  :data:`MAX_SPACE_ENTRIES` entries, a ``Discrete`` or a ``MultiDiscrete`` of at most
  :data:`MAX_CHOICES` choices (a column), or a ``Dict`` or ``Tuple`` of those (which
  :func:`app.datasets.spaces.refuse_unusable` then names): any other type is refused;
- the environment specs (``env_spec``, ``eval_env_spec``) are text at most :data:`MAX_SPEC_BYTES`; only
  their ``id`` is ever read, and an environment is made only from Gymnasium's own registry
  (:func:`registered_environment`);
- Minari's HDF5 storage, the episodes' count and their steps as the metadata declares them (at most
  :data:`MAX_STEPS` in all), every array of every episode of the length its episode declares, of
  numbers, stored in the file itself (no external file, link or virtual dataset), all of them at most
  :data:`MAX_ARRAY_BYTES` once read.

A file that breaks a rule, is cut short or is not what it says is a :class:`app.datasets.DatasetError`
with one line saying what is wrong; nothing is taught from it.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from . import DatasetError, MissingDataset, require_minari
from .ids import check_id, dataset_path
from .spaces import refuse_unusable

#: Bounds on what a dataset may declare (see the module docstring).
MAX_METADATA_BYTES = 64 * 1024 * 1024
MAX_SPACE_BYTES = 1024 * 1024
MAX_SPEC_BYTES = 64 * 1024
MAX_SPACE_ENTRIES = 1 << 20
#: Choices of a ``Discrete`` space, or of one column of a ``MultiDiscrete`` (a learner's actions table holds
#: at most as many: :data:`app.worlds.limits.MAX_ACTIONS`).
MAX_CHOICES = 100_000
MAX_COLUMNS = 1024
#: Steps of all episodes together: a world's record holds at most a million by default.
MAX_STEPS = 1_000_000
MAX_ARRAY_BYTES = 1 << 30
#: How deep an episode's ``infos`` may nest, and how many arrays an episode may hold in all.
MAX_INFO_DEPTH = 4
MAX_ARRAYS = 256
#: Number types an array may hold (``h5py`` reads strings and objects only as Python objects).
_NUMBERS = "biuf"
_MAIN = ("observations", "actions", "rewards", "terminations", "truncations")


def vet(dataset_id: str, root: Path) -> Path:
    """The data folder of dataset ``dataset_id`` under ``root`` once it has passed every check of the module
    docstring; ``MissingDataset`` if there is none, ``DatasetError`` naming the first rule it breaks."""
    check_id(dataset_id)
    data = dataset_path(root, dataset_id) / "data"
    if not data.is_dir():
        raise MissingDataset(f"no Minari dataset {dataset_id!r} under {root}{_there(root)}")
    metadata = read_metadata(data)
    steps, episodes = _totals(metadata)
    observation = _space(metadata, "observation_space")
    action = _space(metadata, "action_space")
    for key in ("env_spec", "eval_env_spec"):
        spec = metadata.get(key)
        if spec is not None and (not isinstance(spec, str) or len(spec) > MAX_SPEC_BYTES or not _object(spec)):
            raise DatasetError(f"its metadata's {key} is not an environment spec (JSON text of at most "
                               f"{MAX_SPEC_BYTES} bytes)")
    if metadata.get("data_format", "hdf5") != "hdf5":
        raise DatasetError(f"it is stored as {str(metadata.get('data_format'))[:40]!r}: ALEX reads Minari's HDF5 "
                           "storage")
    refuse_unusable(observation, action)
    _check_arrays(data / "main_data.hdf5", episodes, steps, observation, action)
    return data


def read_metadata(data: Path) -> dict[str, Any]:
    """``metadata.json`` of a data folder, bounded and parsed (``DatasetError``: missing, too large, not JSON)."""
    path = data / "metadata.json"
    try:
        size = path.stat().st_size
    except OSError:
        raise DatasetError(f"it has no metadata.json in {data} (an unfinished or damaged dataset)") from None
    if size > MAX_METADATA_BYTES:
        raise DatasetError(f"its metadata.json is {size} bytes; a dataset's may take at most {MAX_METADATA_BYTES}")
    try:
        with open(path, "rb") as f:
            metadata = json.loads(f.read(MAX_METADATA_BYTES + 1))
    except (OSError, ValueError, RecursionError) as e:
        raise DatasetError(f"its metadata.json is not readable JSON ({type(e).__name__}: {str(e)[:80]})") from None
    if not isinstance(metadata, dict):
        raise DatasetError("its metadata.json is not a JSON object")
    return metadata


def _there(root: Path) -> str:
    minari = require_minari()
    if not root.exists():
        return " (none there)"
    with contextlib.redirect_stdout(io.StringIO()), _quiet():
        there = sorted(minari.list_local_datasets())
    return f"; there: {', '.join(there)}" if there else " (none there)"


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    import warnings

    with warnings.catch_warnings():  # a damaged dataset beside it is warned of by Minari
        warnings.simplefilter("ignore")
        yield


def _count(value: Any, name: str, most: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= most:
        raise DatasetError(f"its metadata's {name} is {str(value)[:40]!r}, not a count of at most {most}")
    return value


def _totals(metadata: Mapping[str, Any]) -> tuple[int, int]:
    steps = _count(metadata.get("total_steps"), "total_steps", MAX_STEPS)
    episodes = _count(metadata.get("total_episodes"), "total_episodes", MAX_STEPS)
    return steps, episodes


def _object(text: str) -> bool:
    try:
        return isinstance(json.loads(text), dict)
    except (ValueError, RecursionError):
        return False


def _space(metadata: Mapping[str, Any], key: str) -> Any:
    """The space ``key`` of the metadata, checked (see the module docstring) and read by Minari."""
    text = metadata.get(key)
    if not isinstance(text, str):
        raise DatasetError(f"its metadata gives no {key}: ALEX reads a dataset's spaces from its file (it never "
                           "builds the environment a dataset names to find them)")
    if len(text) > MAX_SPACE_BYTES:
        raise DatasetError(f"its {key} takes {len(text)} bytes; at most {MAX_SPACE_BYTES}")
    try:
        declared = json.loads(text)
    except (ValueError, RecursionError):
        raise DatasetError(f"its {key} is not JSON") from None
    _check_space(declared, key, 0)
    from minari.serialization import deserialize_space

    try:
        return deserialize_space(declared)
    except Exception as e:  # noqa: BLE001 - a space that passed the bounds but that Gymnasium refuses
        raise DatasetError(f"its {key} is not a space Gymnasium makes ({type(e).__name__}: {str(e)[:80]})") from None


def _ints(value: Any, name: str, lo: int, hi: int, key: str) -> list[int]:
    items = value if isinstance(value, list) else [value]
    if not items or len(items) > MAX_COLUMNS or any(
            isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi for v in items):
        raise DatasetError(f"its {key}'s {name} must be integers in [{lo}, {hi}] (at most {MAX_COLUMNS} of them)")
    return items


def _check_space(space: Any, key: str, depth: int) -> None:
    if not isinstance(space, dict) or not isinstance(space.get("type"), str):
        raise DatasetError(f"its {key} is not a serialised space (an object with a type)")
    kind = space["type"]
    if kind in ("Dict", "Tuple"):
        if depth >= 2:
            raise DatasetError(f"its {key} nests spaces too deeply")
        subspaces = space.get("subspaces")
        items = subspaces.values() if isinstance(subspaces, dict) else subspaces if isinstance(subspaces, list) else None
        if items is None or len(items) > MAX_COLUMNS:
            raise DatasetError(f"its {key}'s subspaces must be a list or an object of at most {MAX_COLUMNS}")
        for sub in items:
            _check_space(sub, key, depth + 1)
    elif kind == "Box":
        shape = space.get("shape")
        if not isinstance(shape, list) or len(shape) > 4:
            raise DatasetError(f"its {key}'s shape must be a list of at most 4 sizes")
        dims = _ints(shape, "shape", 0, 2**31, key) if shape else []
        if math.prod(dims) > MAX_SPACE_ENTRIES:
            raise DatasetError(f"its {key} is a Box of {math.prod(dims)} entries; at most {MAX_SPACE_ENTRIES}")
        if str(space.get("dtype")) not in ("float16", "float32", "float64", "int8", "int16", "int32", "int64",
                                           "uint8", "uint16", "uint32", "uint64", "bool"):
            raise DatasetError(f"its {key}'s dtype {str(space.get('dtype'))[:20]!r} is not a number type")
    elif kind == "Discrete":
        _ints(space.get("n"), "n", 1, MAX_CHOICES, key)
        _ints(space.get("start", 0), "start", -(2**53), 2**53, key)
    elif kind == "MultiDiscrete":
        nvec = _ints(space.get("nvec"), "nvec", 1, MAX_CHOICES, key)
        start = _ints(space.get("start", [0] * len(nvec)), "start", -(2**53), 2**53, key)
        if len(start) != len(nvec):
            raise DatasetError(f"its {key}'s start and nvec differ in length")
    else:
        raise DatasetError(f"its {key} is a {kind[:20]!r} space: ALEX learns from Box, Discrete and MultiDiscrete "
                           "spaces")


def _shape(space: Any) -> tuple[int, ...] | None:
    """The shape one step's entry has in the file (``None``: a Dict or Tuple, stored as a group)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete):
        return ()
    if isinstance(space, (spaces.Box, spaces.MultiDiscrete)):
        return tuple(space.shape)
    return None


def _check_arrays(path: Path, episodes: int, steps: int, observation: Any, action: Any) -> None:
    """Every episode's arrays, as the metadata declares them (see the module docstring)."""
    import h5py

    if not path.is_file():
        raise DatasetError(f"it has no {path.name} (ALEX reads Minari's HDF5 storage)")
    try:
        file = h5py.File(path, "r")
    except OSError as e:
        raise DatasetError(f"its {path.name} is not a readable HDF5 file (cut short or damaged: {str(e)[:80]})") from None
    try:
        with file:
            names = list(file.keys())
            if sorted(names) != sorted(f"episode_{i}" for i in range(episodes)):
                raise DatasetError(f"its {path.name} holds {len(names)} groups where the metadata declares {episodes} "
                                   "episodes (episode_0, episode_1, ...)")
            total, used = 0, 0
            for name in names:
                group = _member(file, name, h5py)
                if not isinstance(group, h5py.Group):
                    raise DatasetError(f"its {name} is not an episode (a group)")
                length = group.attrs.get("total_steps")
                if isinstance(length, bool) or not hasattr(length, "__index__") or not 0 <= int(length) <= steps:
                    raise DatasetError(f"its {name} declares {str(length)[:20]!r} steps")
                length = int(length)
                total += length
                used += _check_episode(group, name, length, observation, action, h5py)
                if used > MAX_ARRAY_BYTES:
                    raise DatasetError(f"its arrays take more than {MAX_ARRAY_BYTES} bytes once read")
            if total != steps:
                raise DatasetError(f"its episodes hold {total} steps where the metadata declares {steps}")
    except (OSError, RuntimeError, KeyError, ValueError) as e:
        if isinstance(e, DatasetError):
            raise
        raise DatasetError(f"its {path.name} cannot be read (cut short or damaged: {str(e)[:80]})") from None


def _member(group: Any, name: str, h5py: Any) -> Any:
    """``group[name]`` if it is stored in this file (a hard link), else ``DatasetError``."""
    link = group.get(name, getlink=True)
    if not isinstance(link, h5py.HardLink):
        raise DatasetError(f"its {name} is a link to something outside the episode ({type(link).__name__})")
    return group[name]


def _check_episode(group: Any, name: str, length: int, observation: Any, action: Any, h5py: Any) -> int:
    """The arrays of one episode (``length`` steps): their bytes once read, or ``DatasetError``."""
    expected = {"observations": (length + 1, _shape(observation)), "actions": (length, _shape(action)),
                "rewards": (length, ()), "terminations": (length, ()), "truncations": (length, ())}
    used, arrays = 0, 0
    todo: list[tuple[str, Any, int]] = [(name, group, 0)]
    while todo:
        where, node, depth = todo.pop()
        for key in node.keys():
            member = _member(node, key, h5py)
            at = f"{where}/{key}"
            arrays += 1
            if arrays > MAX_ARRAYS:
                raise DatasetError(f"its {name} holds more than {MAX_ARRAYS} arrays")
            if isinstance(member, h5py.Group):
                if depth >= MAX_INFO_DEPTH:
                    raise DatasetError(f"its {at} nests too deeply")
                todo.append((at, member, depth + 1))
                continue
            if not isinstance(member, h5py.Dataset):
                raise DatasetError(f"its {at} is not an array")
            if member.is_virtual or member.external:
                raise DatasetError(f"its {at} is stored outside the file")
            if member.dtype.kind not in _NUMBERS:
                raise DatasetError(f"its {at} holds {member.dtype} values, not numbers")
            top = depth == 0 and key in expected
            rows, entry = expected[key] if top else (length + 1, None)
            shape = tuple(member.shape)
            if top and entry is not None and shape != (rows, *entry):
                raise DatasetError(f"its {at} has shape {shape} where its {length} steps make {(rows, *entry)}")
            if not shape or shape[0] > rows:
                raise DatasetError(f"its {at} has shape {shape}: more rows than its {length} steps make")
            used += int(member.nbytes)
    missing = [k for k, (_, entry) in expected.items() if entry is not None and k not in group]
    if missing:
        raise DatasetError(f"its {name} has no {missing[0]}")
    return used


def registered_environment(env_id: str | None) -> tuple[Any, str | None]:
    """The Gymnasium environment of id ``env_id`` if an installed package registered it (made from
    Gymnasium's registry, never from what a dataset says), and why not otherwise: ``(env, None)`` or
    ``(None, reason)``."""
    import gymnasium as gym

    if not env_id:
        return None, "the dataset names no environment"
    if ":" in env_id or env_id not in gym.registry:  # "module:id" would make Gymnasium import the module
        return None, f"{env_id[:60]!r} is not an environment an installed package registered"
    return gym.make(gym.registry[env_id]), None

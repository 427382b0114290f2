"""The on-disk format of a dataset of solver episodes (section 6), read and written: docs/dataset-format.md.

    DIR/config.json            parameters of the generation
    DIR/records.jsonl          one JSON object per instance: index, seed, status, seconds, steps
    DIR/episodes/NNNNNN.npz    the episode of instance NNNNNN (zero-padded index), when there is one
    DIR/summary.json           solve rate, time median/p90, transitions

An episode holds the arrays of :data:`FIELDS`, T transitions each. Every file is written
atomically (a temporary file in the same directory, then a rename), so a reader never sees half a file.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swa.console import write_bytes_atomic

OBS_DIM, ACT_DIM = 720, 9
"""The widths of the paper's layout (9 cars); a dataset of another scenario has its own (``dims``)."""
FIELDS: dict[str, tuple[type, tuple[str, ...]]] = {
    "observations": (np.float32, ("obs",)),
    "actions": (np.float32, ("act",)),
    "rewards": (np.float32, ()),
    "next_observations": (np.float32, ("obs",)),
    "terminated": (np.bool_, ()),
    "truncated": (np.bool_, ()),
}
"""Each array's dtype and the widths of one transition: ``obs`` (the observation's size), ``act``
(the action's, one per car), the same in every episode of a dataset."""
RECORD_KEYS = ("index", "seed", "status", "seconds", "steps")
EPISODE_NAME = re.compile(r"^(\d{6})\.npz$")


class DatasetError(ValueError):
    """A dataset directory that does not follow the format; the message names the file."""


@dataclass(frozen=True)
class Transitions:
    """All transitions of a dataset, episodes concatenated in index order (arrays of :data:`FIELDS`)."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_observations: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    episodes: int

    def __len__(self) -> int:
        return len(self.rewards)


def episode_path(directory: str | Path, index: int) -> Path:
    return Path(directory) / "episodes" / f"{index:06d}.npz"


def check_output(path: str | Path, directory: bool = False) -> None:
    """Raise :class:`OSError` naming ``path`` now if it cannot be created: an existing part of it is a
    regular file (or, for an output directory, ``path`` itself is). Long jobs call it before they start."""
    path = Path(path)
    if directory and path.exists() and not path.is_dir():
        raise NotADirectoryError(f"{path}: exists and is not a directory (expected a directory to write in)")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise NotADirectoryError(f"{path}: cannot be created: {parent} is a file, not a directory")
            return


def atomic_write_json(path: str | Path, obj: Any) -> None:
    write_bytes_atomic(path, (json.dumps(obj, indent=2, sort_keys=True) + "\n").encode(), parents=True)


def reopen_config(out: Path, config: dict[str, Any], grows: str, refusal: str,
                  upgrade: Callable[[dict[str, Any]], dict[str, Any]] = dict) -> None:
    """Create ``out`` and write ``config`` as its ``config.json``; a directory that has one must have
    been made with the same parameters, except ``grows`` (a count a rerun may raise), else
    ``DatasetError(refusal.format(out=out, fields=...))``. ``upgrade`` rewrites an old file's
    parameters as they are written now before the comparison."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "config.json"
    if path.exists():
        try:
            old = upgrade(json.loads(path.read_text()))
        except json.JSONDecodeError as e:
            raise DatasetError(f"{path}: not JSON ({e.msg})") from None
        differ = sorted(k for k in set(old) | set(config) if k != grows and old.get(k) != config.get(k))
        if differ:
            raise DatasetError(refusal.format(out=out, fields=", ".join(differ)))
    atomic_write_json(path, config)


def episode_dims(arrays: dict[str, np.ndarray]) -> tuple[int, int] | None:
    """The (observation, action) widths of an episode's arrays, or None if they are not 2-D."""
    obs, act = arrays.get("observations"), arrays.get("actions")
    if obs is None or act is None or obs.ndim != 2 or act.ndim != 2:
        return None
    return obs.shape[1], act.shape[1]


def check_episode(arrays: dict[str, np.ndarray], where: str, dims: tuple[int, int] | None = None) -> int:
    """Raise :class:`DatasetError` unless ``arrays`` is one well-formed episode; return its length T.
    ``dims``: the (observation, action) widths it must have (those of the dataset's scenario, or of
    its other episodes); by default its own, which every array must share."""
    missing = [k for k in FIELDS if k not in arrays]
    if missing:
        raise DatasetError(f"{where}: missing arrays {', '.join(missing)}")
    length = len(arrays["rewards"])
    own = episode_dims(arrays)
    widths = dict(zip(("obs", "act"), dims or own or (OBS_DIM, ACT_DIM), strict=True))
    for name, (dtype, tail) in FIELDS.items():
        a, shape = arrays[name], (length, *(widths[w] for w in tail))
        if a.dtype != dtype or a.shape != shape:
            raise DatasetError(f"{where}: {name} is {a.dtype}{list(a.shape)}, expected "
                               f"{np.dtype(dtype)}{list(shape)}")
    if length == 0:
        raise DatasetError(f"{where}: an episode has at least one transition")
    for name in ("observations", "actions", "rewards", "next_observations"):
        if not np.isfinite(arrays[name]).all():
            raise DatasetError(f"{where}: {name} holds NaN or infinity")
    if np.abs(arrays["actions"]).max() > 1:
        raise DatasetError(f"{where}: actions must lie in [-1, 1]")
    ends = arrays["terminated"] | arrays["truncated"]
    if (arrays["terminated"] & arrays["truncated"]).any() or ends[:-1].any():
        raise DatasetError(f"{where}: only the last transition may end the episode, by terminated or truncated")
    if not np.array_equal(arrays["observations"][1:], arrays["next_observations"][:-1]):
        raise DatasetError(f"{where}: observations[t + 1] must equal next_observations[t]")
    return length


def read_episode(path: Path) -> dict[str, np.ndarray]:
    """The arrays of one episode file; :class:`DatasetError` naming the file if it cannot be read
    (truncated, empty, not a zip archive, pickled objects)."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            if not hasattr(npz, "files"):
                raise DatasetError(f"{path}: not an .npz archive of arrays (a single array)")
            return {k: npz[k] for k in npz.files}
    except FileNotFoundError:
        raise DatasetError(f"{path}: missing") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
        raise DatasetError(f"{path}: not a readable .npz ({type(e).__name__}: {e or 'empty or truncated'})") from None


def write_episode(directory: str | Path, index: int, arrays: dict[str, np.ndarray]) -> Path:
    """Check and store one episode as ``DIR/episodes/NNNNNN.npz`` (atomically)."""
    path = episode_path(directory, index)
    check_episode(arrays, str(path))
    buffer = io.BytesIO()
    np.savez(buffer, **{k: arrays[k] for k in FIELDS})
    write_bytes_atomic(path, buffer.getvalue(), parents=True)
    return path


def read_records(directory: str | Path) -> list[dict[str, Any]]:
    path = Path(directory) / "records.jsonl"
    if not path.is_file():
        raise DatasetError(f"{path}: no such file (is {directory} a dataset directory?)")
    records = []
    for line_no, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as e:
            raise DatasetError(f"{path}:{line_no}: not JSON ({e.msg})") from None
        if not isinstance(record, dict) or any(k not in record for k in RECORD_KEYS):
            raise DatasetError(f"{path}:{line_no}: a record needs the keys {', '.join(RECORD_KEYS)}")
        whole = [k for k in ("index", "seed") if not _is_int(record[k]) or record[k] < 0]
        if whole or not isinstance(record["status"], str) or not (record["steps"] is None or _is_int(record["steps"])):
            raise DatasetError(f"{path}:{line_no}: expected index and seed whole numbers >= 0, status a string, steps"
                               " a whole number or null")
        records.append(record)
    return records


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def load_dataset(directory: str | Path) -> Transitions:
    """Every episode of a dataset directory, checked and concatenated in index order."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DatasetError(f"{directory}: not a directory")
    for name in ("config.json", "summary.json"):
        try:
            json.loads((directory / name).read_text())
        except FileNotFoundError:
            raise DatasetError(f"{directory / name}: no such file (is {directory} a dataset directory?)") from None
        except json.JSONDecodeError as e:
            raise DatasetError(f"{directory / name}: not JSON ({e.msg})") from None
    records = read_records(directory)
    indices = {int(r["index"]) for r in records}
    files = sorted(p for p in (directory / "episodes").glob("*.npz"))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in FIELDS}
    lengths: dict[int, int] = {}
    dims: tuple[int, int] | None = None  # the first episode's: the others must have the same
    for path in files:
        match = EPISODE_NAME.match(path.name)
        if not match:
            raise DatasetError(f"{path}: episode files are named NNNNNN.npz (six digits)")
        if int(match.group(1)) not in indices:
            raise DatasetError(f"{path}: no record with index {int(match.group(1))} in records.jsonl")
        arrays = read_episode(path)
        lengths[int(match.group(1))] = check_episode(arrays, str(path), dims)
        dims = dims or episode_dims(arrays)
        for k in FIELDS:
            parts[k].append(arrays[k])
    if not files:
        raise DatasetError(f"{directory / 'episodes'}: no episode files")
    for record in (r for r in records if r["status"] == "solved"):
        index = int(record["index"])
        if index not in lengths:
            raise DatasetError(f"{episode_path(directory, index)}: missing (record {index} of records.jsonl is solved)")
        if lengths[index] != record["steps"]:
            raise DatasetError(f"{episode_path(directory, index)}: {lengths[index]} transitions, record {index}"
                               f" says {record['steps']}")
    return Transitions(**{k: np.concatenate(v) for k, v in parts.items()}, episodes=len(files))

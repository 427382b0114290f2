"""A dataset in one small file: its config, its records and the solver's actions (docs/dataset.md, "Packs").

An episode's observations, rewards and ends follow from its initial state and its actions (the
env is deterministic; ``learn dataset --verify`` checks exactly that), so a *pack* keeps only

    config      the dataset's config.json, as UTF-8 JSON bytes
    records     its records.jsonl, as UTF-8 bytes
    indices     int64 (E,)      the solved instances, in record order
    offsets     int64 (E + 1,)  episode e's actions are actions[offsets[e]:offsets[e + 1]]
    actions     float32 (sum T, 9)

in one compressed ``numpy`` archive (no pickled objects): about 1/150 of the directory. ``unpack``
replays every episode in the MDP (``learn.mdp.episode``, the code that made it) from its
record's reset seed (or state) and writes
the directory of docs/dataset-format.md again, refusing an episode whose replay does not succeed
in its recorded number of steps; ``learn dataset`` can then continue it.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from learn.data.dataset import episode_arrays, record_state, summarize
from learn.data.dataset_format import (
    ACT_DIM,
    DatasetError,
    atomic_write_json,
    episode_path,
    read_episode,
    read_records,
    write_episode,
)
from learn.mdp.episode import episode_from_actions
from learn.mdp.layout import resolve_layout
from swa.console import write_bytes_atomic

KEYS = ("config", "records", "indices", "offsets", "actions")


def pack(directory: str | Path, path: str | Path) -> dict[str, int]:
    """Write the pack of dataset ``directory`` to ``path`` (atomically); returns its counts."""
    directory = Path(directory)
    config = (directory / "config.json").read_bytes()
    json.loads(config)
    records = read_records(directory)
    solved = [r for r in records if r["status"] == "solved"]
    actions = [read_episode(episode_path(directory, r["index"]))["actions"] for r in solved]
    for record, acts in zip(solved, actions, strict=True):
        if len(acts) != record["steps"]:
            raise DatasetError(f"{episode_path(directory, record['index'])}: {len(acts)} actions, "
                               f"record says {record['steps']}")
    offsets = np.cumsum([0] + [len(a) for a in actions], dtype=np.int64)
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer, config=np.frombuffer(config, dtype=np.uint8),
        records=np.frombuffer("".join(json.dumps(r) + "\n" for r in records).encode(), dtype=np.uint8),
        indices=np.array([r["index"] for r in solved], dtype=np.int64), offsets=offsets,
        actions=np.concatenate(actions).astype(np.float32) if actions else np.zeros((0, ACT_DIM), np.float32))
    write_bytes_atomic(path, buffer.getvalue(), parents=True)
    return {"records": len(records), "episodes": len(solved), "transitions": int(offsets[-1])}


def unpack(path: str | Path, directory: str | Path) -> dict[str, int]:
    """Rebuild the dataset directory of pack ``path`` in ``directory`` (new or empty) by replay."""
    directory = Path(directory)
    if directory.exists() and any(directory.iterdir()):
        raise DatasetError(f"{directory}: not empty (unpack writes a new dataset directory)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in KEYS}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
        raise DatasetError(f"{path}: not a dataset pack ({type(error).__name__}: {error})") from None
    config = json.loads(arrays["config"].tobytes().decode())
    (directory / "episodes").mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(directory / "records.jsonl", arrays["records"].tobytes(), parents=True)
    records = read_records(directory)
    by_index = {r["index"]: r for r in records}
    layout = resolve_layout(config.get("scenario"))
    offsets, actions = arrays["offsets"], arrays["actions"]
    for e, index in enumerate(arrays["indices"].tolist()):
        record = by_index.get(index)
        if record is None or record["status"] != "solved":
            raise DatasetError(f"{path}: episode {index} has no solved record")
        episode = episode_from_actions(record_state(layout, record), actions[offsets[e]:offsets[e + 1]], layout)
        if not episode.success or len(episode) != record["steps"]:
            raise DatasetError(f"{path}: episode {index} does not replay to a success in {record['steps']} steps")
        write_episode(directory, index, episode_arrays(episode))
    atomic_write_json(directory / "config.json", config)
    atomic_write_json(directory / "summary.json", summarize(records, config["instances"]))
    return {"records": len(records), "episodes": len(arrays["indices"]), "transitions": int(offsets[-1])}

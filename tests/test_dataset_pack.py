"""Dataset packs (learn.data.pack): config, records and actions in one small file; unpacking replays
every episode in the env and gives back the same directory, byte for byte in its arrays."""

from __future__ import annotations

import json

import numpy as np
import pytest
from learn_data import learn

from learn.data.dataset import verify
from learn.data.dataset_format import DatasetError, episode_path, read_episode, read_records
from learn.data.pack import pack, unpack


def test_unpack_gives_back_the_dataset(tmp_path, scripted_data):
    data = scripted_data(12)
    counts = pack(data, tmp_path / "data.npz")
    records = read_records(data)
    solved = [r for r in records if r["status"] == "solved"]
    assert counts == {"records": 12, "episodes": len(solved), "transitions": sum(r["steps"] for r in solved)}
    assert 0 < len(solved) < 12  # full throttle succeeds on some states only: both kinds of record
    assert (tmp_path / "data.npz").stat().st_size * 20 < sum(episode_path(data, r["index"]).stat().st_size
                                                              for r in solved)
    assert unpack(tmp_path / "data.npz", tmp_path / "again") == counts
    assert read_records(tmp_path / "again") == records
    config = json.loads((data / "config.json").read_text())
    assert json.loads((tmp_path / "again" / "config.json").read_text()) == config
    for r in solved:
        a, b = read_episode(episode_path(data, r["index"])), read_episode(episode_path(tmp_path / "again", r["index"]))
        assert all(np.array_equal(a[k], b[k]) for k in a), r["index"]
    assert verify(tmp_path / "again")["problems"] == []
    assert json.loads((tmp_path / "again" / "summary.json").read_text())["solved"] == len(solved)


def test_a_pack_whose_actions_do_not_succeed_is_refused(tmp_path, scripted_data):
    data = scripted_data(12)
    pack(data, tmp_path / "data.npz")
    with np.load(tmp_path / "data.npz") as archive:
        arrays = {k: archive[k] for k in archive.files}
    arrays["actions"][arrays["offsets"][0]:arrays["offsets"][1]] = -1.0  # the first episode brakes throughout
    np.savez_compressed(tmp_path / "bad.npz", **arrays)
    with pytest.raises(DatasetError, match="does not replay to a success"):
        unpack(tmp_path / "bad.npz", tmp_path / "again")


def test_pack_and_unpack_on_the_command_line(tmp_path, capsys, scripted_data):
    data = scripted_data(6)
    rc, out, _ = learn(capsys, "dataset", "--pack", str(data), "--out", str(tmp_path / "p.npz"))
    assert rc == 0 and json.loads(out)["records"] == 6
    rc, out, _ = learn(capsys, "dataset", "--unpack", str(tmp_path / "p.npz"), "--out", str(tmp_path / "u"))
    assert rc == 0 and json.loads(out)["records"] == 6
    rc, _, err = learn(capsys, "dataset", "--unpack", str(tmp_path / "p.npz"), "--out", str(tmp_path / "u"))
    assert rc == 2 and "not empty" in err
    rc, _, err = learn(capsys, "dataset", "--pack", str(data))
    assert rc == 2 and "--out" in err
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    rc, _, err = learn(capsys, "dataset", "--unpack", str(tmp_path / "junk.npz"), "--out", str(tmp_path / "v"))
    assert rc == 2 and "not a dataset pack" in err

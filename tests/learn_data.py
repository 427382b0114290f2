"""Small real datasets for the learning tests: full-throttle episodes of LayeredTraffic-v0 (learn.data.scripted)."""

from __future__ import annotations

from pathlib import Path

from learn.algo.config import Config
from learn.data.scripted import write_scripted_dataset

TINY = dict(hidden=(32, 32), batch_size=32, eval_interval=60, eval_episodes=6, checkpoint_interval=10_000,
            buffer_size=5_000)
"""Config fields of the tests: tiny networks, frequent evaluations."""


def scripted_dataset(directory: Path, instances: int = 30) -> Path:
    write_scripted_dataset(directory, instances, seed=0)
    return directory


def tiny_config(**changes) -> Config:
    return Config(**(TINY | changes))


def learn(capsys, *argv) -> tuple[int, str, str]:
    """``learn ARGV``: exit code, stdout, stderr (usage errors included; never a traceback)."""
    from learn import cli

    try:
        rc = cli.main(list(argv))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err

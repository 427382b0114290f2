"""The ``learn`` command line: env description, render, random rollouts, bad input, no torch for them."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from PIL import Image

from learn.cli import main


def test_env_json(capsys):
    assert main(["env", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["observation"]["size"] == 720 and len(info["observation"]["pieces"]) == 24
    # max_acceleration = max_deceleration = 1/2 per time unit, time_step 1: +-1/2 per step
    assert info["action"]["speed_change_per_step"] == [-0.5, 0.5] and info["params"]["episode_steps"] == 85
    assert (info["params"]["time_step"], info["params"]["max_speed"]) == (1, 2.25)


def test_render_and_rollout(tmp_path, capsys):
    out = tmp_path / "state.png"
    assert main(["render", "--seed", "2", "-o", str(out)]) == 0
    assert Image.open(out).size == (640, 440)
    assert main(["rollout", "--episodes", "20", "--num-envs", "8"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["episodes"] >= 20 and result["success_rate"] + result["collision_rate"] <= 1


def test_bad_input_exits_2(tmp_path, capsys):
    assert main(["--scenario", str(tmp_path / "missing.yaml"), "env"]) == 2
    assert "learn env: error:" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        main(["rollout", "--episodes", "0"])
    assert usage.value.code == 2 and "expected a whole number of at least 1" in capsys.readouterr().err


NO_TORCH = """
import sys
from learn.cli import main
assert main(["env", "--json"]) == 0
for argv in (["env", "--help"], ["--help"], ["rollout", "--help"]):
    try:
        main(argv)
    except SystemExit as exit_:
        assert exit_.code == 0
assert main(["render", "-o", sys.argv[1]]) == 0
assert main(["rollout", "--episodes", "2", "--num-envs", "2"]) == 0
print(sorted(name for name in ("torch", "ray", "z3") if name in sys.modules))
"""


def test_env_render_rollout_and_help_import_no_torch(tmp_path):
    """learn.cli imports only the module of the command it runs: these commands start without torch."""
    done = subprocess.run([sys.executable, "-c", NO_TORCH, str(tmp_path / "state.png")], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "[]" and "usage: learn env" in done.stdout

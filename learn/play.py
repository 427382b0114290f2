"""One episode of a trained policy, drawn by the env's render(), as a GIF or an HTML page (``learn play
RUN/|POLICY.npz --seed S -o episode.gif|html [--shield]``, learn/cli/play.py).

The episode starts from ``reset(seed=S)`` and follows the deterministic policy of a run directory or of
an exported .npz, through the runtime shield (``learn.mdp.shield``) with ``--shield``. Each frame is the env's
render(): a title with the step and the time, a legend of the paths, cars closer than the security
distance ringed in red and COLLISION in the title on a collision. A ``.gif`` is an
animation (4 frames per second, the env's ``render_fps``); an ``.html`` file is a self-contained page
with the same animation embedded and the outcome written under it.
"""

from __future__ import annotations

import base64
import html
import io

import gymnasium as gym
import numpy as np
from PIL import Image

import learn  # noqa: F401  (registers LayeredTraffic-v0)
from learn.mdp.rollout import rollout
from learn.mdp.wrappers import wrapped


def play_episode(act, seed: int, scenario: str | None = None, shield: bool = False, features: bool = False
                 ) -> tuple[list[np.ndarray], dict]:
    """Frames (initial state, then after every step) and the outcome of one episode of ``act``
    (observation -> action), through :class:`learn.mdp.shield.Shield` if ``shield`` (``features``:
    the observations with the per-car features, as the policy was trained; :mod:`learn.mdp.wrappers`)."""
    env = wrapped(gym.make("LayeredTraffic-v0", scenario=scenario, render_mode="rgb_array"), features, shield)
    obs, info = env.reset(seed=seed)
    frames, total, steps, overrides = [env.render()], 0.0, 0, 0
    for t in rollout(env, act, obs, info):
        frames.append(env.render())
        total, steps = total + t.reward, steps + 1
        overrides += int(t.next_info["shield"].overridden) if shield else 0
    info = t.next_info
    outcome = "success" if info["success"] else "collision" if info["collision"] else "time limit"
    return frames, {"seed": seed, "outcome": outcome, "return": total, "steps": steps,
                    "fps": env.metadata["render_fps"], "shield_overrides": overrides if shield else None}


def gif_bytes(frames: list[np.ndarray], fps: int) -> bytes:
    images = [Image.fromarray(f) for f in frames]
    data = io.BytesIO()
    images[0].save(data, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return data.getvalue()


def html_page(gif: bytes, title: str, caption: str) -> bytes:
    src = "data:image/gif;base64," + base64.b64encode(gif).decode()
    return (f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title></head>\n"
            f"<body style='font-family: sans-serif'>\n<h1>{html.escape(title)}</h1>\n"
            f"<img src='{src}' alt='episode'>\n<p>{html.escape(caption)}</p>\n</body></html>\n").encode()

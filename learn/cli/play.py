"""``learn play RUN/|POLICY.npz --seed S -o episode.gif|html [--shield]``: one episode of a trained policy,
drawn by the env's render() (the episode and the files: ``learn.play``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from learn.algo.policy import PolicyError
from learn.algo.policy_loader import load_policy
from learn.data.dataset_format import check_output
from learn.play import gif_bytes, html_page, play_episode
from swa.cli_arguments import seed_number
from swa.console import write_bytes_atomic


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", help="a run directory written by `learn train` or a policy .npz of `learn export`")
    p.add_argument("--seed", type=seed_number, default=0, help="reset seed of the episode")
    p.add_argument("--shield", action="store_true", help="play through the runtime safety shield (docs/shield.md)")
    p.add_argument("-o", "--output", required=True, help="episode.gif or episode.html")


def run(args: argparse.Namespace) -> int:
    output = Path(args.output)
    if output.suffix.lower() not in (".gif", ".html"):
        print(f"learn play: error: {output}: the output must end in .gif or .html", file=sys.stderr)
        return 2
    try:
        check_output(output)
        act, info = load_policy(Path(args.run), args.scenario)
    except (PolicyError, OSError) as e:
        print(f"learn play: error: {e}", file=sys.stderr)
        return 2
    frames, outcome = play_episode(act, args.seed, info["scenario"], args.shield, info["features"])
    gif = gif_bytes(frames, outcome["fps"])
    shielded = f" with the shield ({outcome['shield_overrides']} decisions replaced)" if args.shield else ""
    caption = (f"{info['algo'] or 'policy'} (seed {info['seed']}) from reset(seed={args.seed}){shielded}: "
               f"{outcome['outcome']} after {outcome['steps']} steps, return {outcome['return']:.1f}")
    write_bytes_atomic(output, gif if output.suffix.lower() == ".gif" else html_page(gif, str(args.run), caption),
                       parents=True)
    print(f"wrote {output}: {caption}")
    return 0

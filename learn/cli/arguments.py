"""Argument types of the ``learn`` commands that the shared kit (``swa.console``) does not hold."""

from __future__ import annotations

import argparse

from learn.data.workers import RAY_CONNECT_SECONDS, ray_endpoint

RAY_HELP = (f"local (a new local instance), auto, HOST:PORT or ray://HOST:PORT; an address where nothing answers"
            f" within {RAY_CONNECT_SECONDS:g} s is refused")
"""The help text of ``--ray`` after the command's own words."""


def ray_address(text: str) -> str:
    """An argparse type: a Ray address of the form :func:`learn.data.workers.ray_endpoint` takes."""
    try:
        ray_endpoint(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text

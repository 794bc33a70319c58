"""``coopid replay``: runs in meshcat (transitional: the parser lives in coopid.replay)."""

from __future__ import annotations

from typing import Any

__all__ = ["add_parser"]


def add_parser(subparsers: Any):
    """Register ``coopid replay``."""
    from ..replay import add_replay_parser

    return add_replay_parser(subparsers)

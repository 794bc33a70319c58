"""``coopid plot``: the figures of a saved run (transitional: the parser lives in coopid.plots)."""

from __future__ import annotations

from typing import Any

__all__ = ["add_parser"]


def add_parser(subparsers: Any):
    """Register ``coopid plot``."""
    from ..plots import add_plot_parser

    return add_plot_parser(subparsers)

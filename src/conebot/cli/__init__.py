"""The ``conebot`` command line (see :mod:`conebot.cli.main`); one module per command family."""

from conebot.cli.main import build_parser, main

__all__ = ["build_parser", "main"]

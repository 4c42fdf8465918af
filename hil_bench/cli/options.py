"""The options several sub-commands share, and the type of the sub-command table."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from typing import TypeAlias

    #: what ``ArgumentParser.add_subparsers`` returns: each module adds its parsers to it
    Subcommands: TypeAlias = argparse._SubParsersAction[argparse.ArgumentParser]

__all__ = ["add_set_option"]


def add_set_option(parser: argparse.ArgumentParser, help_text: str) -> None:
    """``--set FIELD=VALUE``, repeatable: a scenario field override."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help=help_text,
    )


def add_executor_option(parser: argparse.ArgumentParser) -> None:
    """``--executor local[:N] | dask-local:N | dask://HOST:PORT`` (docs/scaling.md)."""
    parser.add_argument(
        "--executor",
        metavar="SPEC",
        help="where the runs go: local[:N] (a process pool, the default), dask-local:N "
        "(a Dask LocalCluster) or dask://HOST:PORT (a Dask scheduler); docs/scaling.md",
    )

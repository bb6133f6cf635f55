"""One way for every command-line entry point to stop on bad input: a red line, exit code 2.

Kept apart from ``cli.py`` so that the sub-applications (``study``, ``rft``), which ``cli.py``
imports while it is itself being imported, can share it without an import cycle.
"""

from __future__ import annotations

from typing import NoReturn

import typer


def fail(exc: Exception) -> NoReturn:
    """Print ``exc`` as a one-line error on stderr and exit with status 2 (a usage error)."""
    from rich.console import Console
    from rich.markup import escape

    Console(stderr=True).print(
        f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True
    )
    raise typer.Exit(2)

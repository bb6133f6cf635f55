"""``python -m graindrag`` runs the command line."""

from .cli import app

app()

"""Writing a benchmark's committed result: a Markdown report headed by the command that made it,
and the same figures as JSON beside it (``REPORT.json``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def write_report(path: Path, title: str, text: str, figures: dict) -> None:
    """``path`` (Markdown) and ``path.with_suffix('.json')``; both name the command line that ran."""
    from topics.files import atomic_write_text  # an interrupted run leaves the previous result whole

    command = " ".join([f"benchmarks/{Path(sys.argv[0]).name}"] + sys.argv[1:])
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, f"# {title}\n\n`.venv/bin/python {command}`\n\n{text.rstrip()}\n")
    atomic_write_text(path.with_suffix(".json"), json.dumps({"command": command, **figures}, indent=1))

"""Writing a benchmark's committed result: a Markdown report headed by the command that made it,
and the same figures as JSON beside it (``REPORT.json``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def write_report(path: Path, title: str, text: str, figures: dict) -> None:
    """``path`` (Markdown) and ``path.with_suffix('.json')``; both name the command line that ran."""
    command = " ".join([f"benchmarks/{Path(sys.argv[0]).name}"] + sys.argv[1:])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# {title}\n\n`.venv/bin/python {command}`\n\n{text.rstrip()}\n")
    path.with_suffix(".json").write_text(json.dumps({"command": command, **figures}, indent=1))

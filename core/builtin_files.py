"""Files given as "a built-in name or a path": taxonomies (``*.tree``) and protocols (``*.protocol``).

A spec names a built-in file of the package (``topics/<folder>/<file>``, per dataset) or else
a file on disk. An unknown name that is no file either is a ``ConfigError`` listing the
built-ins of the dataset; a file that cannot be read, or that was written for another dataset,
is the family's own error naming the path.
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from topics.errors import ConfigError

T = TypeVar("T")
"""What a family parses to: a taxonomy or a protocol (anything with a ``dataset`` attribute)."""


@dataclass(frozen=True)
class BuiltinFiles:
    """One family of files: ``kind`` ("taxonomy") names it in messages, ``noun`` ("tree") its
    built-ins; ``builtins`` maps (dataset, name) to a file of the package folder ``folder``;
    ``error`` is raised for unreadable or mismatched files; ``ignore_case`` folds names to lower case."""

    kind: str
    noun: str
    folder: str
    builtins: dict[tuple[str, str], str]
    error: type[Exception]
    ignore_case: bool = False

    def load(self, spec: str | Path, dataset: str, parse: Callable[[str, str, str], T]) -> T:
        """``parse(text, source, name)`` of the built-in ``spec`` of ``dataset`` (source "built-in
        DATASET NAME") or of the file ``spec`` (source its path, name its stem)."""
        name = str(spec).lower() if self.ignore_case else str(spec)
        if (dataset, name) in self.builtins:
            resource = importlib.resources.files("topics") / self.folder / self.builtins[dataset, name]
            return parse(resource.read_text(encoding="utf-8"), f"built-in {dataset} {name}", name)
        path = Path(spec)
        if not path.is_file():
            names = ", ".join(known for ds, known in self.builtins if ds == dataset)
            raise ConfigError(f"{self.kind} {str(spec)!r} is neither a built-in {dataset} {self.noun} ({names}) nor a file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise self.error(f"{path}: cannot read {self.kind} file ({exc})") from None
        loaded = parse(text, str(path), path.stem)
        if loaded.dataset != dataset:
            raise self.error(f"{path}: {self.kind} is for dataset {loaded.dataset!r}, but the run uses {dataset!r}")
        return loaded

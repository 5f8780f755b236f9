"""Package discovery for the wheel; everything else is in pyproject.toml.

The import roots are folders of other names (``core/`` is ``topics``, ``data/`` is ``topics.data``,
... see ``[tool.setuptools.package-dir]``), which pyproject's ``packages.find`` cannot express. So
the package list is computed here: every root, plus every package (folder with ``__init__.py``)
found below it, so a new subpackage cannot be left out of the wheel.
"""

import tomllib
from pathlib import Path

from setuptools import find_packages, setup

HERE = Path(__file__).resolve().parent


def discover_packages() -> list[str]:
    roots: dict[str, str] = tomllib.loads((HERE / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    packages = set(roots)
    for name, folder in roots.items():
        packages.update(f"{name}.{sub}" for sub in find_packages(where=str(HERE / folder)))
    return sorted(packages)


setup(packages=discover_packages())

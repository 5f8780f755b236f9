"""The wheel holds every module of the source tree, no other module, and each one imports from
the installed wheel (not from the repository)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# the layout the README describes; pyproject may add roots, but may not drop one of these
KNOWN_ROOTS = {"topics": "core", "topics.data": "data", "topics.trainer": "trainer", "topics.export": "export", "topics.runtime": "runtime"}
PACKAGE_DATA = {"topics/taxonomies/cityscapes_h6.tree", "topics/protocols/cityscapes_14-1.protocol"}


def package_roots() -> dict[str, Path]:
    roots = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]
    assert KNOWN_ROOTS.items() <= roots.items()
    return {name: REPO / folder for name, folder in roots.items()}


def source_modules() -> dict[str, str]:
    """Every .py file under the roots, by the wheel path it must have (a file below two roots
    belongs to the deeper one)."""
    roots = package_roots()
    modules = {}
    for name, folder in roots.items():
        for path in folder.rglob("*.py"):
            owner = max((n for n, f in roots.items() if path.is_relative_to(f)), key=lambda n: len(roots[n].parts))
            if owner == name:
                modules["/".join([*name.split("."), *path.relative_to(folder).parts])] = str(path.relative_to(REPO))
    return modules


def module_name(wheel_path: str) -> str:
    parts = wheel_path.removesuffix(".py").split("/")
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def test_module_names_follow_the_package_dir_mapping():
    assert module_name("topics/trainer/methods/__init__.py") == "topics.trainer.methods"
    modules = source_modules()
    assert modules["topics/__init__.py"] == "core/__init__.py"
    assert modules["topics/trainer/methods/plop.py"] == "trainer/methods/plop.py"
    assert modules["topics/runtime/cli.py"] == "runtime/cli.py"


@pytest.mark.slow
def test_the_wheel_holds_exactly_the_source_modules_and_the_package_data(built_wheel):
    names = set(zipfile.ZipFile(built_wheel).namelist())
    in_wheel = {n for n in names if n.endswith(".py")}
    expected = source_modules()
    assert not set(expected) - in_wheel, f"left out of the wheel: {sorted(expected[m] for m in set(expected) - in_wheel)}"
    assert not in_wheel - set(expected), f"in the wheel but not in the source tree: {sorted(in_wheel - set(expected))}"
    assert PACKAGE_DATA <= names


IMPORT_ALL = textwrap.dedent("""
    import importlib, json, sys
    target, repo, names = sys.argv[1], sys.argv[2], sys.argv[3:]
    # the editable install's finder would serve the repository: only the wheel may answer
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in getattr(f, "__module__", "") + repr(f)]
    # the repository's folders go, the venv (which may live inside it) stays: torch, onnx, ... come from there
    sys.path[:] = [target] + [p for p in sys.path if p and (p.startswith(sys.prefix) or not p.startswith(repo))]
    report = {}
    for name in names:
        try:
            report[name] = str(importlib.import_module(name).__file__)
        except Exception as exc:
            report[name] = f"{type(exc).__name__}: {exc}"
    print(json.dumps(report))
""")


@pytest.mark.slow
def test_every_module_imports_from_the_installed_wheel(built_wheel, tmp_path):
    target = tmp_path / "site"
    install = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--disable-pip-version-check",
                              "--target", str(target), str(built_wheel)], capture_output=True, text=True, timeout=600)
    assert install.returncode == 0, install.stderr[-3000:]
    names = sorted(module_name(m) for m in source_modules())
    result = subprocess.run([sys.executable, "-c", IMPORT_ALL, str(target), str(REPO), *names],
                            capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    failed = {name: where for name, where in report.items() if not where.startswith(str(target))}
    assert not failed, f"not imported from the wheel: {failed}"
    assert len(report) == len(names) > 50

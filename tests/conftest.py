"""Shared fixtures: tiny datasets in the exact on-disk formats, written here independently of the
toolkit's own writers (so a format mistake in the writer cannot hide the same mistake in a reader)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from topics.label_tables import MAPILLARY_V2_LABELS


def cityscapes_label(height: int, width: int, seed: int) -> np.ndarray:
    """A label map with sky on top, road at the bottom, a car box, and some ignored ids."""
    rng = np.random.default_rng(seed)
    label = np.full((height, width), 23, np.uint8)
    label[height // 2 :] = 7
    label[height // 2 :, : width // 6] = 8
    y, x = rng.integers(height // 2, height - 4), rng.integers(0, width - 8)
    label[y : y + 4, x : x + 8] = 26
    label[-2:, :] = 1  # ego vehicle
    label[0, 0] = 0
    return label


def write_cityscapes_sample(root: Path, split: str, city: str, seq: int, label: np.ndarray, extras: bool = True) -> str:
    base = f"{city}_{seq:06d}_000019"
    img_dir, gt_dir = root / "leftImg8bit" / split / city, root / "gtFine" / split / city
    img_dir.mkdir(parents=True, exist_ok=True)
    gt_dir.mkdir(parents=True, exist_ok=True)
    rgb = np.stack([label * 3, label * 5, label * 7], axis=-1).astype(np.uint8)
    Image.fromarray(rgb).save(img_dir / f"{base}_leftImg8bit.png")
    Image.fromarray(label).save(gt_dir / f"{base}_gtFine_labelIds.png")
    if extras:  # what else a real download holds
        Image.fromarray(np.dstack([rgb, np.full(label.shape, 255, np.uint8)])).save(gt_dir / f"{base}_gtFine_color.png")
        Image.fromarray((label.astype(np.uint16) * 1000)).save(gt_dir / f"{base}_gtFine_instanceIds.png")
        (gt_dir / f"{base}_gtFine_polygons.json").write_text(json.dumps({"imgHeight": label.shape[0], "imgWidth": label.shape[1], "objects": []}))
        Image.fromarray(np.zeros_like(label)).save(gt_dir / f"{base}_gtFine_labelTrainIds.png")
    return base


@pytest.fixture
def cityscapes_writer():
    """(write_cityscapes_sample, cityscapes_label) for tests that add samples."""
    return write_cityscapes_sample, cityscapes_label


@pytest.fixture
def cityscapes_root(tmp_path: Path) -> Path:
    """3 train images in 2 cities, 2 val images, a test split whose labels hold only void ids."""
    root = tmp_path / "cityscapes"
    for i, city in enumerate(["aachen", "aachen", "bremen"]):
        write_cityscapes_sample(root, "train", city, i, cityscapes_label(32, 64, i))
    for i in range(2):
        write_cityscapes_sample(root, "val", "frankfurt", i, cityscapes_label(32, 64, 10 + i))
    write_cityscapes_sample(root, "test", "berlin", 0, np.full((32, 64), 1, np.uint8))
    return root


def write_mapillary_config(root: Path) -> None:
    labels = [{"name": l.name, "readable": l.readable, "color": list(l.color), "instances": l.has_instances, "evaluate": l.evaluated}
              for l in MAPILLARY_V2_LABELS]
    (root / "config_v2.0.json").write_text(json.dumps({"labels": labels, "version": "2.0", "mapping": "mvd20"}))


def write_mapillary_sample(root: Path, split_dir: str, key: str, label: np.ndarray) -> None:
    (root / split_dir / "images").mkdir(parents=True, exist_ok=True)
    (root / split_dir / "v2.0" / "labels").mkdir(parents=True, exist_ok=True)
    rgb = np.stack([label, label, label], axis=-1).astype(np.uint8)
    Image.fromarray(rgb).save(root / split_dir / "images" / f"{key}.jpg", quality=95)
    png = Image.fromarray(label)
    png.putpalette([c for l in MAPILLARY_V2_LABELS for c in l.color])
    png.save(root / split_dir / "v2.0" / "labels" / f"{key}.png")


@pytest.fixture
def mapillary_root(tmp_path: Path) -> Path:
    """2 training and 1 validation image; lane markings (35, 36) share one colour."""
    root = tmp_path / "mapillary"
    root.mkdir()
    write_mapillary_config(root)
    label = np.full((24, 40), 61, np.uint8)
    label[12:] = 21
    label[20:, :10] = 35
    label[20:, 30:] = 36
    label[0, 0] = 123
    write_mapillary_sample(root, "training", "a" * 22, label)
    write_mapillary_sample(root, "training", "b" * 22, label[::-1].copy())
    write_mapillary_sample(root, "validation", "c" * 22, label)
    return root


@pytest.fixture(scope="session")
def tiny_synthetic(tmp_path_factory) -> Path:
    """A small synthetic Cityscapes-format dataset in which every 14-1 class appears in training."""
    from topics.data.synthetic import SyntheticConfig, generate_synthetic

    out = tmp_path_factory.mktemp("tiny") / "data"
    return generate_synthetic(out, SyntheticConfig(train=80, val=12, height=64, width=128, seed=1), workers=2)


TINY_TRAINING = {
    "model": {"width": 8, "aspp_channels": 16, "embed_dim": 8, "aspp_rates": [1, 2, 3]},
    "schedule": {"epochs_base": 1, "epochs_incremental": 1, "batch_size": 4, "crop": [32, 64], "eval_batch_size": 6, "threads": 1},
}


@pytest.fixture
def tiny_config():
    """make(**overrides) -> a RunConfig small enough for a test to train several steps in seconds,
    built as the command line builds it (``build_run_config``: the method's defaults, then TINY_TRAINING)."""
    from topics.trainer.run_config import build_run_config

    def make(**overrides):
        return build_run_config(TINY_TRAINING, overrides)

    return make


@pytest.fixture(scope="session")
def tiny_run(tiny_synthetic, tmp_path_factory) -> Path:
    """A run folder with steps 0 and 1 of 14-1 trained on the tiny dataset."""
    from topics.trainer.run_config import build_run_config
    from topics.trainer.step_loop import train_run

    run = tmp_path_factory.mktemp("run") / "tiny"
    train_run(build_run_config(TINY_TRAINING), tiny_synthetic, run, 0, 1)
    return run


@pytest.fixture(scope="session")
def tiny_onnx(tiny_run, tiny_synthetic, tmp_path_factory) -> Path:
    """The tiny run's step-1 checkpoint exported with dynamic shapes."""
    from topics.export.exporter import ExportConfig, export_checkpoint

    out = tmp_path_factory.mktemp("onnx") / "tiny.onnx"
    export_checkpoint(tiny_run / "step1.pt", out, ExportConfig(parity_images=2), tiny_synthetic)
    return out


REPO = Path(__file__).resolve().parents[1]
# what a clean checkout lacks (.gitignore); build/ above all: a stale build/lib would put deleted modules in the wheel
NOT_IN_A_CHECKOUT = (".git", ".venv", "runs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis", ".ruff_cache")


@pytest.fixture(scope="session")
def built_wheel(tmp_path_factory) -> Path:
    """The project's wheel, built offline (the venv's setuptools) from a copy of the working tree
    without build outputs."""
    import shutil
    import subprocess
    import sys

    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(*NOT_IN_A_CHECKOUT))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--no-build-isolation", "--quiet",
                            "--disable-pip-version-check", "-w", str(base / "dist")], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-3000:]
    wheels = list((base / "dist").glob("topics-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def _toml(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return json.dumps(value) if isinstance(value, (str, bool)) else repr(value)


@pytest.fixture
def tiny_preset(tmp_path):
    """make(**sections) -> a preset TOML file: TINY_TRAINING with the given sections merged in."""

    def make(name: str = "tiny.toml", **sections) -> Path:
        merged = {key: dict(value) for key, value in TINY_TRAINING.items()}
        for section, values in sections.items():
            merged.setdefault(section, {}).update(values)
        lines = []
        for section, values in merged.items():
            lines.append(f"[{section}]")
            lines += [f"{key} = {_toml(value)}" for key, value in values.items()]
        path = tmp_path / name
        path.write_text("\n".join(lines) + "\n")
        return path

    return make


@pytest.fixture
def run_cli(capsys):
    """run_cli(app, argv) -> (exit code, stdout, stderr) of an in-process command."""
    from topics.cli import run_app

    def run(app, argv):
        code = run_app(app, [str(a) for a in argv])
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run

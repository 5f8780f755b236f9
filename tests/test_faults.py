"""SIGKILL at awkward moments: every file left behind is complete and valid, or absent, and a
rerun resumes or redoes the work."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import onnx
import pytest

from topics.trainer.checkpoint import Checkpoint


def python(script: str, *args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script), *args], capture_output=True, text=True, timeout=timeout)


def killed_while_writing(module: str, function: str) -> str:
    """A prelude that replaces ``module.function`` by one that writes half a file, then SIGKILLs."""
    return textwrap.dedent(f"""
    import os, signal, sys
    import {module} as target
    original = target.{function}

    def half_then_die(obj, path, *args, **kwargs):
        original(obj, path, *args, **kwargs)
        data = open(path, "rb").read()
        open(path, "wb").write(data[: len(data) // 2])
        os.kill(os.getpid(), signal.SIGKILL)

    target.{function} = half_then_die
    """)


TRAIN = """
import sys
from topics.cli import run_app
from topics.trainer.cli import train_app
sys.exit(run_app(train_app, sys.argv[1:]))
"""


def train_args(data: Path, run: Path, preset: Path, steps: str = "0:0") -> list[str]:
    return ["--data", str(data), "--out", str(run), "--config", str(preset), "--steps", steps]


def no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.rglob(".*") if ".tmp" in p.name]


@pytest.mark.slow
def test_kill_mid_epoch_then_rerun_resumes_from_the_epoch_checkpoint(tiny_synthetic, tiny_preset, tmp_path):
    preset = tiny_preset(schedule={"epochs_base": 3})
    run = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-c", TRAIN, *train_args(tiny_synthetic, run, preset)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while not (run / "step0.partial.pt").exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    time.sleep(0.2)  # into the next epoch
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert not (run / "step0.pt").exists()
    partial = Checkpoint.load(run / "step0.partial.pt")  # complete and valid
    assert not partial.complete and partial.epoch >= 1
    result = python(TRAIN, *train_args(tiny_synthetic, run, preset))
    assert result.returncode == 0, result.stderr
    assert Checkpoint.load(run / "step0.pt").complete
    assert not (run / "step0.partial.pt").exists() and no_temporaries(run)


@pytest.mark.slow
def test_kill_during_a_checkpoint_write_leaves_no_half_file(tiny_synthetic, tiny_preset, tmp_path):
    preset = tiny_preset()
    run = tmp_path / "run"
    result = python(killed_while_writing("torch", "save") + TRAIN, *train_args(tiny_synthetic, run, preset))
    assert result.returncode == -signal.SIGKILL
    assert not [p for p in run.glob("*.pt") if not p.name.startswith(".")], "only the hidden temporary was half-written"
    assert not no_temporaries(run)
    result = python(TRAIN, *train_args(tiny_synthetic, run, preset))
    assert result.returncode == 0, result.stderr
    assert Checkpoint.load(run / "step0.pt").complete and no_temporaries(run)


EXPORT = """
import sys
from topics.cli import run_app
from topics.export.cli import app
sys.exit(run_app(app, sys.argv[1:]))
"""


@pytest.mark.slow
def test_kill_during_export_leaves_no_onnx_and_a_rerun_writes_it(tiny_run, tmp_path):
    out = tmp_path / "m.onnx"
    args = [str(tiny_run / "step0.pt"), "-o", str(out), "--parity-images", "1", "--static", "64x128"]  # static: 4x faster to trace
    result = python(killed_while_writing("onnx", "save_model") + EXPORT, *args)
    assert result.returncode == -signal.SIGKILL
    assert not out.exists()
    result = python(EXPORT, *args)
    assert result.returncode == 0, result.stderr
    onnx.checker.check_model(onnx.load(str(out)))
    assert no_temporaries(tmp_path)


SYNTHETIC = """
import sys
from topics.cli import run_app
from topics.data.cli import app
sys.exit(run_app(app, sys.argv[1:]))
"""


def test_kill_during_generation_keeps_the_old_dataset(tmp_path):
    out = tmp_path / "data"
    small = ["synthetic", "--out", str(out), "--train", "4", "--val", "1", "--height", "32", "--width", "64", "--workers", "1"]
    assert python(SYNTHETIC, *small).returncode == 0
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    big = ["synthetic", "--out", str(out), "--train", "4000", "--val", "0", "--height", "256", "--width", "512", "--workers", "1", "--overwrite"]
    process = subprocess.Popen([sys.executable, "-c", SYNTHETIC, *big], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not list(tmp_path.glob(".data.partial-*/leftImg8bit")) and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before, "the old dataset is untouched"
    assert python(SYNTHETIC, *small, "--overwrite", "--seed", "3").returncode == 0
    assert [p.name for p in tmp_path.iterdir()] == ["data"], "the next run clears the killed run's staging folder"

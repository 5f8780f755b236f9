"""A plain ``pip install .`` is the runtime alone: no torch, onnx or onnxscript, and the runtime
commands work there on an exported model; training commands say which extra they need."""

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a fresh venv and a pip install


@pytest.fixture(scope="module")
def runtime_venv(tmp_path_factory, built_wheel) -> Path:
    """A fresh venv with the plain install: the project's wheel (what ``pip install .`` builds, here
    without the repository's build outputs) and its runtime dependencies."""
    venv = tmp_path_factory.mktemp("runtime-only") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    install = subprocess.run([str(venv / "bin" / "pip"), "install", "--quiet", "--disable-pip-version-check", str(built_wheel)],
                             capture_output=True, text=True, timeout=900)
    assert install.returncode == 0, install.stderr[-3000:]
    return venv


def run(venv: Path, tool: str, *args) -> subprocess.CompletedProcess:
    return subprocess.run([str(venv / "bin" / tool), *map(str, args)], capture_output=True, text=True, timeout=300)


def test_the_plain_install_has_no_torch_onnx_or_onnxscript(runtime_venv):
    for package in ("torch", "onnx", "onnxscript"):
        probe = run(runtime_venv, "python", "-c", f"import {package}")
        assert probe.returncode != 0 and "ModuleNotFoundError" in probe.stderr, package
    assert run(runtime_venv, "python", "-c", "import onnxruntime, cv2, numpy, topics.runtime").returncode == 0


def test_infer_and_bench_run_on_an_exported_model_without_torch(runtime_venv, tiny_onnx, tiny_synthetic, tmp_path):
    images = tiny_synthetic / "leftImg8bit" / "val"
    out = tmp_path / "predictions"
    result = run(runtime_venv, "topics-infer", images, "--recursive", "--model", tiny_onnx, "--out", out)
    assert result.returncode == 0, result.stderr
    assert list(out.rglob("*.png")), "masks were written"
    bench = run(runtime_venv, "topics-bench", tiny_onnx, "--runs", "3", "--size", "64x128", "--json", tmp_path / "bench.json")
    assert bench.returncode == 0, bench.stderr
    assert (tmp_path / "bench.json").is_file()


def test_topics_eval_scores_an_onnx_model_without_torch(runtime_venv, tiny_onnx, tiny_synthetic, tmp_path):
    result = run(runtime_venv, "topics-eval", tiny_onnx, "--data", tiny_synthetic, "--json", tmp_path / "metrics.json")
    assert result.returncode == 0, result.stderr
    assert "mIoU all" in result.stdout and (tmp_path / "metrics.json").is_file()


def test_training_commands_name_the_extra_they_need(runtime_venv, tiny_synthetic, tmp_path):
    result = run(runtime_venv, "topics-train", "--data", tiny_synthetic, "--out", tmp_path / "run")
    assert result.returncode != 0
    assert result.stderr.strip().splitlines() == [
        "error: topics-train needs torch, which the runtime-only install leaves out; install the training extra: pip install 'topics[train]'"
    ]
    assert not (tmp_path / "run").exists()

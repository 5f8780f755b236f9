"""topics-infer and topics-bench: torch-free, mixed folders, path safety, JSON schemas, bad models."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from topics.runtime.cli import bench_app, infer_app


@pytest.fixture
def mixed_folder(tmp_path):
    folder = tmp_path / "images"
    folder.mkdir()
    rng = np.random.default_rng(0)
    cv2.imwrite(str(folder / "street.png"), rng.integers(0, 255, (64, 128, 3), dtype=np.uint8))
    cv2.imwrite(str(folder / "wide.jpg"), rng.integers(0, 255, (50, 170, 3), dtype=np.uint8))
    cv2.imwrite(str(folder / "gray.png"), rng.integers(0, 255, (40, 60), dtype=np.uint8))
    cv2.imwrite(str(folder / "alpha.png"), rng.integers(0, 255, (45, 90, 4), dtype=np.uint8))
    cv2.imwrite(str(folder / "deep.png"), rng.integers(0, 65535, (30, 40, 3), dtype=np.uint16))
    cv2.imwrite(str(folder / "dot.png"), rng.integers(0, 255, (1, 1, 3), dtype=np.uint8))
    (folder / "broken.png").write_bytes((folder / "street.png").read_bytes()[:200])
    (folder / "notes.txt").write_text("not an image")
    return folder


def test_mixed_folder_segments_the_images_and_lists_what_it_skipped(tiny_onnx, mixed_folder, tmp_path, run_cli):
    out = tmp_path / "out"
    code, stdout, err = run_cli(infer_app, [str(mixed_folder), "--model", str(tiny_onnx), "--out", str(out)])
    assert code == 4, "a skipped file makes the exit code say so"
    assert "1 of 7 inputs could not be read" in err
    assert err.count("broken.png") == 1, "each skipped file is reported once"
    assert "notes.txt" not in err and "1 files without an image or video extension ignored" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(r["file"] for r in summary["images"]) == ["alpha.png", "deep.png", "dot.png", "gray.png", "street.png", "wide.jpg"]
    assert [s["file"] for s in summary["skipped"]] == ["broken.png"]
    assert [Path(p).name for p in summary["ignored"]] == ["notes.txt"]
    for record in summary["images"]:
        assert set(record) == {"file", "outputs", "size", "latency_ms", "stages_ms", "classes", "mean_confidence", "fallback_share"}
        assert set(record["stages_ms"]) == {"preprocess", "inference", "postprocess"}
        assert record["latency_ms"] == pytest.approx(sum(record["stages_ms"].values()))
        labels = cv2.imread(str(out / record["outputs"]["labels"]), cv2.IMREAD_UNCHANGED)
        assert list(labels.shape) == record["size"], "predictions come back at the original size"
        assert set(np.unique(labels)) <= {0, 7, 8, 11, 12, 13, 17, 19, 20, 21, 22, 23, 24, 25, 26, 27}
        assert abs(sum(record["classes"].values()) - 1.0) < 1e-6
        assert 0 <= record["fallback_share"] <= 1 and 0 < record["mean_confidence"] <= 1
        assert cv2.imread(str(out / record["outputs"]["overlay"])).shape[:2] == labels.shape
    wide = next(r for r in summary["images"] if r["file"] == "wide.jpg")
    assert wide["size"] == [50, 170]
    assert next(r for r in summary["images"] if r["file"] == "dot.png")["size"] == [1, 1], "a 1x1 image is scaled up and back"
    assert set(summary["latency_ms"]) >= {"p50", "p90", "p99", "count"} and summary["latency_ms"]["count"] == 6


def test_output_names_cannot_escape_the_output_folder(tiny_onnx, tmp_path, run_cli):
    folder = tmp_path / "in"
    folder.mkdir()
    image = np.zeros((32, 64, 3), np.uint8)
    names = [b"..hidden.png", b"a b$c.png", b"\xff\xfe.png", b"x.png", b"x.jpg"]
    for name in names:
        ok, data = cv2.imencode(".png", image)
        with open(os.path.join(os.fsencode(folder), name), "wb") as handle:
            handle.write(data.tobytes())
    out = tmp_path / "out"
    code, _, err = run_cli(infer_app, [str(folder), "--model", str(tiny_onnx), "--out", str(out)])
    assert code == 0, err
    written = sorted(p.name for p in out.iterdir())
    assert all(p.resolve().parent == out.resolve() for p in out.iterdir())
    stems = sorted({n.rsplit("_", 1)[0] for n in written if n != "summary.json"})
    assert stems == ["__", "a_b_c", "hidden", "x", "x-2"]
    assert not any(n.startswith(".") for n in written)
    assert len([n for n in written if n.endswith("_labels.png")]) == 5


def test_runtime_runs_where_torch_cannot_be_imported(tiny_onnx, tmp_path):
    script = f"""
import sys
sys.modules["torch"] = None  # any `import torch` now raises ImportError
import numpy as np, cv2
from topics.cli import run_app
from topics.runtime.cli import infer_app
cv2.imwrite({str(tmp_path / 'a.png')!r}, np.zeros((40, 80, 3), np.uint8))
code = run_app(infer_app, [{str(tmp_path / 'a.png')!r}, "--model", {str(tiny_onnx)!r}, "--out", {str(tmp_path / 'out')!r}])
loaded = [m for m in sys.modules if m.startswith(("topics.trainer", "topics.export", "torch"))]
print("code", code, "loaded", [m for m in loaded if sys.modules[m] is not None])
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "code 0 loaded []" in result.stdout
    assert (tmp_path / "out" / "a_labels.png").is_file()


def test_bench_reports_phases_percentiles_and_a_stage_breakdown(tiny_onnx, tmp_path, run_cli):
    code, stdout, err = run_cli(bench_app, [str(tiny_onnx), "--runs", "3", "--warmup", "1", "--size", "64x128", "--profile-runs", "2",
                                            "--json", str(tmp_path / "b.json")])
    assert code == 0, err
    written = json.loads((tmp_path / "b.json").read_text())
    assert set(written["environment"]) >= {"onnxruntime", "cpu", "physical_cores"}
    (report,) = written["models"]
    assert set(report) >= {"session_ms", "first_run_ms", "steady_ms", "throughput_images_per_s", "profile", "size_mb", "memory_mb"}
    assert report["size_mb"] == pytest.approx(tiny_onnx.stat().st_size / 2**20)
    assert set(report["steady_ms"]) >= {"p50", "p90", "p99"}
    stages = report["profile"]["per_stage_ms"]
    assert set(stages) >= {"backbone", "decoder", "head", "hierarchy", "output"} and stages["backbone"] > 0
    assert "Conv" in report["profile"]["per_op_type_ms"]
    assert "upsample + argmax" in stdout and "p99" in stdout


def foreign_model(path: Path) -> None:
    node = helper.make_node("Identity", ["x"], ["y"])
    graph = helper.make_graph([node], "g", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 10
    onnx.save(model, str(path))


def test_models_that_are_not_ours_or_broken_are_refused(tiny_onnx, tmp_path, run_cli):
    (tmp_path / "img.png").write_bytes(cv2.imencode(".png", np.zeros((8, 8, 3), np.uint8))[1].tobytes())
    (tmp_path / "text.onnx").write_text("hello")
    foreign_model(tmp_path / "foreign.onnx")
    broken = onnx.load(str(tiny_onnx))
    next(p for p in broken.metadata_props if p.key == "topics.classes").value = "[{'index': 0"  # a Python literal, not JSON
    onnx.save(broken, str(tmp_path / "broken.onnx"))
    cases = [("text.onnx", "not a readable ONNX model"), ("foreign.onnx", "not a topics model"),
             ("broken.onnx", "'topics.classes' is not valid JSON"), ("missing.onnx", "no such model file")]
    for name, message in cases:
        code, _, err = run_cli(infer_app, [str(tmp_path / "img.png"), "--model", str(tmp_path / name), "--out", str(tmp_path / "o")])
        assert code == 2 and message in err and err.count("\n") == 1, (name, err)
        code, _, err = run_cli(bench_app, [str(tmp_path / name)])
        assert code == 2 and message in err, (name, err)

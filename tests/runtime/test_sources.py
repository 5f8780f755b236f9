"""topics-infer's inputs and rough edges: several paths and globs, mirrored folders, Unicode
names, videos and streams, exit codes, option validation, --version on every tool."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from topics.runtime import Segmenter
from topics.runtime.cli import bench_app, infer_app


def write_image(path: Path, height=32, width=64, seed=0) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, data = cv2.imencode(path.suffix, np.random.default_rng(seed).integers(0, 255, (height, width, 3), dtype=np.uint8))
    data.tofile(path)


def write_video(path: Path, count: int = 7, size=(64, 128)) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, (size[1], size[0]))
    rng = np.random.default_rng(3)
    for _ in range(count):
        writer.write(rng.integers(0, 255, (*size, 3), dtype=np.uint8))
    writer.release()


def test_several_paths_and_a_quoted_glob(tiny_onnx, tmp_path, run_cli):
    for name in ("a1.png", "a2.png", "b.jpg"):
        write_image(tmp_path / "in" / name)
    write_image(tmp_path / "single.png")
    out = tmp_path / "out"
    code, _, err = run_cli(infer_app, [str(tmp_path / "in" / "a*.png"), str(tmp_path / "single.png"), "--model", str(tiny_onnx), "--out", str(out)])
    assert code == 0, err
    assert sorted(p.name for p in out.glob("*_labels.png")) == ["a1_labels.png", "a2_labels.png", "single_labels.png"]


def test_recursive_mirrors_the_folder_tree_and_keeps_unicode_names(tiny_onnx, tmp_path, run_cli):
    for name in ("a/x.png", "b/x.png", "b/deeper/wide_ünï.png", "日本/道路.png"):
        write_image(tmp_path / "in" / name)
    out = tmp_path / "out"
    code, _, err = run_cli(infer_app, [str(tmp_path / "in"), "--recursive", "--model", str(tiny_onnx), "--out", str(out)])
    assert code == 0, err
    labels = sorted(str(p.relative_to(out)) for p in out.rglob("*_labels.png"))
    assert labels == ["a/x_labels.png", "b/deeper/wide_ünï_labels.png", "b/x_labels.png", "日本/道路_labels.png"]
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert {r["file"]: r["outputs"]["labels"] for r in summary["images"]}["b/deeper/wide_ünï.png"] == "b/deeper/wide_ünï_labels.png"


def test_a_video_gives_an_overlay_video_and_per_frame_results(tiny_onnx, tmp_path, run_cli):
    video = tmp_path / "drive.mp4"
    write_video(video, count=7)
    out = tmp_path / "out"
    code, stdout, err = run_cli(infer_app, [str(video), "--every", "2", "--model", str(tiny_onnx), "--out", str(out)])
    assert code == 0, err
    assert "4 video frames" in stdout
    summary = json.loads((out / "summary.json").read_text())
    (record,) = summary["videos"]
    assert [f["frame"] for f in record["frames"]] == [0, 2, 4, 6]
    assert record["fps"] == pytest.approx(5.0)
    assert all((out / f["outputs"]["labels"]).is_file() for f in record["frames"])
    written = cv2.VideoCapture(str(out / record["outputs"]["video"]))
    frames = 0
    while written.read()[0]:
        frames += 1
    assert frames == 4
    assert summary["latency_ms"]["count"] == 4


def test_stream_yields_every_nth_frame_with_its_latency(tiny_onnx, tmp_path):
    video = tmp_path / "drive.mp4"
    write_video(video, count=5)
    segmenter = Segmenter(tiny_onnx, threads=1)
    seen = [(index, result.labels.shape, result.seconds > 0) for index, result in segmenter.stream(video, every=2, limit=2)]
    assert seen == [(0, (64, 128), True), (2, (64, 128), True)]


def test_a_corrupt_png_is_skipped_once_without_a_library_line(tiny_onnx, tmp_path, capfd):
    write_image(tmp_path / "in" / "good.png")
    data = bytearray((tmp_path / "in" / "good.png").read_bytes())
    data[len(data) // 2] ^= 0xFF  # a CRC error inside the image data
    (tmp_path / "in" / "bad.png").write_bytes(bytes(data))
    tool = Path(sys.executable).parent / "topics-infer"
    result = subprocess.run([str(tool), str(tmp_path / "in"), "--model", str(tiny_onnx), "--out", str(tmp_path / "out")],
                            capture_output=True, text=True)
    assert result.returncode == 4
    assert "libpng" not in result.stderr
    assert result.stderr.count("bad.png") == 1


def test_nothing_segmented_is_exit_code_2(tiny_onnx, tmp_path, run_cli):
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    code, _, err = run_cli(infer_app, [str(tmp_path / "in"), "--model", str(tiny_onnx), "--out", str(tmp_path / "out")])
    assert code == 2 and "none of the 1 inputs could be read" in err
    (tmp_path / "only-text").mkdir()
    (tmp_path / "only-text" / "notes.txt").write_text("x")
    code, _, err = run_cli(infer_app, [str(tmp_path / "only-text"), "--model", str(tiny_onnx), "--out", str(tmp_path / "out2")])
    assert code == 2 and "no image or video among the inputs (1 other files ignored)" in err


@pytest.mark.parametrize("argv, message", [
    (["--size", "0x0"], "both sides must be in 32..8192"),
    (["--size", "8x8"], "both sides must be in 32..8192"),
    (["--threads", "-1"], "--threads must be >= 0"),
])
def test_bench_options_are_validated(tiny_onnx, run_cli, argv, message):
    code, _, err = run_cli(bench_app, [str(tiny_onnx), "--runs", "1", *argv])
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_threads_zero_means_all_physical_cores(tiny_onnx, tmp_path, run_cli):
    from topics.threads import physical_cores

    write_image(tmp_path / "x.png")
    code, _, err = run_cli(infer_app, [str(tmp_path / "x.png"), "--threads", "0", "--model", str(tiny_onnx), "--out", str(tmp_path / "out")])
    assert code == 0, err
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["threads"] == physical_cores()


def test_out_pointing_at_a_file_is_one_clear_error(tiny_onnx, tmp_path, run_cli):
    write_image(tmp_path / "x.png")
    (tmp_path / "taken").write_text("keep me")
    code, _, err = run_cli(infer_app, [str(tmp_path / "x.png"), "--model", str(tiny_onnx), "--out", str(tmp_path / "taken")])
    assert code == 2 and "is a file; give a folder" in err
    assert (tmp_path / "taken").read_text() == "keep me"


@pytest.mark.parametrize("tool", ["topics-data", "topics-train", "topics-eval", "topics-export", "topics-infer", "topics-bench"])
def test_every_tool_has_version(tool):
    result = subprocess.run([str(Path(sys.executable).parent / tool), "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("topics "), result.stderr

"""The bad-input matrix: every command, every kind of bad input -> exit code 2 (``ExitCode.USAGE``,
the README's code for bad usage, configuration or input), one line on stderr that names the
culprit, no traceback, and no partial output."""

from __future__ import annotations

import json
import shutil
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import cv2
import numpy as np
import onnx
import pytest
import torch
from PIL import Image

from topics.cli import run_app
from topics.data.cli import app as data_app
from topics.errors import ExitCode
from topics.export.cli import app as export_app
from topics.runtime.cli import bench_app, infer_app
from topics.trainer.cli import eval_app, train_app


def png_header_only(width: int, height: int) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b"")


class Payload:
    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


@dataclass
class Env:
    tmp: Path
    data: Path
    run: Path
    onnx: Path
    make_preset: Callable[[], Path]

    def copy_data(self) -> Path:
        target = self.tmp / "data"
        if not target.exists():
            shutil.copytree(self.data, target)
        return target

    def first_label(self, data: Path, split: str = "train") -> Path:
        return sorted((data / "gtFine" / split).glob("*/*_labelIds.png"))[0]

    def first_image(self, data: Path, split: str = "train") -> Path:
        return sorted((data / "leftImg8bit" / split).glob("*/*_leftImg8bit.png"))[0]

    def preset(self) -> Path:
        return self.make_preset()

    def train(self, data: Path, *extra: str) -> list[str]:
        return ["--data", str(data), "--out", str(self.tmp / "run"), "--config", str(self.preset()), *extra]


# --- builders: each returns the argv and the outputs that must not exist afterwards ------------
def data_missing(e):
    return ["stats", str(e.tmp / "nowhere")], []


def data_empty(e):
    (e.tmp / "empty").mkdir()
    return ["stats", str(e.tmp / "empty")], []


def image_without_label(e):
    data = e.copy_data()
    e.first_label(data).unlink()
    return ["stats", str(data)], []


def label_without_image(e):
    data = e.copy_data()
    e.first_image(data).unlink()
    return ["stats", str(data)], []


def zero_byte_label(e):
    data = e.copy_data()
    e.first_label(data).write_bytes(b"")
    return ["stats", str(data)], []


def truncated_label(e):
    data = e.copy_data()
    label = e.first_label(data)
    label.write_bytes(label.read_bytes()[:60])
    return ["stats", str(data)], []


def zero_byte_image(e):
    data = e.copy_data()
    e.first_image(data).write_bytes(b"")
    return ["stats", str(data)], []


def mislabelled_image(e):
    data = e.copy_data()
    e.first_image(data).write_text("a text file with a .png name")
    return ["stats", str(data)], []


def sixteen_bit_label(e):
    data = e.copy_data()
    label = e.first_label(data)
    cv2.imwrite(str(label), np.full((64, 128), 7, np.uint16))
    return ["stats", str(data)], []


def colour_label(e):
    data = e.copy_data()
    cv2.imwrite(str(e.first_label(data)), np.zeros((64, 128, 3), np.uint8))
    return ["stats", str(data)], []


def unknown_label_id(e):
    data = e.copy_data()
    label = e.first_label(data)
    ids = np.array(Image.open(label))
    ids[0, 0] = 200
    Image.fromarray(ids).save(label)
    return ["stats", str(data)], []


def huge_image(e):
    data = e.copy_data()
    e.first_image(data).write_bytes(png_header_only(20000, 20000))
    return ["stats", str(data)], []


def synthetic_bad_format(e):
    return ["synthetic", "--out", str(e.tmp / "s"), "--format", "kitti"], [e.tmp / "s"]


def synthetic_zero_images(e):
    return ["synthetic", "--out", str(e.tmp / "s"), "--train", "0"], [e.tmp / "s"]


def synthetic_existing(e):
    (e.tmp / "s").mkdir()
    (e.tmp / "s" / "keep.txt").write_text("mine")
    return ["synthetic", "--out", str(e.tmp / "s"), "--train", "2", "--val", "1", "--height", "32", "--width", "64"], []


def taxonomy_cycle(e):
    path = e.tmp / "cycle.tree"
    path.write_text("dataset: cityscapes\nvoid - 0\na b\nb a\nroad a 7\n")
    return e.train(e.data, "--taxonomy", str(path)), [e.tmp / "run" / "step0.pt"]


def taxonomy_duplicate(e):
    path = e.tmp / "dup.tree"
    path.write_text("dataset: cityscapes\nvoid - 0\nroad - 7\nroad - 8\n")
    return e.train(e.data, "--taxonomy", str(path)), [e.tmp / "run" / "step0.pt"]


def taxonomy_not_utf8(e):
    path = e.tmp / "latin.tree"
    path.write_bytes(b"dataset: cityscapes\nvoid - 0\nstra\xdfe - 7\n")
    return e.train(e.data, "--taxonomy", str(path)), [e.tmp / "run" / "step0.pt"]


def protocol_unknown_class(e):
    path = e.tmp / "p.protocol"
    path.write_text("name: p\ndataset: cityscapes\nsetting: background\ntask: void road\ntask: hovercraft\n")
    return e.train(e.data, "--protocol", str(path)), [e.tmp / "run" / "step0.pt"]


def protocol_other_dataset(e):
    path = e.tmp / "m.protocol"
    path.write_text("name: m\ndataset: mapillary\nsetting: background\ntask: void\n")
    return e.train(e.data, "--protocol", str(path)), [e.tmp / "run" / "step0.pt"]


def steps_malformed(e):
    return e.train(e.data, "--steps", "first:last"), [e.tmp / "run"]


def preset_unknown_key(e):
    path = e.tmp / "bad.toml"
    path.write_text("[schedule]\nepochz = 3\n")
    return ["--data", str(e.data), "--out", str(e.tmp / "run"), "--config", str(path)], [e.tmp / "run"]


def data_lacks_step_class(e):
    path = e.tmp / "p.protocol"
    data = e.copy_data()
    for label in data.glob("gtFine/train/*/*_labelIds.png"):
        ids = np.array(Image.open(label))
        ids[ids == 13] = 7
        Image.fromarray(ids).save(label)
    path.write_text("name: p\ndataset: cityscapes\nsetting: background\ntask: void road sky\ntask: fence\n")
    return e.train(data, "--protocol", str(path)), [e.tmp / "run" / "step0.pt"]


def checkpoint_truncated(e):
    shutil.copy(e.run / "step0.pt", e.tmp / "c.pt")
    (e.tmp / "c.pt").write_bytes((e.tmp / "c.pt").read_bytes()[:5000])
    return [str(e.tmp / "c.pt"), "--data", str(e.data)], []


def checkpoint_pickle_code(e):
    torch.save({"kind": "topics-checkpoint", "model": Payload(str(e.tmp / "pwned"))}, e.tmp / "evil.pt")
    return [str(e.tmp / "evil.pt"), "--data", str(e.data)], [e.tmp / "pwned"]


def checkpoint_wrong_kind(e):
    torch.save({"state_dict": {"w": torch.zeros(2)}}, e.tmp / "other.pt")
    return [str(e.tmp / "other.pt"), "--data", str(e.data)], []


def checkpoint_text(e):
    (e.tmp / "notes.pt").write_text("not a checkpoint")
    return [str(e.tmp / "notes.pt"), "--data", str(e.data)], []


def export_missing_dir(e):
    return [str(e.run / "step0.pt"), "-o", str(e.tmp / "no" / "m.onnx")], [e.tmp / "no"]


def export_int8_without_calib(e):
    return [str(e.run / "step0.pt"), "-o", str(e.tmp / "m.onnx"), "--int8"], [e.tmp / "m.onnx"]


def export_int8_gate_without_labels(e):
    folder = e.tmp / "street"
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), np.zeros((32, 64, 3), np.uint8))
    return [str(e.run / "step0.pt"), "-o", str(e.tmp / "m.onnx"), "--int8", "--calib", str(folder)], [e.tmp / "m.onnx"]


def export_not_onnx_suffix(e):
    return [str(e.run / "step0.pt"), "-o", str(e.tmp / "m.bin")], [e.tmp / "m.bin"]


def export_unwritable_dir(e):
    return [str(e.run / "step0.pt"), "-o", "/proc/topics-m.onnx"], []


def export_checkpoint_pickle(e):
    torch.save({"kind": "topics-checkpoint", "model": Payload(str(e.tmp / "pwned"))}, e.tmp / "evil.pt")
    return [str(e.tmp / "evil.pt"), "-o", str(e.tmp / "m.onnx")], [e.tmp / "pwned", e.tmp / "m.onnx"]


def infer_model_not_onnx(e):
    (e.tmp / "m.onnx").write_text("hello")
    return [str(e.first_image(e.data, "val")), "--model", str(e.tmp / "m.onnx"), "--out", str(e.tmp / "out")], [e.tmp / "out"]


def infer_foreign_model(e):
    node = onnx.helper.make_node("Identity", ["x"], ["y"])
    graph = onnx.helper.make_graph([node], "g", [onnx.helper.make_tensor_value_info("x", onnx.TensorProto.FLOAT, [1])],
                                   [onnx.helper.make_tensor_value_info("y", onnx.TensorProto.FLOAT, [1])])
    model = onnx.helper.make_model(graph, opset_imports=[onnx.helper.make_opsetid("", 18)])
    model.ir_version = 10
    onnx.save(model, str(e.tmp / "foreign.onnx"))
    return [str(e.first_image(e.data, "val")), "--model", str(e.tmp / "foreign.onnx"), "--out", str(e.tmp / "out")], [e.tmp / "out"]


def infer_broken_metadata(e):
    model = onnx.load(str(e.onnx))
    next(p for p in model.metadata_props if p.key == "topics.nodes").value = "{not json"
    onnx.save(model, str(e.tmp / "broken.onnx"))
    return [str(e.first_image(e.data, "val")), "--model", str(e.tmp / "broken.onnx"), "--out", str(e.tmp / "out")], [e.tmp / "out"]


def infer_missing_images(e):
    return [str(e.tmp / "nope"), "--model", str(e.onnx), "--out", str(e.tmp / "out")], [e.tmp / "out"]


def infer_only_unreadable(e):
    folder = e.tmp / "in"
    folder.mkdir()
    (folder / "zero.png").write_bytes(b"")
    (folder / "huge.png").write_bytes(png_header_only(20000, 20000))
    (folder / "readme.md").write_text("# not an image")
    return [str(folder), "--model", str(e.onnx), "--out", str(e.tmp / "out")], [e.tmp / "out" / "zero_labels.png"]


def bench_bad_size(e):
    return [str(e.onnx), "--size", "wide"], []


def bench_missing_model(e):
    return [str(e.tmp / "missing.onnx")], []


CASES: dict[str, tuple[object, Callable, str]] = {
    "data: missing folder": (data_app, data_missing, "data directory does not exist"),
    "data: empty folder": (data_app, data_empty, "missing leftImg8bit/train/"),
    "data: image without label": (data_app, image_without_label, "image has no label file"),
    "data: label without image": (data_app, label_without_image, "label file has no image"),
    "data: 0-byte label": (data_app, zero_byte_label, "file is empty (0 bytes)"),
    "data: truncated label": (data_app, truncated_label, "_gtFine_labelIds.png"),
    "data: 0-byte image": (data_app, zero_byte_image, "file is empty (0 bytes)"),
    "data: mislabelled image": (data_app, mislabelled_image, "not a readable image"),
    "data: 16-bit label": (data_app, sixteen_bit_label, "expected an 8-bit single-channel or palette PNG"),
    "data: colour label": (data_app, colour_label, "expected an 8-bit single-channel or palette PNG"),
    "data: unknown label id": (data_app, unknown_label_id, "label id 200 is not a cityscapes label id"),
    "data: 20000x20000 image": (data_app, huge_image, "too large to decode safely"),
    "synthetic: bad format": (data_app, synthetic_bad_format, "--format must be cityscapes or mapillary"),
    "synthetic: zero images": (data_app, synthetic_zero_images, "train must be between 1"),
    "synthetic: existing folder": (data_app, synthetic_existing, "already exists and is not empty"),
    "train: taxonomy with a cycle": (train_app, taxonomy_cycle, "cycle.tree:3: node 'a' is on a cycle"),
    "train: taxonomy with a duplicate": (train_app, taxonomy_duplicate, "duplicate node name 'road'"),
    "train: taxonomy not UTF-8": (train_app, taxonomy_not_utf8, "latin.tree: cannot read taxonomy file"),
    "train: protocol with unknown class": (train_app, protocol_unknown_class, "'hovercraft', which taxonomy"),
    "train: protocol of another dataset": (train_app, protocol_other_dataset, "protocol is for dataset 'mapillary'"),
    "train: malformed --steps": (train_app, steps_malformed, "--steps must look like A:B"),
    "train: unknown preset key": (train_app, preset_unknown_key, "unknown setting 'epochz'"),
    "train: data lacks a step's class": (train_app, data_lacks_step_class, "contains class 'fence'"),
    "eval: truncated checkpoint": (eval_app, checkpoint_truncated, "c.pt: not a readable checkpoint"),
    "eval: pickle carrying code": (eval_app, checkpoint_pickle_code, "refused to load"),
    "eval: checkpoint of another kind": (eval_app, checkpoint_wrong_kind, "not a topics checkpoint"),
    "eval: text file as checkpoint": (eval_app, checkpoint_text, "notes.pt: not a readable checkpoint"),
    "export: missing output folder": (export_app, export_missing_dir, "output directory does not exist"),
    "export: --int8 without --calib": (export_app, export_int8_without_calib, "--int8 needs calibration images"),
    "export: --int8 gate without labelled images": (export_app, export_int8_gate_without_labels, "or --max-miou-drop inf"),
    "export: output not .onnx": (export_app, export_not_onnx_suffix, "must end in .onnx"),
    "export: unwritable folder": (export_app, export_unwritable_dir, "not writable"),
    "export: pickle carrying code": (export_app, export_checkpoint_pickle, "refused to load"),
    "infer: model is not ONNX": (infer_app, infer_model_not_onnx, "m.onnx: not a readable ONNX model"),
    "infer: ONNX model not ours": (infer_app, infer_foreign_model, "not a topics model"),
    "infer: broken metadata": (infer_app, infer_broken_metadata, "'topics.nodes' is not valid JSON"),
    "infer: missing input": (infer_app, infer_missing_images, "no such image, video or folder"),
    "infer: only unreadable files": (infer_app, infer_only_unreadable, "none of the 2 inputs could be read"),
    "bench: malformed --size": (bench_app, bench_bad_size, "--size must look like HxW"),
    "bench: missing model": (bench_app, bench_missing_model, "no such model file"),
}
# Every case is bad input: exit 2. "infer: only unreadable files" is 2 as well, not 4 (PARTIAL): the
# README gives 2 to topics-infer when nothing could be segmented and 4 when only some inputs were
# skipped (test_json_reports_of_skipped_files_name_each_file).
EXPECTED_EXIT = {case: ExitCode.USAGE for case in CASES}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_exits_with_code_2_and_one_line_naming_the_culprit(case, tiny_synthetic, tiny_run, tiny_onnx, tiny_preset, tmp_path, capsys):
    app, build, message = CASES[case]
    argv, must_not_exist = build(Env(tmp_path, tiny_synthetic, tiny_run, tiny_onnx, tiny_preset))
    code = run_app(app, argv)
    captured = capsys.readouterr()
    error_lines = [line for line in captured.err.splitlines() if line.startswith("error: ")]
    assert code == EXPECTED_EXIT[case], captured.err
    assert len(error_lines) == 1 and message in error_lines[0], captured.err
    assert "Traceback" not in captured.err + captured.out
    for path in must_not_exist:
        assert not path.exists(), f"{path} was left behind"
    if case == "synthetic: existing folder":
        assert (tmp_path / "s" / "keep.txt").read_text() == "mine", "nothing already written is lost"


def test_the_matrix_has_at_least_thirty_cases():
    assert len(CASES) >= 30
    assert {app for app, _, _ in CASES.values()} == {data_app, train_app, eval_app, export_app, infer_app, bench_app}


def test_readme_lists_every_case_with_its_exit_code():
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    missing = [case for case in CASES if case not in readme]
    assert not missing, f"README 'Errors' section lacks: {missing}"
    documented = {}  # case -> the exit column of the README's matrix table
    for line in readme.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if line.startswith("| ") and len(cells) >= 3:
            documented[cells[0]] = cells[1]
    assert {case: documented.get(case) for case in CASES} == {case: str(int(code)) for case, code in EXPECTED_EXIT.items()}


def test_json_reports_of_skipped_files_name_each_file(tiny_onnx, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "zero.png").write_bytes(b"")
    cv2.imwrite(str(folder / "ok.png"), np.zeros((32, 64, 3), np.uint8))
    code = run_app(infer_app, [str(folder), "--model", str(tiny_onnx), "--out", str(tmp_path / "out")])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert code == 4 and [s["file"] for s in summary["skipped"]] == ["zero.png"]
    assert [r["file"] for r in summary["images"]] == ["ok.png"]

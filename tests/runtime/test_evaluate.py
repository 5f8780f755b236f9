"""topics-eval on an exported model: the runtime scores what ships, like the checkpoint it came from."""

import json

import pytest

from topics.trainer.cli import eval_app


def test_an_onnx_model_is_scored_like_its_checkpoint(tiny_run, tiny_onnx, tiny_synthetic, tmp_path, run_cli):
    code, out, err = run_cli(eval_app, [str(tiny_onnx), "--data", str(tiny_synthetic), "--json", str(tmp_path / "onnx.json")])
    assert code == 0, err
    assert "onnxruntime" in out and "mIoU novel" in out
    code, _, err = run_cli(eval_app, [str(tiny_run / "step1.pt"), "--data", str(tiny_synthetic), "--json", str(tmp_path / "ckpt.json")])
    assert code == 0, err
    onnx, checkpoint = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("onnx", "ckpt"))
    assert onnx["iou"].keys() == checkpoint["iou"].keys() and onnx["images"] == checkpoint["images"]
    # one decision: the trainer scores candidates at the output stride and upsamples, as the graph does
    for name, value in checkpoint["iou"].items():
        if value is not None:
            assert onnx["iou"][name] == pytest.approx(value, abs=0.1), name
    assert onnx["miou_all"] == pytest.approx(checkpoint["miou_all"], abs=0.1)


def test_bench_compares_models_on_latency_and_miou(tiny_onnx, tiny_synthetic, tmp_path, run_cli):
    from topics.runtime.cli import bench_app

    copy = tmp_path / "copy.onnx"
    copy.write_bytes(tiny_onnx.read_bytes())
    code, out, err = run_cli(bench_app, [str(tiny_onnx), str(copy), "--runs", "2", "--warmup", "0", "--profile-runs", "0",
                                         "--size", "64x128", "--data", str(tiny_synthetic), "--json", str(tmp_path / "b.json")])
    assert code == 0, err
    table = out.split("\n\n")[-1].splitlines()
    assert "mIoU all" in table[0] and len(table) == 3
    reports = json.loads((tmp_path / "b.json").read_text())["models"]
    assert [r["model"] for r in reports] == [str(tiny_onnx), str(copy)]
    assert reports[0]["metrics"]["miou_all"] == reports[1]["metrics"]["miou_all"], "the same model scores the same"

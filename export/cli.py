"""``topics-export CKPT -o model.onnx``: standard-op ONNX with the hyperbolic head folded."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from topics.cli import make_app, parse_size, run_app, version_option

app = make_app("Export a checkpoint to ONNX (standard ops only), gated on parity with PyTorch.")


@app.command()
def export(
    checkpoint: Path = typer.Argument(..., help="A step checkpoint (RUN/step{t}.pt)."),
    output: Path = typer.Option(..., "-o", "--output", help="The .onnx file to write (single file)."),
    static: Optional[str] = typer.Option(None, help="Fixed input size HxW (for OpenCV DNN and other static runtimes)."),
    data: Optional[Path] = typer.Option(None, help="Dataset whose val images feed the parity gate (default: synthetic scenes)."),
    threshold: float = typer.Option(0.5, help="Path probability a node needs in the hierarchy map."),
    parity_images: int = typer.Option(4, help="Images in the parity gate."),
    int8: bool = typer.Option(False, "--int8", help="Also write MODEL.int8.onnx: static QDQ quantisation (needs --calib)."),
    calib: Optional[Path] = typer.Option(None, help="Folder of calibration images (or a dataset) for --int8."),
    calib_images: int = typer.Option(32, help="Calibration images used for --int8."),
    max_miou_drop: float = typer.Option(1.0, help="--int8 writes the copy only if its val mIoU is at most this many pp below FP32 (inf: no gate)."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Write the export report as JSON."),
    version: bool = version_option(),
) -> None:
    """Export, check parity against PyTorch, and write the model (and its INT8 copy)."""
    from topics.errors import ConfigError
    from topics.export.exporter import ExportConfig, check_output_path, export_checkpoint
    from topics.files import atomic_write_text

    if int8 and calib is None:
        raise ConfigError("--int8 needs calibration images: pass --calib DIR")
    if int8:  # checked before the minutes of export
        from topics.export.quantize import QuantConfig, evaluation_data

        quant = QuantConfig(calibration_images=calib_images, max_miou_drop=max_miou_drop)
        evaluation_data(data, calib, quant)
    check_output_path(output)
    config = ExportConfig(static_size=parse_size(static, "--static") if static else None, hierarchy_threshold=threshold, parity_images=parity_images)
    _, parity = export_checkpoint(checkpoint, output, config, data)
    report = {"output": str(output), "parity": parity.to_dict()}
    typer.echo(f"wrote {output}: {parity.summary()}")
    if int8:
        from topics.export.quantize import quantize_model

        int8_path = output.with_suffix(".int8.onnx")
        report["int8"] = quantize_model(output, int8_path, calib, quant, data)
        typer.echo(f"wrote {int8_path}: {report['int8']['summary']}")
    if json_path:
        atomic_write_text(json_path, json.dumps(report, indent=1))


def main() -> None:
    raise SystemExit(run_app(app, prog_name="topics-export"))

import json

import pytest

from topics.cli import run_app
from topics.data.cli import app


def run(argv, capsys):
    code = run_app(app, argv, prog_name="topics-data")
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_synthetic_then_stats_writes_report_and_json(tmp_path, capsys):
    code, out, _ = run(["synthetic", "--out", str(tmp_path / "d"), "--train", "10", "--val", "4", "--height", "64",
                        "--width", "128", "--workers", "1"], capsys)
    assert code == 0 and "wrote 10 train + 4 val images" in out
    code, out, _ = run(["stats", str(tmp_path / "d"), "--json", str(tmp_path / "s.json"), "--workers", "1"], capsys)
    assert code == 0
    assert "colour-only classifier" in out and "road" in out
    report = json.loads((tmp_path / "s.json").read_text())
    assert report["dataset"] == "cityscapes"
    assert set(report["splits"]) == {"train", "val"}
    assert report["splits"]["train"]["classes"]["road"]["images"] == 10
    assert 0 <= report["colour_probe"]["leaf"]["miou"] <= 1


def test_stats_detects_the_mapillary_layout(tmp_path, capsys):
    run(["synthetic", "--out", str(tmp_path / "m"), "--train", "6", "--val", "2", "--height", "64", "--width", "128",
         "--format", "mapillary", "--workers", "1"], capsys)
    code, out, _ = run(["stats", str(tmp_path / "m"), "--workers", "1"], capsys)
    assert code == 0 and out.startswith("mapillary dataset")
    assert "construction--flat--road" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["stats", "/nonexistent/data"], "data directory does not exist"),
        (["synthetic", "--out", "OUT", "--format", "kitti"], "--format must be cityscapes or mapillary"),
        (["synthetic", "--out", "OUT", "--train", "0"], "train must be between 1"),
        (["synthetic", "--out", "OUT", "--train", "many"], "Invalid value for '--train'"),
        (["synthetic"], "Missing option '--out'"),
    ],
)
def test_bad_input_gives_one_line_error_and_exit_2(argv, message, tmp_path, capsys):
    argv = [a.replace("OUT", str(tmp_path / "o")) for a in argv]
    code, out, err = run(argv, capsys)
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "Traceback" not in err + out


def test_stats_on_a_folder_with_an_orphan_label_names_the_file(tmp_path, capsys):
    run(["synthetic", "--out", str(tmp_path / "d"), "--train", "4", "--val", "2", "--height", "64", "--width", "128",
         "--workers", "1"], capsys)
    image = next((tmp_path / "d" / "leftImg8bit" / "train").glob("*/*.png"))
    image.unlink()
    code, _, err = run(["stats", str(tmp_path / "d"), "--workers", "1"], capsys)
    assert code == 2 and "label file has no image" in err

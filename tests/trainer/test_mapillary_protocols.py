"""The four Mapillary Vistas v2.0 protocols train end to end on synthetic Mapillary scenes (a tiny
network, one epoch per step), TOPICS on every step of each and every method on the steps of 51-30."""

from pathlib import Path

import pytest

from topics.protocol import load_protocol
from topics.trainer.choices import MethodName
from topics.trainer.step_loop import train_run

PROTOCOLS = ("51-30", "71-10", "39-84h", "39-21h")


@pytest.fixture(scope="module")
def mapillary_synthetic(tmp_path_factory) -> Path:
    """120 training scenes at 128x256 hold every class of the four protocols (the coverage check
    of ``tests/data/test_mapillary_scene.py``)."""
    from topics.data.synthetic import DataFormat, SyntheticConfig, generate_synthetic

    out = tmp_path_factory.mktemp("mapillary") / "data"
    config = SyntheticConfig(train=120, val=6, height=128, width=256, seed=0, format=DataFormat.MAPILLARY)
    return generate_synthetic(out, config, workers=2)




@pytest.mark.slow
@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_topics_trains_every_step_of_each_mapillary_protocol(protocol, mapillary_synthetic, tiny_config, tmp_path):
    metrics = train_run(tiny_config(dataset="mapillary", protocol=protocol), mapillary_synthetic, tmp_path / "run")
    steps = len(load_protocol(protocol, "mapillary").tasks)
    assert sorted(metrics["steps"], key=int) == [str(t) for t in range(steps)]
    assert all((tmp_path / "run" / f"step{t}.pt").is_file() for t in range(steps))
    last = metrics["steps"][str(steps - 1)]["val"]
    assert 0.0 <= last["miou_all"] <= 100.0


@pytest.mark.slow
@pytest.mark.parametrize("method", [m.value for m in MethodName if m is not MethodName.TOPICS])
def test_every_method_trains_mapillary_51_30(method, mapillary_synthetic, tiny_config, tmp_path):
    metrics = train_run(tiny_config(dataset="mapillary", protocol="51-30", method=method), mapillary_synthetic, tmp_path / "run")
    steps = len(load_protocol("51-30", "mapillary").tasks)
    expected = [str(t) for t in range(steps)]
    if method == "joint":  # one training step on every class, recorded as the protocol's last step
        expected = expected[-1:]
    assert sorted(metrics["steps"], key=int) == expected

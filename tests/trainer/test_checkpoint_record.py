"""The typed checkpoint record: what a trained step stores, and what export and evaluation rebuild."""

import pytest
import torch

from topics.errors import CheckpointError
from topics.trainer.checkpoint import Checkpoint, read_payload, write_payload
from topics.trainer.evaluate import predict
from topics.trainer.methods import StepContext


def test_payload_round_trip_keeps_every_field(tiny_run, tmp_path):
    checkpoint = Checkpoint.load(tiny_run / "step1.pt")
    checkpoint.save(tmp_path / "copy.pt")
    copy = Checkpoint.load(tmp_path / "copy.pt")
    assert (copy.step, copy.classes, copy.flat, copy.complete, copy.epoch) == (1, checkpoint.classes, False, True, 1)
    assert copy.config == checkpoint.config and copy.metrics == checkpoint.metrics
    assert copy.taxonomy.fingerprint() == checkpoint.taxonomy.fingerprint() and copy.protocol.to_dict() == checkpoint.protocol.to_dict()
    assert all(torch.equal(copy.weights[k], v) for k, v in checkpoint.weights.items())
    assert read_payload(tmp_path / "copy.pt").keys() == read_payload(tiny_run / "step1.pt").keys()


def test_class_space_and_model_are_the_trained_ones(tiny_run, tiny_synthetic):
    checkpoint = Checkpoint.load(tiny_run / "step1.pt")
    space = checkpoint.class_space()
    assert space.step == 1 and space.names == checkpoint.classes and space.names[-1] == "truck"
    model = checkpoint.build_model().eval()
    image = torch.zeros(1, 3, 32, 64)
    labels = predict(model, checkpoint.method(), StepContext(space, None, None, torch.Generator()), image)
    assert labels.shape == (1, 32, 64) and set(labels.unique().tolist()) <= set(space.candidates)


def test_a_record_that_lacks_an_entry_or_holds_a_bad_config_is_a_checkpoint_error(tiny_run, tmp_path):
    payload = read_payload(tiny_run / "step0.pt")
    for key in ("kind", "version", "toolkit", "checksum"):
        payload.pop(key)
    broken = {k: v for k, v in payload.items() if k != "classes"}
    write_payload(tmp_path / "a.pt", broken)
    with pytest.raises(CheckpointError, match="lacks its 'classes' entry"):
        Checkpoint.load(tmp_path / "a.pt")
    write_payload(tmp_path / "b.pt", {**payload, "config": {**payload["config"], "method": "magic"}})
    with pytest.raises(CheckpointError, match="unknown method 'magic'"):
        Checkpoint.load(tmp_path / "b.pt")
    write_payload(tmp_path / "d.pt", {**payload, "step": "first"})
    with pytest.raises(CheckpointError, match="unusable checkpoint record"):
        Checkpoint.load(tmp_path / "d.pt")
    write_payload(tmp_path / "c.pt", {**payload, "classes": payload["classes"][:-1]})
    with pytest.raises(CheckpointError, match="classes do not match"):
        Checkpoint.load(tmp_path / "c.pt").class_space()

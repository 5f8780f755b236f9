import pickle

import pytest
import torch

from topics.errors import CheckpointError
from topics.trainer.checkpoint import read_payload, write_payload


def payload():
    return {"step": 0, "config": {"a": 1}, "model": {"w": torch.arange(6.0).reshape(2, 3), "n": torch.tensor(3)}}


def test_round_trip_keeps_tensors_and_data_and_loads_weights_only(tmp_path):
    path = tmp_path / "c.pt"
    write_payload(path, payload())
    record = read_payload(path)
    assert torch.equal(record["model"]["w"], payload()["model"]["w"]) and record["config"] == {"a": 1}
    plain = torch.load(path, weights_only=True)
    assert plain["kind"] == "topics-checkpoint" and len(plain["checksum"]) == 64


def test_truncated_checkpoint_is_refused(tmp_path):
    path = tmp_path / "c.pt"
    write_payload(path, payload())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        read_payload(path)


def test_modified_checkpoint_fails_its_checksum(tmp_path):
    path = tmp_path / "c.pt"
    record = {"kind": "topics-checkpoint", "version": 1, "toolkit": "0", **payload(), "checksum": "0" * 64}
    torch.save(record, path)
    with pytest.raises(CheckpointError, match="checksum mismatch"):
        read_payload(path)


def test_other_kinds_of_files_are_refused(tmp_path):
    torch.save({"state_dict": {}}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a topics checkpoint"):
        read_payload(tmp_path / "other.pt")
    (tmp_path / "empty.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match="empty"):
        read_payload(tmp_path / "empty.pt")
    (tmp_path / "text.pt").write_text("hello")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        read_payload(tmp_path / "text.pt")


class Payload:
    """Unpickling this object would create a marker file."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_pickle_carrying_code_is_refused_and_never_runs(tmp_path):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.pt"
    torch.save({"kind": "topics-checkpoint", "model": Payload(str(marker))}, path)
    with pytest.raises(CheckpointError, match="refused to load"):
        read_payload(path)
    assert not marker.exists()
    with open(tmp_path / "evil.pkl", "wb") as handle:
        pickle.dump(Payload(str(marker)), handle)
    with pytest.raises(CheckpointError):
        read_payload(tmp_path / "evil.pkl")
    assert not marker.exists()

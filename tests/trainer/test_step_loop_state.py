"""A training run is a library call: it leaves the caller's random stream and thread count alone
(the command line sets threads; each step seeds its own streams from the run's seed)."""

import torch

from topics.trainer.step_loop import train_run


def test_training_leaves_the_callers_random_stream_and_threads_alone(tiny_synthetic, tiny_config, tmp_path):
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    threads = torch.get_num_threads()
    first = train_run(tiny_config(schedule={"threads": 1}), tiny_synthetic, tmp_path / "a", 0, 0)
    assert torch.equal(torch.rand(3), expected) and torch.get_num_threads() == threads
    torch.manual_seed(7)  # another caller state: the same run
    second = train_run(tiny_config(schedule={"threads": 1}), tiny_synthetic, tmp_path / "b", 0, 0)
    assert first["steps"]["0"]["val"]["miou_all_bg"] == second["steps"]["0"]["val"]["miou_all_bg"]

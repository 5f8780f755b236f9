"""torchrun with 2 gloo processes on loopback trains the same model as one process with the same
global batch (synchronised batch norm, globally normalised losses, strided global batches)."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from topics.trainer.checkpoint import Checkpoint

pytestmark = pytest.mark.slow  # torchrun with 2 processes, and a single-process run to compare

# At the default rates this tiny model is chaotic: even 1 versus 2 threads in one process drift
# apart within a few iterations. A small rate keeps rounding differences at rounding size: the
# learnable logit scale (×14) amplifies the gradients, so the rate is 1e-6 (at 1e-5 the two runs
# differed by 6e-4), while a gradient twice too large moves weights by up to 5e-3 (measured with
# one process at 1e-6 and 2e-6). No clipping: clipping would hide a scale error.
SMOOTH = {"optim": {"lr_base": 0.000001, "lr_incremental": 0.000001, "grad_clip": 1e6}, "schedule": {"threads": 2}}

# bf16 rounds every activation to 8 bits of mantissa: one process with 1 thread and with 2 threads
# then differ by 3.2e-4 in the stem weights (measured), and DDP against one process by 3.0e-4; a
# gradient twice too large still moves weights by several 1e-3.
BF16_ATOL = 1e-3
BF16_STATISTICS_RTOL = 1e-2  # running statistics of bf16 activations: 8-bit mantissas, 2^-8 = 0.4 %
# ... of the activations, not of their mean: a stem running mean near 0 differed by 1.6e-3 (measured
# with the per-level CE on logits); the weights' check above is what catches a wrong gradient
BF16_STATISTICS_ATOL = 2.5e-3


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def train(args, distributed: bool, env) -> subprocess.CompletedProcess:
    script = str(Path(sys.executable).parent / "topics-train")
    prefix = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_addr=127.0.0.1",
              f"--master_port={free_port()}", script] if distributed else [script]
    return subprocess.run(prefix + args, capture_output=True, text=True, env=env, timeout=600)


def close(a_path, b_path, atol, statistics_rtol=1e-3, statistics_atol=0.0):
    """Weights within ``atol`` (+ 1e-3 relative); batch-norm running statistics, which average
    activations rather than integrate gradients, within ``statistics_rtol`` (+ the larger of the
    two absolute tolerances)."""
    a, b = Checkpoint.load(a_path).weights, Checkpoint.load(b_path).weights
    for name in a:
        statistics = name.endswith(("running_mean", "running_var"))
        rtol, tol = (statistics_rtol, max(atol, statistics_atol)) if statistics else (1e-3, atol)
        torch.testing.assert_close(b[name].float(), a[name].float(), rtol=rtol, atol=tol, msg=f"{b_path.name} {name}")


def test_two_processes_match_one_process_with_the_same_global_batch(tiny_synthetic, tiny_preset, tmp_path):
    preset = tiny_preset(optim=SMOOTH["optim"], schedule={**SMOOTH["schedule"], "precision": "fp32"})
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    common = ["--data", str(tiny_synthetic), "--config", str(preset)]
    single, ddp = tmp_path / "single", tmp_path / "ddp"
    result = train(common + ["--out", str(single), "--steps", "0:1"], False, env)
    assert result.returncode == 0, result.stderr
    result = train(common + ["--out", str(ddp), "--steps", "0:0"], True, env)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.count("mIoU (%) on the val split") == 1, "only rank 0 prints"
    close(single / "step0.pt", ddp / "step0.pt", atol=2e-4)
    # The incremental step starts from the same base: L_rel on offsets near the origin is scale
    # free, so it would amplify the base's rounding differences; from one start they stay tiny.
    isolated = tmp_path / "ddp-step1"
    isolated.mkdir()
    for name in ("run.json", "step0.pt"):
        (isolated / name).write_bytes((single / name).read_bytes())
    result = train(common + ["--out", str(isolated), "--steps", "1:1"], True, env)
    assert result.returncode == 0, result.stderr[-2000:]
    close(single / "step1.pt", isolated / "step1.pt", atol=1e-5)


def test_two_processes_match_one_process_in_bf16(tiny_synthetic, tiny_preset, tmp_path):
    preset = tiny_preset(optim=SMOOTH["optim"], schedule={**SMOOTH["schedule"], "precision": "bf16"})
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    common = ["--data", str(tiny_synthetic), "--config", str(preset), "--steps", "0:0"]
    single, ddp = tmp_path / "single", tmp_path / "ddp"
    assert train(common + ["--out", str(single)], False, env).returncode == 0
    result = train(common + ["--out", str(ddp)], True, env)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "training precision: bf16" in result.stderr
    close(single / "step0.pt", ddp / "step0.pt", atol=BF16_ATOL, statistics_rtol=BF16_STATISTICS_RTOL,
          statistics_atol=BF16_STATISTICS_ATOL)

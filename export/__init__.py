"""ONNX export of trained checkpoints: ``topics-export`` and ``export_checkpoint`` (``exporter``).

A checkpoint becomes one self-contained, standard-op ONNX file (opset 18) that maps a uint8 RGB
image (B, H, W, 3) to ``labels``, ``confidence`` and ``hierarchy`` maps at the image's size: the
network body exported by torch.onnx (``body``), the hyperbolic (or Euclidean) head folded into
plain ops and the hierarchical decision appended to it (``fold``, tables from ``decode_plan``),
and the metadata the runtime reads (``topics.onnx_metadata``). The file is written only after it
agrees with the PyTorch pipeline (``reference``) on sample images (``parity``); ``quantize``
makes an INT8 copy and compares it with the FP32 model. Built on torch; ``topics.runtime`` runs
the result without it.
"""

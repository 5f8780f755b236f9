"""Torch-free inference: ONNX Runtime on the CPU, everything the model needs read from its metadata.

This package imports only the shared core (``topics``), numpy, OpenCV and onnxruntime; a test
runs it where importing torch fails.
"""

from topics.runtime.segmenter import Result, Segmenter

__all__ = ["Result", "Segmenter"]

"""Torch-free ONNX Runtime inference (built in a later issue)."""

"""ONNX export of trained checkpoints (built in a later issue)."""

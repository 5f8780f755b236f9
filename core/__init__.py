"""topics: taxonomy-aware class-incremental semantic segmentation, from training to edge CPUs.

This root package is the torch-free shared core: taxonomies, incremental protocols, dataset label
tables, errors and file helpers. ``topics.trainer`` and ``topics.export`` build on it with torch;
``topics.runtime`` uses only this core, numpy, OpenCV and onnxruntime.
"""

__version__ = "0.1.0"

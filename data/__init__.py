"""Datasets on disk: the synthetic street-scene generator, the Cityscapes and Mapillary Vistas v2.0
layouts, label statistics and augmentations. Torch-free (numpy, OpenCV, Pillow)."""

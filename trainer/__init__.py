"""The PyTorch trainer: model, hyperbolic head, losses, CISS methods, incremental steps, checkpoints."""

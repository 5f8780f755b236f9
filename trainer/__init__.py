"""The PyTorch trainer (built in a later issue)."""

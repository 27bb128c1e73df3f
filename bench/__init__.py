"""Benchmarks: measured figures, never timed assertions. ``./run bench [NAME]``."""

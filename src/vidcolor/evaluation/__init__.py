"""Evaluation drivers: run a tracker over a benchmark root, write its results, score them with metrics/."""

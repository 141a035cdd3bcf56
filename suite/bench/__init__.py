"""Benchmarks: ``python -m suite.bench env`` (throughput of the world against the naive reference)."""

"""Benchmarks and comparisons of model levels: run time against error, in one process."""

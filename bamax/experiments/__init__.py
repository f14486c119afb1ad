"""Experiments: the benchmark sweep, the lower bound, the report and its plots."""

"""Benchmarks: each module times the project's code against a baseline written beside it.

Every benchmark prints its figures as ratios against the baseline measured in the same run and
ends with one line `speedup: <ratio>`. Run them with `pronk bench <name>`.
"""

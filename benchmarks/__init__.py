"""Benchmarks (`make bench`): each ``bench_*.py`` has ``run()`` that prints its figures.

Figures are ratios against a baseline measured in the same run, because these
machines are shared and noisy; absolute times are printed beside them.
"""

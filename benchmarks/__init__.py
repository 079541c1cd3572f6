"""Benchmarks: run with ``make bench``; figures are written to benchmarks/results/."""

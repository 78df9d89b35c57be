"""Exact and reference solutions of the problems that are single modules (a problem package,
such as problems/black_hole/, holds its own)."""

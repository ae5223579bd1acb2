"""Evaluation: rollouts, the source run (restored from the models and the checkpoint), the grid of
conditions, scoring, tables, merging of parts, and the `python -m isli.evaluate` command."""

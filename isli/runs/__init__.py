"""Run plumbing: the record and its index, the lock, one lifecycle for training and evaluation, checkpoints,
the fresh-process launcher, progress, exit codes and the command-line conventions. Imports nothing above isli.config."""

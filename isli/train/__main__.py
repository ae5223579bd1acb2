"""python -m isli.train: the training command (isli.train.cli)."""
from isli.train.cli import entry

entry()

"""python -m isli.evaluate: the evaluation command (isli.evaluate.cli)."""
from isli.evaluate.cli import entry

entry()

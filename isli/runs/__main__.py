"""python -m isli.runs: the run index (isli.runs.listing)."""
from isli.runs.listing import entry

entry()

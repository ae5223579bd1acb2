"""isli: interactive swarm leader identification (Bachoumas & Artemiadis, *On Swarm Leader Identification using
Probing Policies*; the design: docs/design.md)."""
from pathlib import Path

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")  # the Hydra configs of every command

"""isli: interactive swarm leader identification (paper: shared/paper/isli_paper.tex)."""
from pathlib import Path

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")  # the Hydra configs of every command

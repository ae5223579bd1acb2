"""Run records and the run index.

Every run (training or evaluation) owns one folder holding `config.yaml`, `summary.json` (status:
running, interrupted, completed or failed, with the error) and its tables. A run is identified by a
hash of its resolved config, so the same command finds the same folder again: that is how reruns
resume or skip. Files are replaced atomically, so a kill never leaves a finished run's data half-written.
The run index reads every record under a root into one pandas DataFrame; figures read only this. pandas is
imported where a table is read or written, so that a command line rejected before any run never waits for it.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any, Iterable

import yaml

from isli.runs.lock import is_held

# keys that change how a run is watched, not what it computes: left out of the run's identity
NON_IDENTITY_KEYS = ("logger", "progress", "resume", "output_root", "train", "wait", "recipe_name")
# hyper-parameters copied from the config into index columns (the grid-search table reads these)
INDEX_HPARAMS = ("ppo.clip_eps", "ppo.ent_coef", "model.d_model", "model.n_layers", "env.num_agents", "env.v_max")
INDEX_COLUMNS = (
    "run_id", "job_type", "sweep", "arch", "status", "overrides", "env_steps", "wall_time_s",
    "final_return", "final_leader_share", "path", "num_seeds", "preset", "experiment", "source_run", "created",
    "error", "pid", "host", "heartbeat",
) + INDEX_HPARAMS
STATUSES = ("running", "interrupted", "completed", "failed")


class CorruptRecord(ValueError):
    """A run record's file that does not parse; the message names the file."""
STALE_AFTER_S = 900.0  # a run held on another host whose heartbeat is older than this reads `interrupted`


# keys added after runs were recorded, at the value that reproduces what those runs computed: left out of the
# identity at that value, so the earlier runs keep their ids and resume (the boid_arrive_share aid, 2026-12-18;
# ppo.teacher_drive, env.nrp_scale and env.mli_mask, 2026-12-23: every earlier run divided NRP by its term_dist of
# 10 m and masked r_MLI of either sign; ppo.imitation_fade, 2026-12-24: a constant imitation weight;
# curriculum.v_max_mix, 2026-12-24: every env at env.v_max)
NEUTRAL_ADDITIONS = {("env", "boid_arrive_share"): 0.0, ("curriculum", "boid_arrive_share"): None,
                     ("ppo", "teacher_drive"): 0.0, ("env", "nrp_scale"): 10.0, ("env", "mli_mask"): "paper",
                     ("ppo", "imitation_fade"): None, ("curriculum", "v_max_mix"): None}


def config_hash(container: dict) -> str:
    """A stable hash of the config keys that determine the result."""
    identity = {k: v for k, v in container.items() if k not in NON_IDENTITY_KEYS}
    for (section, key), neutral in NEUTRAL_ADDITIONS.items():
        part = identity.get(section)
        if isinstance(part, dict) and key in part and part[key] == neutral:
            identity[section] = {k: v for k, v in part.items() if k != key}
    text = json.dumps(identity, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


# keys that pick seeds of a training recipe, not the recipe: left out of `recipe_hash`
SEED_KEYS = ("seed", "num_seeds")


def recipe_hash(container: dict) -> str:
    """`config_hash` without the seed keys: training runs that differ only in their seeds share it."""
    return config_hash({k: v for k, v in container.items() if k not in SEED_KEYS})


def run_id_for(container: dict, prefix: str | None = None) -> str:
    """`<arch>-<10 hex of the config hash>`, readable in listings and unique per config."""
    arch = prefix or (container.get("arch") or {}).get("name", "run")
    return f"{arch}-{config_hash(container)[:10]}"


def _atomic_write(path: Path, write) -> None:
    """`write(tmp)` then rename over `path`: readers see the old file or the new one, never half of one.
    A write that fails removes its temporary file and re-raises."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def read_parquet_file(path: Path | str) -> pd.DataFrame:
    """A parquet file read through one open handle. Given a path, pyarrow takes the file's size and opens it
    separately, so a reader racing an atomic replace can pair the old size with the new file and fail with
    "Couldn't deserialize thrift"; one handle keeps one inode (seen reading a live run's metrics)."""
    import pandas as pd
    with open(path, "rb") as handle:
        return pd.read_parquet(handle)


def _atomic_write_text(path: Path, text: str) -> None:
    _atomic_write(path, lambda tmp: tmp.write_text(text))


def _atomic_write_parquet(path: Path, frame: pd.DataFrame) -> None:
    _atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


class RunRecord:
    """The folder of one run and the files in it."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    # ---- paths
    @property
    def summary_path(self) -> Path:
        return self.path / "summary.json"

    @property
    def metrics_path(self) -> Path:
        return self.path / "metrics.parquet"

    @property
    def config_path(self) -> Path:
        return self.path / "config.yaml"

    @property
    def checkpoint_dir(self) -> Path:
        return self.path / "checkpoints"

    def saved_steps(self, directory: Path | None = None) -> list[int]:
        """The update counts saved under `directory` (default: checkpoint_dir), oldest first; read from the folder
        names alone, so that a bad eval.checkpoint fails before JAX loads."""
        directory = self.checkpoint_dir if directory is None else Path(directory)
        if not directory.is_dir():
            return []
        return sorted(int(p.name) for p in directory.iterdir() if p.is_dir() and p.name.isdigit())

    @property
    def selected_dir(self) -> Path:
        """isli.train.select's output: <criterion>/ (one checkpoint per seed stitched into one tree) and
        <criterion>.json (what it compared and chose)."""
        return self.path / "selected"

    # ---- summary
    def read_summary(self) -> dict:
        """summary.json as a dict ({} when there is none); CorruptRecord, naming the file, when it does not parse."""
        if not self.summary_path.exists():
            return {}
        try:
            summary = json.loads(self.summary_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise CorruptRecord(f"{self.summary_path} is not valid JSON ({err}); restore it, or move the folder "
                                "out of the runs root") from None
        if not isinstance(summary, dict):
            raise CorruptRecord(f"{self.summary_path} holds a {type(summary).__name__}, not a run summary")
        return summary

    def update_summary(self, **fields: Any) -> dict:
        """Merge fields into summary.json (atomically) and return the result."""
        if "status" in fields and fields["status"] not in STATUSES:
            raise ValueError(f"status={fields['status']!r}; allowed: {', '.join(STATUSES)}")
        self.path.mkdir(parents=True, exist_ok=True)
        summary = self.read_summary()
        summary.update(fields)
        summary["updated"] = time.time()
        _atomic_write_text(self.summary_path, json.dumps(summary, indent=2, sort_keys=True, default=str))
        return summary

    @property
    def status(self) -> str | None:
        return self.read_summary().get("status")

    # ---- config
    def write_config(self, container: dict) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(self.config_path, yaml.safe_dump(container, sort_keys=False))

    def read_config(self) -> dict:
        return yaml.safe_load(self.config_path.read_text())

    # ---- tables
    def read_table(self, name: str) -> pd.DataFrame | None:
        path = self.path / name
        return read_parquet_file(path) if path.exists() else None

    def write_table(self, name: str, frame: pd.DataFrame) -> Path:
        self.path.mkdir(parents=True, exist_ok=True)
        path = self.path / name
        _atomic_write_parquet(path, frame)
        return path

    def read_metrics(self) -> pd.DataFrame | None:
        return self.read_table("metrics.parquet")

    def append_metrics(self, rows: pd.DataFrame) -> pd.DataFrame:
        """Add rows for new updates; rows for updates already stored are replaced, never duplicated."""
        import pandas as pd
        old = self.read_metrics()
        if old is not None and len(old):
            old = old[old["update"] < rows["update"].min()]
            rows = pd.concat([old, rows], ignore_index=True)
        self.write_table("metrics.parquet", rows)
        return rows

    def truncate_metrics(self, num_updates: int) -> None:
        """Keep rows of updates < num_updates: a resume from that checkpoint regenerates the rest."""
        old = self.read_metrics()
        if old is not None and (old["update"] >= num_updates).any():
            self.write_table("metrics.parquet", old[old["update"] < num_updates])


def _flatten(container: dict, keys: Iterable[str]) -> dict:
    out = {}
    for dotted in keys:
        node: Any = container
        for part in dotted.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        out[dotted] = node
    return out


def owner_gone(summary: dict, folder: Path) -> bool:
    """Whether the process that left a run `running` is gone: on this host its lock tells; a run held on
    another host (a shared folder) counts as gone once its heartbeat is older than STALE_AFTER_S."""
    host = summary.get("host")
    if host is None or host == socket.gethostname():
        return not is_held(folder)
    return time.time() - float(summary.get("heartbeat") or 0.0) > STALE_AFTER_S


def index_row(record: RunRecord) -> dict | None:
    """One row of the run index, or None where the folder holds no summary."""
    summary = record.read_summary()
    if not summary:
        return None
    config = record.read_config() if record.config_path.exists() else {}
    row = {col: summary.get(col) for col in INDEX_COLUMNS if col not in INDEX_HPARAMS}
    if row["status"] == "running" and owner_gone(summary, record.path):
        row["status"] = "interrupted"  # its process is gone (killed, or the machine went down)
    row["path"] = str(record.path)
    row["run_id"] = summary.get("run_id", record.path.name)
    row.update(_flatten(config, INDEX_HPARAMS))
    return row


def source_folder(record_path: str | Path, summary: dict) -> Path | None:
    """The train run folder an eval record at `record_path` (ROOT/evals/ID) evaluated. A shipped record stores it
    relative to its ROOT (isli.runs.ship), an evaluation writes it absolute; a record an earlier evaluation wrote
    from `run=trained/runs/ID` holds it relative to where that command ran, read so where ROOT does not hold it."""
    source = summary.get("source_path")
    if not isinstance(source, str) or not source:  # absent, or NaN in an index row
        return None
    source = Path(source)
    if source.is_absolute():
        return source
    in_root = Path(os.path.abspath(Path(record_path).parent.parent / source))
    typed = Path(os.path.abspath(source))
    return typed if not (in_root / "summary.json").is_file() and (typed / "summary.json").is_file() else in_root


SHIPPED_ROOT = Path(__file__).resolve().parents[2] / "trained"
"""Run records committed with the repository (the trained prober that `make evaluate` falls back to)."""


def _readable_row(record: RunRecord) -> dict | None:
    try:
        return index_row(record)
    except CorruptRecord as err:  # one damaged record must not hide every other run
        print(f"warning: left out of the run index: {err}", file=sys.stderr)
        return None


def run_index(root: str | Path = "outputs") -> pd.DataFrame:
    """Every run record under `root` as one DataFrame (columns: INDEX_COLUMNS), oldest first; a record whose
    summary.json does not parse is left out with a warning that names it."""
    import pandas as pd
    root = Path(root)
    rows = [_readable_row(RunRecord(p.parent)) for p in sorted(root.rglob("summary.json"))] if root.exists() else []
    frame = pd.DataFrame([r for r in rows if r is not None], columns=list(INDEX_COLUMNS))
    if len(frame):
        frame = frame.sort_values("created", na_position="first", kind="stable").reset_index(drop=True)
    return frame

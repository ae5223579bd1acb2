"""What every `python -m isli.*` command does with an outcome: one line on stderr and one exit code
(isli.runs.exit_codes). Tracebacks go to the run's log (isli.runs.lifecycle), never to the terminal."""
from __future__ import annotations

import logging
import os
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Callable

from isli.runs.exit_codes import ExitCode
from isli.runs.lifecycle import RunFailed, one_line
from isli.runs.lock import RunBusy

WAIT_FLAG = "--wait"
_task = {"started": False}


def mark_task_started() -> None:
    """Called by a Hydra task function on entry: a later exit 1 is then the program's, not Hydra's."""
    _task["started"] = True


def error_line(text: str) -> None:
    print(f"error: {text}", file=sys.stderr, flush=True)


def outcome(call: Callable[[], object]) -> ExitCode:
    """Run `call()` and map how it ended to an exit code, printing one line for anything but success."""
    try:
        call()
        return ExitCode.OK
    except RunBusy as err:
        error_line(str(err))
        return ExitCode.BUSY
    except RunFailed as err:
        error_line(str(err))
        return ExitCode.RUN_FAILED
    except KeyboardInterrupt:
        error_line("interrupted; the run record says `interrupted`, and the same command resumes it")
        return ExitCode.INTERRUPTED
    except ValueError as err:  # config and usage errors name the bad value and what is allowed
        error_line(" ".join(str(err).split()))
        return ExitCode.USAGE
    except Exception as err:  # before a run record existed (e.g. an output folder that cannot be written)
        log = Path(tempfile.gettempdir()) / "isli-last-error.log"
        try:
            log.write_text(traceback.format_exc())
            where = f" (traceback in {log})"
        except OSError:
            where = ""
        error_line(f"{one_line(err)}{where}")
        return ExitCode.RUN_FAILED


def leave(code: int) -> None:
    """Exit with `code`. After a failure or an interrupt the run's record, log and wandb run are already
    closed, so the interpreter's teardown is skipped: background threads of a checkpoint save cut short by
    Ctrl-C otherwise print hundreds of "Event loop is closed" tracebacks after the one line."""
    if code in (ExitCode.RUN_FAILED, ExitCode.INTERRUPTED):
        sys.stdout.flush()
        sys.stderr.flush()
        logging.shutdown()
        os._exit(int(code))
    sys.exit(code)


def unwritable_output_root(argv: list[str]) -> str | None:
    """Why the `output_root=` of a command line cannot hold runs, or None. Checked before Hydra, which would
    otherwise fail creating its log folder there with a traceback."""
    roots = [a.split("=", 1)[1] for a in argv if a.startswith("output_root=")]
    folder = Path(roots[-1] if roots else "outputs").absolute()
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        return f"output_root={folder}: {existing} is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"output_root={folder}: {existing} cannot be written"
    return None


def hydra_exit(main: Callable[[], None], argv: list[str] | None = None) -> int:
    """Run a `@hydra.main` function and return its exit code under the project's convention.

    `--wait` on the command line becomes the override `wait=true`. Hydra ends a composition error
    (an unknown group, a bad override) with exit 1 before the task runs: that is a usage error, 2.
    """
    argv = sys.argv if argv is None else argv
    argv[:] = ["wait=true" if a == WAIT_FLAG else a for a in argv]
    problem = unwritable_output_root(argv[1:])
    if problem is not None:
        error_line(f"{problem}; choose a folder this user can write")
        return int(ExitCode.USAGE)
    try:
        main()
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
        return int(ExitCode.USAGE) if code == 1 and not _task["started"] else code
    return int(ExitCode.OK)

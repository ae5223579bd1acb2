"""What every `python -m isli.*` command does with an outcome: one line on stderr and one exit code
(isli.runs.exit_codes). Tracebacks go to the run's log (isli.runs.lifecycle), never to the terminal."""
from __future__ import annotations

import argparse
import logging
import os
import re
import shutil
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Callable

from isli.runs.exit_codes import ExitCode
from isli.runs.stops import Terminated, is_deferred_stop, stop_on_signals
from isli.runs.lifecycle import RunFailed, one_line
from isli.runs.lock import RunBusy

WAIT_FLAG = "--wait"
_task = {"started": False}


class _HeldStream:
    """sys.stderr until the task starts: what Hydra writes before it (a composition error's many lines) is held,
    then passed on at the task's start or condensed to one line. Stays installed and forwards afterwards, since
    log handlers made meanwhile keep a reference to it."""

    def __init__(self, real):
        self.real, self.held, self.holding = real, [], True

    def write(self, text: str) -> int:
        if self.holding:
            self.held.append(text)
            return len(text)
        return self.real.write(text)

    def release(self) -> str:
        """Stop holding; return what was held."""
        self.holding = False
        text, self.held = "".join(self.held), []
        return text

    def __getattr__(self, name):
        return getattr(self.real, name)


def condensed_hydra_error(text: str) -> str:
    """Hydra's message for a bad override or an unknown config, in one line; the options offered by name."""
    lines, options, in_options = [], [], False
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith(("Set the environment variable HYDRA_FULL_ERROR", "reference_type=",
                                        "object_type=", "provider=")) or line == "Config search path:":
            in_options = False
            continue
        if line.startswith("Available options in"):
            in_options = True
        elif in_options and raw.startswith("\t"):
            options.append(line)
        else:
            in_options = False
            lines.append(line)
    return "; ".join(lines) + (f"; allowed: {', '.join(options)}" if options else "")


def mark_task_started() -> None:
    """Called by a Hydra task function on entry: a later exit 1 is then the program's, not Hydra's. Notes the
    job's log folder, which a usage error then removes (a rejected command leaves nothing behind)."""
    from hydra.core.hydra_config import HydraConfig

    if isinstance(sys.stderr, _HeldStream) and sys.stderr.holding:
        sys.stderr.real.write(sys.stderr.release())
    _task["started"] = True
    _task["hydra_dir"] = HydraConfig.get().runtime.output_dir if HydraConfig.initialized() else None


def error_line(text: str) -> None:
    print(f"error: {text}", file=sys.stderr, flush=True)


class OneLineParser(argparse.ArgumentParser):
    """argparse whose usage errors are one line (`error: ...`, exit 2) instead of the usage block and the error."""

    def error(self, message: str):
        error_line(f"{message} (see {self.prog} --help)")
        raise SystemExit(int(ExitCode.USAGE))


CLOSED_LOOP = "Event loop is closed"


def is_closed_loop_noise(err: BaseException | None) -> bool:
    """A read or write that orbax left in flight when it gave up (a damaged checkpoint, an interrupt) completes
    later on a tensorstore thread and finds its event loop closed. That is an echo of the failure already
    reported in one line, not a second failure."""
    return isinstance(err, RuntimeError) and str(err) == CLOSED_LOOP


def is_loop_teardown_noise(args) -> bool:
    """The same echo at exit: an asyncio event loop that orbax left behind is collected after its self-pipe was
    closed, and its __del__ raises ValueError ("Invalid file descriptor: -1"). Only that __del__ is matched."""
    where = getattr(args.object, "__qualname__", "")
    return where == "BaseEventLoop.__del__" and isinstance(args.exc_value, ValueError)


def is_schema_error(err: BaseException) -> bool:
    """An OmegaConf key or type error of the typed schema (a misspelt or appended key, a wrong type)."""
    from omegaconf.errors import OmegaConfBaseException

    return isinstance(err, OmegaConfBaseException)


def drop_closed_loop_noise() -> None:
    """Keep such echoes off the terminal: they arrive as unraisable exceptions or uncaught thread exceptions,
    and would otherwise follow the command's one `error:` line. A deferred stop (is_deferred_stop) is kept off
    too: the loop raises it at its next chance. Any other exception is reported as before."""
    import threading

    unraisable, thread = sys.unraisablehook, threading.excepthook
    if getattr(unraisable, "drops_closed_loop", False):
        return

    def on_unraisable(args):
        if not (is_closed_loop_noise(args.exc_value) or is_deferred_stop(args.exc_value)
                or is_loop_teardown_noise(args)):
            unraisable(args)

    def on_thread(args):
        if not is_closed_loop_noise(args.exc_value):
            thread(args)

    on_unraisable.drops_closed_loop = True
    sys.unraisablehook, threading.excepthook = on_unraisable, on_thread


def outcome(call: Callable[[], object]) -> ExitCode:
    """Run `call()` and map how it ended to an exit code, printing one line for anything but success."""
    drop_closed_loop_noise()
    stop_on_signals()
    logging.raiseExceptions = False  # a log file on a full disk: drop its messages, not 180 lines of traceback
    try:
        call()
        return ExitCode.OK
    except RunBusy as err:
        error_line(str(err))
        return ExitCode.BUSY
    except RunFailed as err:
        error_line(str(err))
        return ExitCode.RUN_FAILED
    except Terminated:
        error_line("terminated (SIGTERM); the run record says `interrupted`, and the same command resumes it")
        return ExitCode.TERMINATED
    except KeyboardInterrupt:
        error_line("interrupted; the run record says `interrupted`, and the same command resumes it")
        return ExitCode.INTERRUPTED
    except ValueError as err:  # config and usage errors name the bad value and what is allowed
        error_line(" ".join(str(err).split()))
        return ExitCode.USAGE
    except Exception as err:  # before a run record existed (e.g. an output folder that cannot be written)
        if is_schema_error(err):  # `+ppo.lrr=1` passes Hydra and fails at the schema: a config error too
            error_line(condensed_hydra_error(str(err)))
            return ExitCode.USAGE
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
    if code in (ExitCode.RUN_FAILED, ExitCode.INTERRUPTED, ExitCode.TERMINATED):
        exit_with(code)
    sys.exit(code)


def _output_root(argv: list[str]) -> str:
    roots = [a.split("=", 1)[1] for a in argv if a.startswith("output_root=")]
    return roots[-1] if roots else "outputs"


def exit_with(code: int) -> None:
    """The command's last act. A failure exits without the interpreter's teardown, where background threads of an
    orbax restore or save cut short print "Event loop is closed" tracebacks after the one `error:` line."""
    if code == ExitCode.OK:
        sys.exit(0)
    sys.stdout.flush()
    sys.stderr.flush()
    logging.shutdown()
    os._exit(int(code))


def unwritable_output_root(argv: list[str]) -> str | None:
    """Why the `output_root=` of a command line cannot hold runs, or None. Checked before Hydra, which would
    otherwise fail creating its log folder there with a traceback."""
    given = _output_root(argv)
    if not given.strip():
        return "output_root is empty: give a folder (default: outputs)"
    folder = Path(given).absolute()
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        return f"output_root={folder}: {existing} is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"output_root={folder}: {existing} cannot be written"
    try:  # os.access says yes to root everywhere, also where nothing can be made (/proc); a probe leaves nothing
        os.rmdir(tempfile.mkdtemp(prefix=".isli-probe-", dir=existing))
    except OSError as err:
        return f"output_root={folder}: nothing can be created in {existing} ({err.strerror})"
    return None


def _folders_a_job_may_make(root: Path) -> list[Path]:
    """Shallowest first: the output root and the folders under it that a run or an eval creates on its way."""
    return [root, root / "hydra", root / "hydra" / "eval", root / "runs", root / "evals"]


def _remove_debris(root: Path, existed: set[Path]) -> None:
    """After a usage error: the job's log folder, then each folder the job made that is now empty."""
    job = _task.get("hydra_dir")
    if job and Path(job).is_dir() and Path(job).resolve().is_relative_to(root.resolve()):
        shutil.rmtree(job, ignore_errors=True)
    for folder in reversed(_folders_a_job_may_make(root)):
        if folder not in existed and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()


def hydra_exit(main: Callable[[], None], argv: list[str] | None = None) -> int:
    """Run a `@hydra.main` function and return its exit code under the project's convention.

    `--wait` on the command line becomes the override `wait=true`. Hydra ends a composition error
    (an unknown group, a bad override) with exit 1 before the task runs: that is a usage error, 2.
    """
    argv = sys.argv if argv is None else argv
    argv[:] = ["wait=true" if a == WAIT_FLAG else a for a in argv]
    root = Path(_output_root(argv[1:])).absolute()
    existed = {p for p in _folders_a_job_may_make(root) if p.exists()}
    logs_before = set((root / "hydra").glob("*"))
    problem = unwritable_output_root(argv[1:])
    if problem is not None:
        error_line(f"{problem}; choose a folder this user can write")
        return int(ExitCode.USAGE)
    real, sys.stderr = sys.stderr, _HeldStream(sys.stderr)
    try:
        main()
        code = int(ExitCode.OK)
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
        code = int(ExitCode.USAGE) if code == 1 and not _task["started"] else code
    finally:
        held = sys.stderr.release() if isinstance(sys.stderr, _HeldStream) and sys.stderr.holding else ""
        sys.stderr = real
    io_error = os_error_line(held) if code == ExitCode.USAGE else None
    if io_error:  # Hydra could not write its log folder (a full disk): not the command line's fault
        code = int(ExitCode.RUN_FAILED)
        error_line(f"{io_error}, writing Hydra's log folder under {root / 'hydra'}; nothing ran")
        for log_folder in set((root / "hydra").glob("*")) - logs_before:
            shutil.rmtree(log_folder, ignore_errors=True)
    elif held and code == ExitCode.USAGE:
        error_line(condensed_hydra_error(held))
    elif held:
        real.write(held)
    if code == ExitCode.USAGE or io_error:
        _remove_debris(root, existed)
    return code


def os_error_line(text: str) -> str | None:
    """The last `OSError: [Errno N] reason` line of a traceback, or None: an I/O failure, not a config error."""
    lines = [line.strip() for line in text.splitlines() if re.match(r"\s*\w*Error: \[Errno \d+\]", line)]
    return lines[-1] if lines else None

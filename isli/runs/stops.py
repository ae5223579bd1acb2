"""Stop signals: Ctrl-C (SIGINT) and SIGTERM, which a scheduler sends at a time limit or on pre-emption, end a run
`interrupted` and resumable; a stop that arrived while XLA compiled is raised at the loop's next chance."""
from __future__ import annotations

_stops: list[int] = []  # the stop signals that arrived in this process (SIGINT, SIGTERM)


class Terminated(KeyboardInterrupt):
    """SIGTERM, which a scheduler sends at a time limit or on pre-emption: it stops a run the way Ctrl-C does."""


def _stop_exception(signum: int) -> KeyboardInterrupt:
    import signal

    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _raise_stop(signum, frame):
    _stops.append(signum)
    raise _stop_exception(signum)


def stop_on_signals() -> None:
    """Ctrl-C raises KeyboardInterrupt (unless the shell started the process with SIGINT ignored, as it does a
    background job) and SIGTERM raises Terminated in the main thread, so the run's record ends
    `interrupted` and resumes, instead of the process dying with its record left `running`; each signal is also
    remembered for raise_if_stopped. Only the main thread may set a handler."""
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not where the shell ignores it
            signal.signal(signal.SIGINT, _raise_stop)
        signal.signal(signal.SIGTERM, _raise_stop)


def raise_if_stopped() -> None:
    """Raise the stop a signal asked for, at the loop's next chance. While XLA compiles, Python runs a signal
    handler inside whatever callback the compiler calls (JAX's gc callback among them), which prints the
    exception and drops it: without this, a Ctrl-C during compilation was lost in 3 of 5 tries."""
    if _stops:
        raise _stop_exception(_stops[0])


def is_deferred_stop(err: BaseException | None) -> bool:
    """A stop signal's exception that a callback dropped (see raise_if_stopped, which raises it again)."""
    return isinstance(err, KeyboardInterrupt) and bool(_stops)

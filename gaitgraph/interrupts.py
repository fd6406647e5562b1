"""SIGINT and SIGTERM as one exception, so a long command can stop cleanly on either.

Inside :class:`signals_as_interrupts` a SIGINT or SIGTERM raises :class:`Interrupted` in
the main thread (SIGTERM would otherwise end the process at once, without closing files
or stopping workers); once the command has caught it (:meth:`~signals_as_interrupts.acknowledge`)
later ones are ignored while it cleans up, so a second Ctrl-C cannot leave worker
processes behind. The exit code is the shell's convention, 128 + signal number: 130 for
SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import multiprocessing.util
import os
import shlex
import signal
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

__all__ = [
    "Interrupted",
    "exit_code",
    "exit_now",
    "rerun_command",
    "resume_command",
    "signals_as_interrupts",
]


class Interrupted(KeyboardInterrupt):
    """The command was asked to stop by ``signum`` (SIGINT or SIGTERM)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def exit_code(exc: BaseException | None) -> int:
    """128 + the signal number: 143 for SIGTERM, 130 for SIGINT or a plain KeyboardInterrupt."""
    signum = getattr(exc, "signum", signal.SIGINT)
    return 128 + int(signum)


def exit_now(code: int) -> None:
    """Leave the process at once with ``code``, after flushing stdout and stderr.

    For the end of an interrupted command, once its own files are closed and its workers
    stopped: the interpreter's normal shutdown (tearing down torch, pyro, pybullet
    modules) takes about 2 s on a loaded 2-core machine, which an interrupted user should
    not wait for. Not for library code: it skips ``atexit`` handlers and ``finally`` blocks.
    """
    # The finalisers multiprocessing runs at a normal exit (exit priority >= 0), which
    # os._exit skips: they unlink and unregister the named semaphores of a stopped
    # process pool's queues, which the resource tracker (it outlives us) otherwise
    # reports as leaked ("There appear to be 5 leaked semaphore objects").
    multiprocessing.util._run_finalizers(0)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


class signals_as_interrupts:  # noqa: N801 (used like a function: ``with signals_as_interrupts():``)
    """Context manager: SIGINT/SIGTERM raise :class:`Interrupted` (see the module).

    An exception raised from a signal handler can land in a finaliser (``__del__``, a
    weakref callback), where Python prints and drops it, and the command would run on as
    if never interrupted; so until the command has caught the interrupt, it is raised
    again every ``retry_s``. A signal (or a retry) never raises while an exception is
    being handled (the command's ``except``/``finally`` clean-up, a ``SystemExit`` on its
    way out) or inside :meth:`deferred`: it waits until that is over. :meth:`acknowledge`
    stops the retries and ignores further signals for good.
    """

    _SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, retry_s: float = 0.25) -> None:
        self.retry_s = retry_s
        self._previous: dict[int, object] = {}
        self._acknowledged = False
        self._deferring = 0
        self._pending: int | None = None

    def _raise(self) -> None:
        signal.setitimer(signal.ITIMER_REAL, self.retry_s)  # again, unless acknowledged
        raise Interrupted(self._pending)

    def _busy(self) -> bool:
        """A deferred block runs, or an exception is being handled (an ``except`` or
        ``finally`` block, an ``__exit__``: the clean-up of an interrupt, or a
        ``SystemExit`` on its way out): raising now would cut it short."""
        return bool(self._deferring) or sys.exc_info()[1] is not None

    def _handle(self, signum, _frame) -> None:
        if self._acknowledged:
            return  # already stopping: let the clean-up finish
        if self._pending is None:
            self._pending = signum
        if self._busy():
            signal.setitimer(signal.ITIMER_REAL, self.retry_s)  # raise once it is done
            return
        self._raise()

    def _retry(self, _signum, _frame) -> None:
        if self._pending is None or self._acknowledged:
            return
        if self._busy():
            signal.setitimer(signal.ITIMER_REAL, self.retry_s)
            return
        self._raise()

    def received(self, exc: KeyboardInterrupt) -> Interrupted:
        """``exc`` as the :class:`Interrupted` of the signal this block received.

        A library that waits in compiled code can catch the handler's :class:`Interrupted`
        and raise a plain ``KeyboardInterrupt`` instead (Ray's ``ray.wait`` and
        ``ray.get`` do), which loses the signal: a SIGTERM would exit as 130, not 143, and
        ``except Interrupted`` would miss it. Commands therefore catch ``KeyboardInterrupt``
        and ask this."""
        if isinstance(exc, Interrupted):
            return exc
        return Interrupted(self._pending if self._pending is not None else signal.SIGINT)

    def acknowledge(self) -> None:
        """The command has caught the interrupt: stop raising it, ignore further signals."""
        self._acknowledged = True
        signal.setitimer(signal.ITIMER_REAL, 0)

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """A block a signal must not cut in two (writing one record): the signal raises
        when the block ends."""
        self._deferring += 1
        try:
            yield
        finally:
            self._deferring -= 1
            if not self._deferring and self._pending is not None and not self._acknowledged:
                self._raise()

    def __enter__(self) -> signals_as_interrupts:
        for signum in self._SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        self._previous[signal.SIGALRM] = signal.signal(signal.SIGALRM, self._retry)
        return self

    def __exit__(self, *exc) -> None:
        signal.setitimer(signal.ITIMER_REAL, 0)
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def resume_command(argv: Sequence[str] | None = None, extra: Sequence[str] = ()) -> str:
    """The command line that was run (``gaitgraph`` + ``argv``, default ``sys.argv[1:]``)
    with ``--resume`` added and ``extra`` options appended, quoted for a POSIX shell."""
    args = list(sys.argv[1:] if argv is None else argv)
    if "--resume" not in args:
        args.append("--resume")
    return shlex.join(["gaitgraph", *args, *extra])


def rerun_command(argv: Sequence[str] | None = None) -> str:
    """The command line that was run, without ``--resume`` (for a run that saved nothing
    to resume from), quoted for a POSIX shell."""
    args = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--resume"]
    return shlex.join(["gaitgraph", *args])

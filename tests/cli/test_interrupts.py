"""SIGINT/SIGTERM as an exception (gaitgraph.interrupts), with real signals to this process."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from gaitgraph.interrupts import Interrupted, exit_code, resume_command, signals_as_interrupts


def _signal_soon(signum: int, after_s: float = 0.1) -> threading.Timer:
    timer = threading.Timer(after_s, os.kill, (os.getpid(), signum))
    timer.start()
    return timer


def _wait_for_interrupt(timeout_s: float = 2.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(0.01)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_raises_interrupted_with_the_shell_exit_code(signum, code):
    with signals_as_interrupts() as signals:
        _signal_soon(signum)
        with pytest.raises(Interrupted) as info:
            _wait_for_interrupt()
        signals.acknowledge()
    assert info.value.signum == signum and exit_code(info.value) == code
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # restored


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_re_raised_as_a_plain_keyboard_interrupt_keeps_its_signal(signum, code):
    # what Ray's ray.wait / ray.get do with the handler's Interrupted (seen on a real
    # two-node cluster: `train rl --executor ray` missed `except Interrupted`)
    def wait_like_ray() -> None:
        try:
            _wait_for_interrupt()
        except KeyboardInterrupt:
            raise KeyboardInterrupt from None

    with signals_as_interrupts() as signals:
        _signal_soon(signum)
        try:
            wait_like_ray()
        except KeyboardInterrupt as caught:
            signals.acknowledge()
            plain = caught
        else:
            pytest.fail("the signal did not interrupt")
    assert type(plain) is KeyboardInterrupt  # the signal is not in the exception itself
    received = signals.received(plain)
    assert isinstance(received, Interrupted) and received.signum == signum
    assert exit_code(received) == code
    interrupted = Interrupted(signal.SIGTERM)
    assert signals.received(interrupted) is interrupted  # an Interrupted stays itself


def test_after_acknowledge_further_signals_are_ignored_during_clean_up():
    with signals_as_interrupts() as signals:
        _signal_soon(signal.SIGINT)
        with pytest.raises(Interrupted):
            _wait_for_interrupt()
        signals.acknowledge()
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # the retries stopped
        raised = []
        try:
            _signal_soon(signal.SIGINT, 0.01).join()
            time.sleep(0.3)  # longer than retry_s (0.25 s): a retry would have fired
        except Interrupted as exc:
            raised.append(exc)
        assert raised == []  # neither this signal nor a retry raised
        assert signal.getsignal(signal.SIGINT) == signals._handle  # ours saw it, not Python's
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)  # and armed no retry


def test_retries_and_further_signals_wait_while_the_interrupt_is_handled():
    """A command that does not acknowledge: its except clause still runs to its end."""
    cleaned = False
    with signals_as_interrupts(retry_s=0.02):
        try:
            _signal_soon(signal.SIGINT)
            _wait_for_interrupt()
        except Interrupted:
            _signal_soon(signal.SIGTERM, 0.01).join()
            time.sleep(0.2)  # ten retry periods and a second signal: none raises here
            cleaned = True
    assert cleaned


def test_a_signal_inside_a_deferred_block_raises_when_the_block_ends():
    with signals_as_interrupts() as signals:
        with pytest.raises(Interrupted):
            with signals.deferred():
                _signal_soon(signal.SIGINT, 0.01).join()
                time.sleep(0.1)
                finished_block = True
        signals.acknowledge()
    assert finished_block


class _SlowFinaliser:
    def __del__(self) -> None:
        time.sleep(0.5)  # the signal arrives here, and Python drops what __del__ raises


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_an_interrupt_swallowed_by_a_finaliser_is_raised_again():
    with signals_as_interrupts(retry_s=0.1) as signals:
        obj = _SlowFinaliser()
        _signal_soon(signal.SIGINT, 0.05)
        started = time.monotonic()
        with pytest.raises(Interrupted):
            del obj  # the first Interrupted is lost in __del__
            _wait_for_interrupt()
        signals.acknowledge()
    assert time.monotonic() - started < 1.5


def test_resume_command_adds_resume_once_and_quotes():
    assert resume_command(["evaluate", "--out", "my dir"]) == (
        "gaitgraph evaluate --out 'my dir' --resume"
    )
    assert resume_command(["train", "ga", "--resume"]) == "gaitgraph train ga --resume"

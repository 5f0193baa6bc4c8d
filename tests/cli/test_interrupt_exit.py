"""An interrupted study exits 1, whenever the SIGINT arrives: the exit-status decision and the SIGINT record.

Tune's own SIGINT handler leaves no trace once `fit()` returns and stays installed after a run
that no signal interrupted, so a SIGINT during Tune's wind-down or the summary was swallowed
and the run exited 0. The runner records every SIGINT itself (`InterruptRecord`) and decides the
exit status from that record and the trials (`exit_status`). The real subprocess is
`tests/studies/test_study_run.py::test_interrupt_stops_with_a_resume_hint`.
"""

import os
import signal

import pytest
from ray.tune.tune import _setup_signal_catching

from rl_tp.cli.runner import TUNE_SIGINT_SWITCH, InterruptRecord, exit_status


@pytest.fixture
def handlers():
    """Restore the process's SIGINT and SIGUSR1 handlers (Tune leaves its SIGUSR1 one installed)."""
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGUSR1)}
    yield
    for number, handler in saved.items():
        signal.signal(number, handler)


@pytest.mark.parametrize(
    ("interrupted", "failed", "unfinished", "status"),
    [
        (False, 0, 0, 0),
        (True, 0, 0, 1),  # SIGINT as the last trial finished: still interrupted
        (True, 0, 2, 1),
        (False, 0, 1, 1),  # unfinished without a SIGINT (e.g. Tune stopped on SIGUSR1)
        (False, 1, 0, 1),
        (True, 1, 1, 1),
    ],
)
def test_exit_status_is_0_only_for_a_study_that_ran_to_its_end(interrupted, failed, unfinished, status):
    assert exit_status(interrupted, failed, unfinished) == status


def test_a_sigint_during_fit_is_recorded_and_stops_tune_gracefully(handlers, monkeypatch):
    monkeypatch.delenv(TUNE_SIGINT_SWITCH, raising=False)
    # Whatever the process had: Python's default, or SIG_IGN where a shell started it in the background.
    before = signal.getsignal(signal.SIGINT)
    with InterruptRecord() as interrupt:
        assert os.environ[TUNE_SIGINT_SWITCH] == "1"
        tune_stopped = _setup_signal_catching()  # what `Tuner.fit()` does first
        assert signal.getsignal(signal.SIGINT) == interrupt._on_sigint, "Tune replaced the runner's SIGINT handler"
        signal.raise_signal(signal.SIGINT)
        assert interrupt.received and tune_stopped.is_set()
        with pytest.raises(KeyboardInterrupt):  # a second Ctrl-C skips the graceful stop, as with Tune's own
            signal.raise_signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before  # the runner's handler is gone again
    assert TUNE_SIGINT_SWITCH not in os.environ


def test_a_sigint_after_fit_returned_is_recorded(handlers):
    """Tune's handler is still installed after `fit()` (no SIGINT came): the SIGINT is not lost."""
    with InterruptRecord() as interrupt:
        _setup_signal_catching()
        signal.raise_signal(signal.SIGINT)  # during the summary
    assert interrupt.received
    assert exit_status(interrupt.received, failed=0, unfinished=0) == 1


def test_a_sigint_before_tune_runs_raises_keyboard_interrupt(handlers, monkeypatch):
    monkeypatch.setenv(TUNE_SIGINT_SWITCH, "0")
    signal.signal(signal.SIGUSR1, signal.SIG_DFL)  # no Tune run in this process has installed its handler
    with pytest.raises(KeyboardInterrupt), InterruptRecord() as interrupt:
        signal.raise_signal(signal.SIGINT)
    assert interrupt.received
    assert os.environ[TUNE_SIGINT_SWITCH] == "0"

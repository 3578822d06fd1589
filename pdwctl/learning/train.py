"""The one trial loop both learners run: trials, progress, and Ctrl-C that keeps what is done.

learn-gait and train-fal differ in what a trial is and when learning is over; how the trials
are driven is the same, and is written here once:

- the first Ctrl-C (``interrupt.graceful_interrupt``) stops after the trial in hand;
- a second one, mid-trial, puts the learner back as it was before that trial
  (``snapshot``/``restore``) and stops: the result holds only whole trials;
- ``on_trial`` (the progress bar) sees every trial; a KeyboardInterrupt it raises stops the
  loop as Ctrl-C does;
- ``after`` runs once a trial is recorded (the settled check, a validation) and says whether
  learning is over; a second Ctrl-C inside it stops, keeping the trials done.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..interrupt import graceful_interrupt

OnTrial = Callable[[int, float, int, bool], None]


def run_trials(
    first: int,
    last: int,
    trial: Callable[[int], tuple[float, int, bool]],
    snapshot: Callable[[], Any],
    restore: Callable[[Any], None],
    after: Callable[[int], bool],
    on_trial: OnTrial | None = None,
) -> bool:
    """Trials ``first`` … ``last − 1`` (0-based): ``trial(i)`` runs and records one and
    returns (return, steps, success); ``after(i)`` says whether to stop early. Returns True
    when Ctrl-C (or ``on_trial``) interrupted the loop."""
    with graceful_interrupt() as stop:
        for i in range(first, last):
            if stop.requested:
                return True
            saved = snapshot()
            try:
                ret, steps, success = trial(i)
            except KeyboardInterrupt:  # a second Ctrl-C, mid-trial: keep the trials done
                restore(saved)
                return True
            if on_trial:
                try:
                    on_trial(i + 1, ret, steps, success)
                except KeyboardInterrupt:
                    stop.requested = True
            try:
                if after(i):
                    return False
            except KeyboardInterrupt:  # a second Ctrl-C, in the check: the trials are kept
                return True
    return False

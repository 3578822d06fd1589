"""The application layer, between the command line (or a sweep, or reproduce) and the
physics and learners below.

- ``commands``: one object per command that makes a result file (simulate, find-gait,
  learn-gait, train-fal, evaluate). It reads its inputs, runs, writes its file, and gives
  its headline; the CLI, the sweep runner and reproduce all go through it, so a sweep's run
  file is the file the command writes, with the same headline.
- ``core``: what the commands compute beyond the learners, and the one writer of each kind
  of result file.

Nothing is imported here: ``import pdwctl.app`` stays light for the command line's start.
"""

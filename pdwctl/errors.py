"""The exceptions pdwctl raises, one hierarchy so callers can catch what they handle, and the
exit code of each: the table the README prints (``EXIT_CODES``).

PdwctlError
├── ConfigError          an experiment, sweep or calibration file that does not validate
├── OutputPathError      an output path that cannot take a result (checked first)
├── NotAchievedError     the command ran, but did not achieve what it is for
│   └── NoGaitError      no gait: none near the start, or none learned within the trials
├── ResultFileError      a result file that is missing, foreign or lacks what is needed
├── MissingExtraError    an optional dependency is not installed
├── ImageError           bytes that are not a valid controller image, or values it cannot hold
├── RunsFailedError      some runs of a sweep or a reproduction failed
├── WriteError           a file that could not be written (disk full); the old file kept
├── FirmwareBuildError   the C firmware could not be built (no C compiler, or it failed)
├── SchedulerError       --scheduler: no Dask scheduler answers at that address
├── RunInterruptedError  a stop signal cut the run short; the message says what was kept
└── LinkError            the serial link (deploy, flash, monitor)
    ├── NoAnswerError
    ├── VerifyMismatchError
    ├── VersionRefusedError
    ├── DeviceRefusedError
    ├── PortError
    └── NoTelemetryError
"""

from __future__ import annotations

USAGE = 2  # click's own code for a command line it cannot parse
INTERRUPTED = 130  # Ctrl-C: stopped cleanly, what was done is kept
HUNG_UP = 129  # SIGHUP: as Ctrl-C
TERMINATED = 143  # SIGTERM: as Ctrl-C
INTERNAL = 70  # a bug in pdwctl (BSD's EX_SOFTWARE): one line, -v for the traceback
BROKEN_PIPE = 141  # 128 + SIGPIPE: what a shell reports for a command a closed pipe stopped


class PdwctlError(Exception):
    """Base of every error pdwctl reports to a user; its message is meant for them."""

    exit_code = 1


class ConfigError(PdwctlError):
    """One line per problem, each as ``file:line:column: field.path: message``."""

    exit_code = 1

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems))

    def __reduce__(self) -> tuple:
        # rebuilt from its problems, not its message, when it crosses a process boundary
        return (type(self), (self.problems,))


class OutputPathError(PdwctlError):
    """A result could not be written where asked: checked before the work starts."""

    exit_code = 1


class NotAchievedError(PdwctlError):
    """The command ran to its end without reaching what it is for (its output says why)."""

    exit_code = 3


class NoGaitError(NotAchievedError):
    exit_code = 3


class ResultFileError(PdwctlError):
    exit_code = 4


class MissingExtraError(PdwctlError):
    exit_code = 5


class ImageError(PdwctlError):
    """A value that cannot be encoded, or bytes that are not a valid image."""

    exit_code = 6


class RunsFailedError(PdwctlError):
    exit_code = 7


class WriteError(PdwctlError):
    """A result that could not be written (disk full, I/O error); the old file is kept."""

    exit_code = 8


class FirmwareBuildError(PdwctlError):
    """``emulate --firmware``: no C compiler, or the firmware did not compile."""

    exit_code = 9


class SchedulerError(PdwctlError):
    """``--scheduler``: the address is not one, or no Dask scheduler answers there."""

    exit_code = 16


class RunInterruptedError(PdwctlError):
    """A stop signal (Ctrl-C, SIGTERM, SIGHUP) cut the run short: the message says what was
    written and how to go on. Its exit status is 128 + the signal (``interrupt.exit_status``),
    not a fixed code."""

    exit_code = INTERRUPTED


class LinkError(PdwctlError):
    """A serial-link failure; each kind has its own exit code and says what to check."""

    exit_code = 10


class NoAnswerError(LinkError):
    exit_code = 10


class VerifyMismatchError(LinkError):
    exit_code = 11


class VersionRefusedError(LinkError):
    exit_code = 12


class DeviceRefusedError(LinkError):
    exit_code = 13


class PortError(LinkError):
    exit_code = 14


class ProtocolError(LinkError):
    """A reply outside docs/protocol.md: shorter than its command's, or malformed."""

    exit_code = 17


class NoTelemetryError(LinkError):
    """The device acknowledged TELEMETRY but sent no frame."""

    exit_code = 15


EXIT_CODES: dict[int, str] = {
    0: "success",
    ConfigError.exit_code: "bad input: an experiment, sweep or calibration file (or an option "
    "value, or an output path) that does not validate; one line per problem, "
    "file:line:column: field: message",
    USAGE: "usage: an unknown command or option, or a missing argument",
    NotAchievedError.exit_code: "ran, but did not succeed: no gait near the start (find-gait), "
    "or none learned within the trials (learn-gait)",
    ResultFileError.exit_code: "a result file that is missing, not a pdwctl result, of another "
    "format version, damaged, holding what no result holds (links, references, a wrong shape "
    "or dtype), whose stored experiment does not validate or disagrees with its tables, or "
    "without what the command needs (plot: nothing to draw)",
    MissingExtraError.exit_code: "an optional dependency is not installed (the message says "
    "which extra)",
    ImageError.exit_code: "not a valid controller image, or a policy the image cannot hold",
    RunsFailedError.exit_code: "some runs of a sweep or a reproduction failed (summary.csv and "
    "the message say which)",
    WriteError.exit_code: "a file could not be written (disk full, quota, I/O error, read-only "
    "mount): a result, figure, image, summary or YAML; the old file is kept and no temporary "
    "file is left",
    FirmwareBuildError.exit_code: "emulate --firmware: no C compiler on PATH (cc or gcc), or "
    "the firmware did not compile (the compiler's first error is shown)",
    NoAnswerError.exit_code: "the device did not answer, or the line dropped",
    VerifyMismatchError.exit_code: "the device's CRC or read-back differs from the image",
    VersionRefusedError.exit_code: "the device refused the image's format version",
    DeviceRefusedError.exit_code: "the device refused a request",
    PortError.exit_code: "the port cannot be opened (no such device, a dangling link, permissions)",
    NoTelemetryError.exit_code: "monitor: the device sent no telemetry frame",
    ProtocolError.exit_code: "the device answered outside docs/protocol.md (a reply shorter "
    "than its command's); the message says what may have taken effect",
    SchedulerError.exit_code: "sweep or reproduce --scheduler: not an address, or no Dask "
    "scheduler answers there",
    INTERNAL: "an internal error (a bug in pdwctl): one line; rerun with -v for the traceback",
    HUNG_UP: "hung up (SIGHUP: the terminal or session closed); as for 130",
    INTERRUPTED: "interrupted (Ctrl-C); what was done is kept, and the message says how to resume",
    TERMINATED: "terminated (SIGTERM); as for 130",
    BROKEN_PIPE: "the reader of the output went away (`pdwctl show FILE` piped into `head`): "
    "no message, as for any command a closed pipe stops",
}

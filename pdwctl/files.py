"""Files written whole or not at all, and output paths checked before the work.

Every file pdwctl writes (results, figures, GIFs, images, CSV, JSON) is created at a unique
temporary name beside its target and renamed onto it when complete (``replacing``), so a
failure or Ctrl-C leaves the old file and nothing else. Output paths are checked before any
work starts (``check_writable``, ``check_folder``), so a long run never ends unable to write.
Light on purpose (no h5py, no NumPy): `pdwctl schema` uses it at start-up.
"""

from __future__ import annotations

import contextlib
import glob
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def replacing(path: str | Path, suffix: str = ".part") -> Iterator[Path]:
    """A unique temporary name beside ``path`` for the block to create its file at; renamed
    onto ``path`` when the block ends without error, removed in every case: concurrent writers
    never share a temporary file, and a failure (or Ctrl-C) leaves the old file and nothing
    else. An OSError on the way (a full disk, a quota, an I/O error, a read-only mount), in
    the block's writes or the rename, is a WriteError naming ``path`` and saying what was
    kept: every writer meets the disk here, so none of them ends in a traceback.

    The name is reserved by ``mkstemp`` and its placeholder removed before the block, so the
    writer creates the file rather than truncating one: on ext4 a file truncated to zero has
    its data written out when it is closed (auto_da_alloc's heuristic for rewrites in place),
    15 ms for a 38 MB trajectory, 70 µs a compass step, for no safety that a new file needs.
    The rename over an existing result keeps its own write-out (a power cut keeps one whole
    file). The name carries this process's id, so no other writer can take it meanwhile."""
    target = Path(path)
    tmp: Path | None = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(target, suffix)
        fd, name = tempfile.mkstemp(
            prefix=f".{target.name}.{os.getpid()}.", suffix=suffix, dir=target.parent
        )
        os.close(fd)
        tmp = Path(name)
        tmp.unlink()
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except OSError as exc:
        raise write_error(target, exc) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)


def write_error(target: Path, exc: OSError) -> Exception:
    """The WriteError for a write of ``target`` that failed with ``exc``, in one line."""
    from .errors import WriteError

    kept = "the old file is kept" if target.exists() else "nothing was written"
    # h5py's own message runs over several lines of its internals: the errno says it
    reason = os.strerror(exc.errno) if exc.errno else " ".join(str(exc).split())
    return WriteError(f"{target}: could not write it ({reason}); {kept}")


def remove_stale_temporaries(target: Path, suffix: str = ".part") -> list[Path]:
    """Remove the temporaries that a killed writer of ``target`` left (SIGKILL, power loss):
    their names carry the writer's process id, and a live writer's are left alone."""
    removed = []
    prefix = f".{target.name}."
    for tmp in target.parent.glob(f"{glob.escape(prefix)}*{glob.escape(suffix)}"):
        pid = tmp.name[len(prefix) :].split(".", 1)[0]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


# the most a temporary name adds to a target's (``replacing``): ".", ".", a pid of up to 7
# digits, ".", mkstemp's 8 characters and the longest suffix used, ".part.png"
TEMP_OVERHEAD = 1 + 1 + 7 + 1 + 8 + len(".part.png")
PATH_MAX = 4096  # Linux's, bytes with the terminating NUL


def name_max(folder: Path) -> int:
    """The longest file name, in bytes, that the file system holding ``folder`` (or the
    nearest folder above it that exists) takes: 255 on the common ones."""
    try:
        there = folder
        while not there.exists() and there != there.parent:
            there = there.parent
        return int(os.pathconf(there, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def check_name(path: Path, option: str = "-o") -> None:
    """OutputPathError unless ``path`` can be a name pdwctl writes: text that encodes as
    UTF-8 (HDF5 takes no other name; a non-UTF-8 argument arrives as surrogate escapes),
    a last part that leaves room for the temporary name beside it within NAME_MAX, and a
    whole path within PATH_MAX, counted in bytes as encoded."""
    from .errors import OutputPathError

    text = str(path)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        shown = text.encode("utf-8", "backslashreplace").decode("ascii", "replace")
        raise OutputPathError(f"{shown}: not valid UTF-8; {option} wants a name in UTF-8") from None
    whole = len(os.fsencode(os.path.abspath(text))) + TEMP_OVERHEAD + 1
    if whole > PATH_MAX:
        raise OutputPathError(
            f"{text[:60]}…: the path is {whole - TEMP_OVERHEAD - 1} bytes; {option} takes "
            f"paths of at most {PATH_MAX - TEMP_OVERHEAD - 1} bytes"
        )
    p = Path(path)
    longest = name_max(p.parent) - TEMP_OVERHEAD
    size = len(os.fsencode(p.name))
    if size > longest:
        raise OutputPathError(
            f"{text[:60]}…: the name is {size} bytes; {option} takes names of at most "
            f"{longest} bytes here (the file system's {longest + TEMP_OVERHEAD}, less its "
            "temporary name's)"
        )


def check_writable(path: Path, option: str = "-o") -> None:
    """OutputPathError unless a result can be written at ``path``: a name pdwctl can write
    (``check_name``), not a folder, nothing there or a regular file (a device node, FIFO or
    socket is never replaced), and its folder, or the nearest folder above it that exists,
    takes a file (tried, then removed). Nothing is made: a command refused later leaves no
    empty folder behind. ``option`` names the command-line option in the message."""
    from .errors import OutputPathError

    p = Path(path)
    if str(path) in ("", ".") or p.name in ("", ".", ".."):
        raise OutputPathError(f"{str(path)!r}: not a file name ({option} wants a file path)")
    check_name(p, option)
    try:
        mode = os.stat(p).st_mode
    except (FileNotFoundError, NotADirectoryError):  # _probe says what stands in the way
        mode = None
    except OSError as exc:
        raise OutputPathError(f"{p}: cannot write a result here ({exc.strerror})") from None
    if mode is not None and stat.S_ISDIR(mode):
        raise OutputPathError(f"{p}: is a folder; {option} wants a file path")
    if mode is not None and not stat.S_ISREG(mode):
        raise OutputPathError(
            f"{p}: is {_kind(mode)}, not a regular file; {option} replaces only regular files"
        )
    _probe(p.parent, p, make=False)  # a folder is made when the result is written


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def check_folder(path: Path, option: str = "-o") -> None:
    """OutputPathError unless results can be written into the folder ``path``: not a file, and
    it, or the nearest folder above it that exists, takes a file (tried, then removed).
    Nothing is made: a command refused later leaves no empty folder behind."""
    from .errors import OutputPathError

    p = Path(path)
    check_name(p / "x", option)
    if p.exists() and not p.is_dir():
        raise OutputPathError(f"{p}: is a file; {option} wants a folder")
    _probe(p, p, make=False)


def _probe(folder: Path, named: Path, make: bool = True) -> None:
    """Write a file in ``folder`` (then removed), having made it if ``make`` (else in the
    nearest folder above it that exists); OutputPathError naming ``named``, the path the user
    gave, when a file stands where a folder must, or the folder takes no file."""
    from .errors import OutputPathError

    there = folder
    while not there.exists():
        there = there.parent
    if not there.is_dir():
        raise OutputPathError(f"{named}: {there} is a file, not a folder")
    try:
        if make:
            folder.mkdir(parents=True, exist_ok=True)
            there = folder
        fd, probe = tempfile.mkstemp(prefix=f".{named.name}.", suffix=".probe", dir=there)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputPathError(f"{named}: cannot write a result here ({exc.strerror})") from None


def atomic_write(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all (``replacing``)."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)

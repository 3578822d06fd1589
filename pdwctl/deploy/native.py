"""The C firmware built for this machine: ``firmware/hal_host.c`` and the core, compiled once
with the system C compiler and cached (``emulate --firmware`` runs it).

The build is keyed by a hash of every firmware source and the compiler's version, in the
cache folder the compiled physics uses, and is written under a temporary name and renamed:
two emulators starting at once never run half a binary.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import FirmwareBuildError

FIRMWARE = Path(__file__).resolve().parent / "firmware"
CORE = ("pdw_device.c", "pdw_proto.c", "pdw_store.c", "pdw_fis.c", "pdw_telemetry.c")
HOST_PORT = "hal_host.c"
FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")


def compiler() -> str | None:
    """The system C compiler: $CC, else cc or gcc on PATH."""
    cc = os.environ.get("CC")
    return shutil.which(cc) if cc else (shutil.which("cc") or shutil.which("gcc"))


def _cache_root() -> Path:
    from ..walker.runtime import settings

    return settings().cache_root


def host_firmware() -> Path:
    """The host build of the firmware, compiled now if this source and compiler have none."""
    cc = compiler()
    if cc is None:
        raise FirmwareBuildError(
            "emulate --firmware: no C compiler on PATH (cc or gcc; or set CC): the C firmware "
            "is built here, once, from pdwctl/deploy/firmware/"
        )
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    h = hashlib.sha256(version.encode())
    h.update(" ".join(FLAGS).encode())
    for f in sorted(FIRMWARE.iterdir()):
        if f.suffix in (".c", ".h"):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    out = _cache_root() / f"firmware-{h.hexdigest()[:16]}" / "pdw_host"
    if out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".pdw_host.", dir=out.parent)
    os.close(fd)
    sources = [str(FIRMWARE / f) for f in (HOST_PORT, *CORE)]
    done = subprocess.run(
        [cc, *FLAGS, f"-I{FIRMWARE}", *sources, "-o", tmp], capture_output=True, text=True
    )
    if done.returncode != 0:
        Path(tmp).unlink(missing_ok=True)
        first = next((ln for ln in done.stderr.splitlines() if "error" in ln), done.stderr)
        raise FirmwareBuildError(f"emulate --firmware: the C firmware did not compile: {first}")
    os.chmod(tmp, 0o755)
    os.replace(tmp, out)
    return out

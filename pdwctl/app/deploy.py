"""The deploy path's orchestration, between the command line and deploy/: what a file to
upload is (an image, or a result to export), the link to a device, the emulated device
with its faults, and the lines that report a flash."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any


def image_or_export(path: Path) -> bytes:
    """The bytes of an image file, or the image exported from a result file."""
    from .. import config
    from ..deploy.export import export_image
    from ..deploy.image import MAGIC, decode
    from ..errors import ImageError

    if not path.exists():
        raise config.ConfigError([f"{path}: no such file"])
    if path.is_dir():
        raise config.ConfigError([f"{path}: is a folder; give an image (.pdwc) or a result file"])
    if not path.is_file():
        raise config.ConfigError([f"{path}: not a regular file; give an image or a result file"])
    with path.open("rb") as fh:
        head = fh.read(8)
    if head[: len(MAGIC)] == MAGIC:
        data = path.read_bytes()
        try:
            decode(data)
        except ImageError as exc:  # the image's own fault, named by its file
            raise ImageError(f"{path}: {exc}") from None
        return data
    if head != b"\x89HDF\r\n\x1a\n":
        raise ImageError(
            f"{path}: not a controller image (no PDWC magic)"
            + ("" if path.suffix == ".pdwc" else " and not a result file (no HDF5 signature)")
        )
    return export_image(path)[0]


def dry_run_lines(image: bytes, port: str, baud: int, no_commit: bool, trace: bool) -> list[str]:
    """What a flash would send, without opening the port (--dry-run)."""
    from ..deploy import frames as fr
    from ..deploy.host import DATA_CHUNK
    from ..deploy.image import decode, stamp

    decode(image)
    stamped = stamp(image, 1)
    n_data = -(-len(stamped) // DATA_CHUNK)
    lines = [
        f"dry run: {port} at {baud} baud would get HELLO, BEGIN ({len(stamped)} bytes), "
        f"{n_data} DATA frames, END, {-(-len(stamped) // 120)} READs"
        + ("" if no_commit else ", COMMIT")
        + " (generation: one above the device's)"
    ]
    if trace:
        lines.append(fr.hexdump(">", fr.encode_frame(fr.HELLO, 1)))
    return lines


def connect(
    port: str,
    baud: int,
    timeout: float,
    retries: int,
    trace: Callable[[str], None] | None = None,
) -> Any:
    """A Host on the serial line at ``port`` (PortError if it cannot be opened)."""
    from ..deploy.host import Host, open_port

    link = open_port(port, baud, timeout)
    return Host(link, baud=baud, timeout=timeout, retries=retries, trace=trace)


def flashed_line(res: dict[str, Any]) -> str:
    state = f"active slot {res['active']}" if res["active"] is not None else "not committed"
    return (
        f"flashed {res['bytes']} bytes to slot {res['slot']}, generation "
        f"{res['generation']}, CRC-32 {res['crc32']:08x}, verified; {state}; "
        f"{res['resends']} resends"
    )


def emulate(
    link: Path,
    faults: tuple,
    flash_file: Path | None,
    duration: float | None,
    experiment: Path | None,
    speed: float,
    firmware: bool,
    say: Callable[[str], None],
) -> None:
    """Serve the device side of docs/protocol.md at ``link``: the Python device, or the C
    firmware (built once), behind ``faults`` (drop, corrupt, delay, cut_after, silent)."""
    from ..deploy.device import Device, Faults, Flash, check_flash_file
    from ..deploy.emulator import check_link, load_robot, serve, serve_firmware

    exp = load_robot(experiment)  # a given robot is checked now, the default at the first stream
    check_link(link)
    if flash_file is not None:
        check_flash_file(flash_file)
    injected = Faults(*faults)
    if firmware:  # built (or found in the cache) before the link appears
        say(f"emulating the controller at {link} with the C firmware")
        serve_firmware(link, injected, flash_file, stop_after=duration, experiment=exp, speed=speed)
        return
    say(f"emulating the controller at {link}")
    serve(
        link,
        injected,
        Device(Flash(path=flash_file)),
        stop_after=duration,
        experiment=exp,
        speed=speed,
    )


def monitor(
    link: tuple[str, int, float, int],
    output: Path,
    experiment: Path | None,
    period: int,
    duration: float,
    wait: float,
    on_frames: Callable[[int, float], None],
) -> tuple[int, float, list[str], bool]:
    """Record the TELEMETRY stream of the device at ``link`` (port, baud, timeout, retries)
    and the image it runs into ``output`` (kind telemetry), the robot and the output checked
    before the port is opened: the frames received, the seconds they span by the device's clock, the
    warnings (what went wrong, a stream that stopped early), and whether a stop signal cut
    the record short (it is kept)."""
    from .. import config, files
    from ..deploy.host import monitor as record
    from ..deploy.telemetry import parse
    from .core import write_telemetry_file

    exp = config.load_experiment(experiment or config.bundled_experiment("paper-flat"))
    files.check_writable(output)
    host = connect(*link)
    image = host.active_image()
    payloads, problems = record(host, period, duration, on_frames, wait)
    records = [parse(p) for p in payloads]
    write_telemetry_file(output, exp, records, image)
    span = (records[-1]["time_ms"] - records[0]["time_ms"] + period) / 1000
    warnings = [f"warning: {p}; the {len(records)} frames received are kept" for p in problems]
    if span < duration - 1e-9:
        warnings.append(
            f"warning: the stream stopped after {span:g} s of the {duration:g} s asked for "
            f"(no frame for {wait:g} s)"
        )
    return len(records), span, warnings, any(p.startswith("interrupted") for p in problems)


def port_lines() -> list[str]:
    """The serial ports this machine has, a line each (device, description)."""
    from serial.tools import list_ports

    return [f"{p.device}\t{p.description}" for p in list_ports.comports()]

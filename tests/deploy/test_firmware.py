"""The device side in C: the two-slot image store (pdw_store) under power cuts.

The store and a host harness (tests/deploy/firmware/store_harness.c, a simulated NOR flash
whose power can go after any byte it programs) are built with the system C compiler, with
warnings as errors and the address and undefined-behaviour sanitizers. Without a compiler the
tests skip, saying so.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.deploy.device import Device, Flash

FIRMWARE = ROOT / "pdwctl" / "deploy" / "firmware"
HARNESS = ROOT / "tests" / "deploy" / "firmware" / "store_harness.c"
CC = shutil.which("cc") or shutil.which("gcc")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CORE = ("pdw_device.c", "pdw_store.c", "pdw_proto.c", "pdw_telemetry.c", "pdw_fis.c")

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")


def _build(out: Path, *sources: str) -> Path:
    """A host program from firmware sources and harness files, strict and sanitized."""
    paths = [FIRMWARE / f if (FIRMWARE / f).exists() else HARNESS.parent / f for f in sources]
    subprocess.run(
        [
            CC,
            *STRICT,
            "-O1",
            "-g",
            "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all",
            f"-I{FIRMWARE}",
            f"-I{HARNESS.parent}",
            *map(str, paths),
            "-o",
            str(out),
        ],
        check=True,
    )
    return out


@pytest.fixture(scope="module")
def harness(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fw") / "store_harness"
    return _build(out, "pdw_store.c", "sim_flash.c", "store_harness.c")


@pytest.fixture(scope="module")
def images(tmp_path_factory) -> tuple[Path, Path]:
    """Two controller images of two different gaits, as `pdwctl export` writes them."""
    tmp = tmp_path_factory.mktemp("img")
    out = []
    for name in ("paper-flat", "kneed-walker"):
        gait, image = tmp / f"{name}.h5", tmp / f"{name}.pdwc"
        args = ["find-gait", name, "-o", str(gait)]
        assert CliRunner().invoke(app, args).exit_code == 0
        assert CliRunner().invoke(app, ["export", str(gait), "-o", str(image)]).exit_code == 0
        out.append(image)
    assert out[0].read_bytes() != out[1].read_bytes()
    return out[0], out[1]


def test_the_core_compiles_clean_as_c99_file_by_file(tmp_path):
    for source in (*CORE, "hal_host.c"):
        subprocess.run(
            [
                CC,
                *STRICT,
                "-Os",
                f"-I{FIRMWARE}",
                "-c",
                str(FIRMWARE / source),
                "-o",
                str(tmp_path / "x.o"),
            ],
            check=True,
        )


def test_the_lf2407a_skeleton_builds_with_the_core_against_its_host_stub(tmp_path):
    """hal_lf2407a.c has never met a TI compiler (nobody here has one): on the host it must
    at least compile clean and link with the core, every board call a stub that fails."""
    main = tmp_path / "main.c"
    main.write_text(
        "#include <stdint.h>\n"
        "void lf2407a_start(uint32_t);\nvoid lf2407a_sci_received(uint8_t);\n"
        "void lf2407a_millisecond(void);\n"
        "int main(void) { lf2407a_sci_received(0xA5u); lf2407a_millisecond();"
        " lf2407a_start(3u); return 0; }\n"
    )
    sources = [*CORE, "hal_lf2407a.c"]
    out = tmp_path / "skeleton"
    subprocess.run(
        [
            CC,
            *STRICT,
            "-Os",
            f"-I{FIRMWARE}",
            *(str(FIRMWARE / f) for f in sources),
            str(main),
            "-o",
            str(out),
        ],
        check=True,
    )
    assert subprocess.run([out]).returncode == 0


def test_a_power_cut_at_every_byte_of_an_upload_and_commit_boots_old_or_new(harness, images):
    """After an erase and each byte programmed (the data, then the commit mark), the power
    goes and the device boots: the old image, or the whole new one, never a mix or nothing."""
    old, new = images
    run = subprocess.run([harness, old, new], capture_output=True, text=True, check=True)
    lines = run.stdout.splitlines()
    verdicts = [line.split(": ")[1] for line in lines]
    size = new.stat().st_size
    assert len(lines) >= size + 4 + 1  # the erase, every byte and the mark were cut points
    assert set(verdicts) <= {"old", "new"}, sorted(set(verdicts))
    # the commit mark is written last: nothing before its last byte runs the new image
    assert verdicts[:-2] == ["old"] * (len(verdicts) - 2)
    assert lines[-1] == "uncut: new" and verdicts[-2] == "new"
    assert "runtime error" not in run.stderr  # UBSan


def _records(image: bytes) -> dict[int, int]:
    """Record type → offset of its payload."""
    at, out = 32, {}
    while at < len(image) - 4:
        kind, length = image[at], int.from_bytes(image[at + 2 : at + 4], "little")
        out[kind] = at + 4
        at += 4 + length
    return out


@pytest.mark.parametrize(
    "spoil",
    ["rule beyond its action set", "centres not increasing", "rules record cut short"],
)
def test_an_image_with_good_crcs_but_broken_records_never_boots(harness, images, tmp_path, spoil):
    """The harness makes both CRCs right again: only the records' structure is wrong."""
    image = bytearray(images[0].read_bytes())
    at = _records(bytes(image))
    if spoil == "rule beyond its action set":
        image[at[4] + 3 * 40] = 7  # 7 phi-hip actions: index 7 is past the end
    elif spoil == "centres not increasing":
        image[at[2] : at[2] + 2] = image[at[2] + 2 : at[2] + 4]
    else:
        image[at[4] - 2 : at[4]] = (242).to_bytes(2, "little")  # a record length the dims deny
    bad = tmp_path / "bad.pdwc"
    bad.write_bytes(bytes(image))
    said = subprocess.run([harness, "--boot", bad], capture_output=True, text=True, check=True)
    assert said.stdout.strip() == "active none"
    good = subprocess.run([harness, "--boot", images[0]], capture_output=True, text=True)
    assert good.stdout.strip() == "active 0"


@pytest.fixture(scope="module")
def proto(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fw") / "proto_harness"
    return _build(out, "pdw_store.c", "pdw_proto.c", "sim_flash.c", "proto_harness.c")


def test_1e5_random_and_mutated_frames_leave_the_c_parser_consistent(proto):
    """Under ASan and UBSan: no crash, no out-of-bounds access, the store's state and every
    reply well formed after every byte, pauses over the inter-byte gap included."""
    for seed in (1, 2):
        run = subprocess.run([proto, "--fuzz", "100000", str(seed)], capture_output=True, text=True)
        assert run.returncode == 0, run.stdout + run.stderr
        assert run.stdout.startswith("ok 100000 frames")


Chunks = list[tuple[int, bytes]]  # (arrival time in ms on the line's clock, the bytes)


def _session(images: tuple[Path, Path], rng) -> Chunks:
    """A host's session, and worse: two uploads with read-back and commits, a repeated seq,
    a bad CRC, garbage, a length over 128, bad lengths, an unknown command, a wrong
    generation, a reset, frames cut off and left (a host that went away) before a pause,
    and random frames."""
    import struct

    from pdwctl.deploy import frames as fr
    from pdwctl.deploy.image import stamp

    out: Chunks = []
    seq, now = [0], [0]

    def send(data: bytes, pause: int = 0) -> None:
        now[0] += pause if pause else int(rng.integers(0, 5))
        out.append((now[0], bytes(data)))

    def req(cmd: int, payload: bytes = b"", again: bool = False) -> None:
        if not again:
            seq[0] = (seq[0] + 1) & 0xFF
        send(fr.encode_frame(cmd, seq[0], payload))

    req(fr.HELLO)
    for gen, path in ((1, images[0]), (2, images[1])):
        image = stamp(path.read_bytes(), gen)
        crc = int.from_bytes(image[-4:], "little")
        req(fr.BEGIN, struct.pack("<II", len(image), crc))
        for at in range(0, len(image), 124):
            req(fr.DATA, struct.pack("<I", at) + image[at : at + 124])
            if at == 124:
                req(fr.DATA, struct.pack("<I", at) + image[at : at + 124], again=True)
        req(fr.END)
        for at in range(0, len(image), 120):
            req(fr.READ, struct.pack("<BIB", gen - 1, at, min(120, len(image) - at)))
        req(fr.COMMIT, struct.pack("<BI", gen - 1, gen + 7))  # the wrong generation
        req(fr.COMMIT, struct.pack("<BI", gen - 1, gen))
        req(fr.HELLO)
        send(fr.encode_frame(fr.DATA, 7, bytes(100))[:30])  # cut off: the host went away
        send(b"", pause=fr.GAP_MS + 1)
        req(fr.HELLO)  # the next host's first request after the pause is answered
    bad = bytearray(fr.encode_frame(fr.HELLO, 99))
    bad[-1] ^= 0xFF
    send(bad)
    send(b"\x00\xa5\x13\xa5\x5a\x01\x01\x00\xff" + bytes(rng.integers(0, 256, 40).tolist()))
    send(b"\xa5\x5a\x01\x01\x00\x80", pause=fr.GAP_MS + 1)  # a partial frame, 128 long
    send(fr.encode_frame(fr.HELLO, 200), pause=fr.GAP_MS)  # within the gap: swallowed
    send(fr.encode_frame(fr.HELLO, 201), pause=fr.GAP_MS + 1)  # after it: answered
    req(fr.BEGIN, b"\x01\x02\x03")
    req(fr.READ, struct.pack("<BIB", 0, 4090, 120))
    req(0x42)
    req(fr.TELEMETRY, struct.pack("<H", 0))
    req(fr.ABORT)
    req(fr.RESET)
    req(fr.HELLO)
    out.extend(_random_frames(rng, 300, now[0]))
    now[0] = out[-1][0]
    req(fr.HELLO)
    return out


def _random_frames(rng, count: int, now: int) -> Chunks:
    """``count`` random requests (small payloads, a third with one bit flipped), some cut
    short, garbage before some, and pauses over the gap before some of them."""
    from pdwctl.deploy import frames as fr

    cmds = np.array([1, 2, 3, 4, 5, 6, 7, 8, 0x10, 0x33])
    pool = rng.bytes(20 * count + 12)  # payloads and garbage are slices of it
    at = np.cumsum(rng.integers(0, 20, count))
    where = rng.random((count, 3))  # flip position, cut position, garbage length
    steps = np.where(
        rng.random(count) < 0.05,
        rng.integers(fr.GAP_MS - 2, 3 * fr.GAP_MS, count),
        rng.integers(0, 3, count),
    )
    out: Chunks = []
    for k, (cmd, seq, flip, cut, junk, bit) in enumerate(
        zip(
            rng.choice(cmds, count).tolist(),
            rng.integers(0, 256, count).tolist(),
            (rng.random(count) < 0.3).tolist(),
            (rng.random(count) < 0.05).tolist(),
            (rng.random(count) < 0.05).tolist(),
            rng.integers(0, 8, count).tolist(),
            strict=True,
        )
    ):
        start = int(at[k - 1]) if k else 0
        frame = bytearray(fr.encode_frame(cmd, seq, pool[start : int(at[k])]))
        if flip:
            frame[int(where[k, 0] * len(frame))] ^= 1 << bit
        if cut:
            frame = frame[: 1 + int(where[k, 1] * (len(frame) - 1))]
        if junk:
            frame = bytearray(pool[-12 : -12 + 1 + int(where[k, 2] * 11)] or b"\x00") + frame
        now += int(steps[k])
        out.append((now, bytes(frame)))
    return out


def _on_both(proto: Path, chunks: Chunks, dump: Path) -> tuple[list, list, Device]:
    """The replies of the C device (proto_harness) and of the Python emulator's, parsed, to
    the same bytes at the same times; and the Python device."""
    import struct

    from pdwctl.deploy import frames as fr

    timed = b"".join(struct.pack("<IH", t & 0xFFFFFFFF, len(b)) + b for t, b in chunks)
    run = subprocess.run([proto, "--stream", str(dump)], input=timed, capture_output=True)
    assert run.returncode == 0, run.stderr
    device, reader = Device(Flash()), fr.FrameReader()
    python = b"".join(device.handle(f) for t, b in chunks for f in reader.feed(b, t))
    return fr.FrameReader().feed(run.stdout), fr.FrameReader().feed(python), device


def _same_replies(c_frames: list, py_frames: list) -> None:
    from pdwctl.deploy import frames as fr

    assert len(c_frames) == len(py_frames)
    slots = 1 + 4 + 2 * 9  # status, then HELLO's fields before the firmware id
    for c, p in zip(c_frames, py_frames, strict=True):
        assert (c.cmd, c.seq, c.crc_ok) == (p.cmd, p.seq, p.crc_ok)
        if c.cmd == fr.HELLO | fr.REPLY:
            assert c.payload[:slots] == p.payload[:slots]
        else:
            assert c.payload == p.payload, (hex(c.cmd), c.payload.hex(), p.payload.hex())


def test_the_c_device_answers_a_session_as_the_python_emulator_does(proto, images, tmp_path):
    """The same bytes in at the same times, the same replies out, byte for byte (HELLO's
    firmware id aside), and the same flash afterwards."""
    from pdwctl.deploy import frames as fr

    chunks = _session(images, np.random.default_rng(5))
    dump = tmp_path / "flash.bin"
    c_frames, py_frames, device = _on_both(proto, chunks, dump)
    assert len(py_frames) > 300
    _same_replies(c_frames, py_frames)
    assert dump.read_bytes() == b"".join(bytes(m) for m in device.flash.mem)
    statuses = {p.payload[0] for p in py_frames if p.payload}
    assert {fr.OK, fr.BAD_CRC, fr.BAD_LEN, fr.BAD_IMAGE, fr.RANGE, fr.UNKNOWN} <= statuses
    hellos = [p.seq for p in py_frames if p.cmd == fr.HELLO | fr.REPLY]
    assert 200 not in hellos[: hellos.index(201)]  # the partial frame swallowed only its gap


FUZZ_FRAMES = int(100_000 * float(os.environ.get("PDWCTL_FUZZ_SCALE", "1")))


def test_1e5_random_frames_get_the_same_replies_from_both_devices(proto, tmp_path):
    """Differential fuzzing of the line: 10^5 random, mutated, cut-off and garbage-led
    requests with pauses, into the C firmware's parser and the Python emulator's; every reply
    the same, and the same flash afterwards."""
    chunks = _random_frames(np.random.default_rng(2026), FUZZ_FRAMES, 0)
    dump = tmp_path / "flash.bin"
    c_frames, py_frames, device = _on_both(proto, chunks, dump)
    assert len(py_frames) > FUZZ_FRAMES // 2
    _same_replies(c_frames, py_frames)
    assert dump.read_bytes() == b"".join(bytes(m) for m in device.flash.mem)


def test_c_telemetry_frames_are_the_emulators_byte_for_byte(tmp_path):
    """The same sample (the integers the device streams) gives the same 0x90 frame in C as
    in the Python emulator's packing (frames.encode_frame of telemetry's struct layout)."""
    import struct

    import numpy as np

    from pdwctl.deploy import frames as fr

    out = _build(
        tmp_path / "telemetry_harness",
        *("pdw_telemetry.c", "pdw_proto.c", "pdw_store.c", "sim_flash.c", "telemetry_harness.c"),
    )
    rng = np.random.default_rng(11)
    rows, want = [], []
    for k in range(500):
        t = int(rng.integers(0, 2**32))
        phase, leg, sw = int(rng.integers(1, 4)), int(rng.integers(0, 2)), int(rng.integers(0, 4))
        phi = [int(x) for x in rng.integers(-32768, 32768, 3)]
        acts = [int(x) for x in rng.integers(-32768, 32768, 6)]
        rows.append(" ".join(map(str, [k & 0xFF, t, phase, leg, *phi, sw, *acts])))
        payload = struct.pack("<IBB3hB6h", t, phase, leg, *phi, sw, *acts)
        want.append(fr.encode_frame(fr.TELEMETRY | fr.REPLY, k & 0xFF, payload).hex())
    run = subprocess.run([out], input="\n".join(rows), capture_output=True, text=True, check=True)
    assert run.stdout.split() == want


def test_the_host_port_alone_serves_a_pty_and_keeps_its_flash(tmp_path, images):
    """hal_host.c without pdwctl's proxy: `pdw_host --pty LINK` opens a pty of its own; a host
    flashes an image through it, and a second run boots it from the flash file."""
    import time

    from pdwctl.deploy.host import Host, open_port
    from pdwctl.deploy.native import host_firmware

    binary, link, flash = host_firmware(), tmp_path / "tty", tmp_path / "flash.bin"
    for run in range(2):
        proc = subprocess.Popen([str(binary), "--flash", str(flash), "--pty", str(link)])
        try:
            while not link.exists() and proc.poll() is None:
                time.sleep(0.02)
            port = open_port(str(link), 115200, 1.0)
            try:
                host = Host(port)
                if run == 0:
                    assert host.flash(images[0].read_bytes())["active"] == 0
                info = host.hello()
                assert info["firmware"] == "pdwctl-c 0.1" and info["active"] == 0
                assert info["slots"][0]["generation"] == 1
            finally:
                port.close()
        finally:
            proc.terminate()
            assert proc.wait(timeout=30) == 0
        assert not link.is_symlink()  # it removes its link on SIGTERM


def test_emulate_firmware_without_a_compiler_says_so(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    result = CliRunner().invoke(app, ["emulate", "--link", str(tmp_path / "tty"), "--firmware"])
    assert result.exit_code == 9, result.output
    assert "no C compiler on PATH" in result.stderr and "Traceback" not in result.output
    assert not (tmp_path / "tty").exists()

"""The serial protocol end to end: host and emulated device over real pseudo-terminals."""

from __future__ import annotations

import shlex
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bench import Bench
from conftest import EXPERIMENTS, ROOT
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.deploy import frames as fr
from pdwctl.deploy.device import Device, Faults, Flash
from pdwctl.deploy.host import DeviceRefusedError, Host, VersionRefusedError, open_port
from pdwctl.deploy.image import HEADER_SIZE, crc16_ccitt_false, crc32, decode, stamp
from pdwctl.errors import ImageError


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """Two different controller images (two gaits) and the policy file of the first."""
    tmp = tmp_path_factory.mktemp("img")
    out = []
    for name, s0 in (("a", None), ("b", "0.35")):
        exp = (EXPERIMENTS / "paper-flat.yaml").read_text()
        if s0:
            exp = exp.replace("theta1: 0.345", f"theta1: {s0}")
        (tmp / f"{name}.yaml").write_text(exp)
        gait = tmp / f"{name}.h5"
        assert (
            CliRunner()
            .invoke(app, ["find-gait", str(tmp / f"{name}.yaml"), "-o", str(gait)])
            .exit_code
            == 0
        )
        img = tmp / f"{name}.pdwc"
        assert CliRunner().invoke(app, ["export", str(gait), "-o", str(img)]).exit_code == 0
        out.append((gait, img.read_bytes()))
    return out


CC = shutil.which("cc") or shutil.which("gcc")


@pytest.fixture(
    params=[
        "python",
        pytest.param(
            "c", marks=pytest.mark.skipif(CC is None, reason="no C compiler: no C device to run")
        ),
    ]
)
def emulator(request):
    """`pdwctl emulate` as a subprocess, for each device: the Python emulator and the C
    firmware (``--firmware``, its host build behind the same fault proxy). Called as
    ``emulator(tmp_path, *options)``; returns the process and its link."""

    def start(tmp_path: Path, *args: str) -> tuple[subprocess.Popen, Path]:
        link = tmp_path / "tty"
        # a killed emulator leaves its link, pointing at a pty number that another test's
        # emulator may have been given since: waiting on that link would find the wrong device
        link.unlink(missing_ok=True)
        firmware = ["--firmware"] if request.param == "c" else []
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "pdwctl",
                "emulate",
                "--link",
                str(link),
                "--flash",
                str(tmp_path / "flash.bin"),
                *firmware,
                *args,
            ],
            cwd=ROOT,
            stderr=subprocess.PIPE,
            text=True,
        )
        # the link appears once the emulator has started (the C firmware built): a start can take
        # a while on a loaded machine, so wait for the link (or the process's end), not a time
        while not link.exists() and proc.poll() is None:
            time.sleep(0.05)
        assert link.exists(), proc.stderr.read()
        return proc, link

    start.device = request.param
    return start


def hello(link: Path) -> dict:
    port = open_port(str(link), 115200, 1.0)
    try:
        return Host(port).hello()
    finally:
        port.close()


def test_an_emulator_answers_without_loading_the_physics(tmp_path):
    """The Python device loads the simulator at its first TELEMETRY only: an emulator that
    takes uploads starts in 0.4 s rather than 0.8 s (the cut-anywhere test starts 31)."""
    code = (
        "import sys, threading, time\n"
        "from pathlib import Path\n"
        "from pdwctl.deploy.device import Faults\n"
        "from pdwctl.deploy.emulator import serve\n"
        "from pdwctl.deploy.host import Host, open_port\n"
        "link, stop = Path(sys.argv[1]), threading.Event()\n"
        "kw = {'stop': stop}\n"
        "t = threading.Thread(target=serve, args=(link, Faults()), kwargs=kw, daemon=True)\n"
        "t.start()\n"
        "while not link.exists(): time.sleep(0.01)\n"
        "port = open_port(str(link), 115200, 5.0)\n"
        "assert Host(port).hello()['firmware'].startswith('pdwctl-emulator')\n"
        "port.close(); stop.set(); t.join()\n"
        "heavy = ('numba', 'scipy', 'pdwctl.walker', 'pdwctl.config')\n"
        "print(','.join(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "tty")], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"loaded to answer HELLO: {out.stdout.strip()}"


def test_deploy_reads_back_identical_and_becomes_active(tmp_path, images, emulator):
    proc, link = emulator(tmp_path)
    try:
        result = CliRunner().invoke(app, ["deploy", str(images[0][0]), "--port", str(link)])
        assert result.exit_code == 0, result.output
        assert "verified; active slot 0" in result.stdout and "0 resends" in result.stdout
        info = hello(link)
        assert info["active"] == 0 and info["slots"][0]["generation"] == 1
        assert info["slots"][0]["committed"] == 1
    finally:
        proc.kill()


def test_a_corrupted_reply_costs_exactly_one_retry(tmp_path, images, emulator):
    proc, link = emulator(tmp_path, "--corrupt", "3")
    try:
        img = tmp_path / "a.pdwc"
        img.write_bytes(images[0][1])
        result = CliRunner().invoke(app, ["flash", str(img), "--port", str(link)])
        assert result.exit_code == 0, result.output
        assert "1 resends" in result.stdout
    finally:
        proc.kill()


def test_a_silent_device_fails_after_waiting_out_every_timeout(tmp_path, images, emulator):
    proc, link = emulator(tmp_path, "--silent")
    try:
        img = tmp_path / "a.pdwc"
        img.write_bytes(images[0][1])
        t0 = time.monotonic()
        result = CliRunner().invoke(
            app, ["flash", str(img), "--port", str(link), "--timeout", "0.3", "--retries", "2"]
        )
        took = time.monotonic() - t0
        assert result.exit_code == 10
        assert "is the robot powered and the cable on the SCI port?" in result.stderr
        assert took >= 3 * 0.3  # it waited out every stated timeout
        assert took < 60  # a bound on a hang, not a speed
    finally:
        proc.kill()


def request_stream(image: bytes) -> list[int]:
    """Byte offsets where each request frame of a flash ends (the host's side of the line)."""
    sizes = [8]  # HELLO
    sizes.append(8 + 8)  # BEGIN
    sizes += [8 + 4 + len(image[o : o + 124]) for o in range(0, len(image), 124)]
    sizes.append(8)  # END
    sizes += [8 + 6] * -(-len(image) // 120)  # READ
    sizes.append(8 + 5)  # COMMIT
    ends, total = [], 0
    for s in sizes:
        total += s
        ends.append(total)
    return ends


def flash_cli(image: Path, link: Path, *extra: str):
    return CliRunner().invoke(app, ["flash", str(image), "--port", str(link), *extra])


@pytest.mark.slow
def test_an_upload_cut_anywhere_leaves_the_previous_image(tmp_path, images, emulator):
    """Emulator subprocesses sharing one flash file: flash A, then cut B's upload at every
    frame boundary and inside every frame; after each cut the device boots A."""
    (_, a), (_, b) = images
    img_a, img_b = tmp_path / "a.pdwc", tmp_path / "b.pdwc"
    img_a.write_bytes(a)
    img_b.write_bytes(b)
    proc, link = emulator(tmp_path)
    try:
        assert flash_cli(img_a, link).exit_code == 0
    finally:
        proc.kill()
        proc.wait()
    ends = request_stream(b)
    cuts = sorted({0, *ends[:-1], *[e - 3 for e in ends], ends[-1] - 1})
    for cut in cuts:
        proc, link = emulator(tmp_path, "--cut-after", str(cut))
        try:
            result = flash_cli(img_b, link, "--timeout", "0.2", "--retries", "0")
            assert result.exit_code == 10, (cut, result.output)
        finally:
            proc.kill()
            proc.wait()
        rebooted = Device(Flash(path=tmp_path / "flash.bin"))  # power cycle
        assert rebooted.active == 0, cut
        gen, _, committed, valid = rebooted.slot_info(0)
        assert (gen, committed, valid) == (1, True, True), cut
    proc, link = emulator(tmp_path)
    try:
        result = flash_cli(img_b, link)
        assert result.exit_code == 0 and "active slot 1" in result.stdout
    finally:
        proc.kill()


def test_a_lost_reply_is_resent_with_the_same_seq_and_executed_once(tmp_path, images, emulator):
    """The reply to the first DATA is dropped: the host resends the same seq and the device
    answers from its cache; executing DATA twice would break the in-order offsets."""
    proc, link = emulator(tmp_path, "--drop", "3")
    try:
        img = tmp_path / "a.pdwc"
        img.write_bytes(images[0][1])
        result = flash_cli(img, link, "--timeout", "0.3")
        assert result.exit_code == 0, result.output
        assert "verified; active slot 0; 1 resends" in result.stdout
    finally:
        proc.kill()


def test_the_device_refuses_an_unknown_format_major(tmp_path, images):
    image = bytearray(images[0][1])
    image[4] = 2
    struct.pack_into("<H", image, 28, crc16_ccitt_false(bytes(image[:28])))
    struct.pack_into("<I", image, len(image) - 4, crc32(bytes(image[:-4])))
    bench = Bench(tmp_path, Faults(), Flash())
    with pytest.raises(VersionRefusedError):
        bench.host().flash(bytes(image), check=False)
    assert bench.device.active == 0xFF
    img = tmp_path / "v2.pdwc"
    img.write_bytes(bytes(image))
    result = CliRunner().invoke(app, ["flash", str(img), "--port", "loop://"])
    assert result.exit_code == ImageError.exit_code and "format 2" in result.stderr


def test_either_device_refuses_an_unknown_format_major_over_the_line(tmp_path, images, emulator):
    """An image of format major 2 with valid CRCs, sent past the host's own check: the device
    refuses it at COMMIT (VERSION), and keeps running what it ran (nothing)."""
    image = bytearray(images[0][1])
    image[4] = 2
    struct.pack_into("<H", image, 28, crc16_ccitt_false(bytes(image[:28])))
    struct.pack_into("<I", image, len(image) - 4, crc32(bytes(image[:-4])))
    proc, link = emulator(tmp_path)
    try:
        port = open_port(str(link), 115200, 1.0)
        try:
            with pytest.raises(VersionRefusedError):
                Host(port).flash(bytes(image), check=False)
        finally:
            port.close()
        info = hello(link)
        assert info["active"] == 0xFF and info["slots"][0]["committed"] == 0
    finally:
        proc.kill()


def test_a_repeated_seq_is_answered_from_cache_not_executed_again(tmp_path, images):
    dev = Device()
    begin = fr.encode_frame(fr.BEGIN, 7, struct.pack("<II", len(images[0][1]), 0))
    frame = fr.FrameReader().feed(begin)[0]
    first = dev.handle(frame)
    again = dev.handle(frame)
    assert first == again and dev.executed == 1
    # over the line: the reply to DATA is lost, the host resends the same seq, one execution
    bench = Bench(tmp_path, Faults(drop={3}), Flash())
    res = bench.host(timeout=0.3).flash(images[0][1])
    assert res["resends"] == 1 and res["active"] == 0
    n_requests = len(request_stream(images[0][1]))
    assert bench.device.executed == n_requests
    assert decode(bytes(bench.device.flash.mem[0][: res["bytes"]])).generation == 1
    assert HEADER_SIZE == 32


def test_monitor_records_the_q10_policy_walking(tmp_path, walking_policy, emulator):
    """Through the CLI and a pty: deploy a FAL policy, record TELEMETRY with the image the
    device runs, and the stream is the walk of that image's integer policy (to telemetry's
    own Q10 rounding); `plot` draws it beside the float simulation."""
    from pdwctl.config import load_experiment
    from pdwctl.deploy.telemetry import at, parse, payload, walk_samples

    proc, link = emulator(tmp_path, "--speed", "10")
    try:
        assert (
            CliRunner().invoke(app, ["deploy", str(walking_policy), "--port", str(link)]).exit_code
            == 0
        )
        out = tmp_path / "tele.h5"
        # the first TELEMETRY after a deploy simulates the walk before frames flow; the record
        # is measured by the device's clock, so that start costs no recorded time. --wait is a
        # bound on a hang, not a speed: on a loaded machine the C firmware's first frame came
        # after the default 5 s (twice in 2 loaded suites)
        args = ["--duration", "6", "--period", "10", "--wait", "120", "-o", str(out)]
        result = CliRunner().invoke(app, ["monitor", "--port", str(link), *args])
        assert result.exit_code == 0, result.output
        assert "600 telemetry frames, 6 s" in result.stdout
    finally:
        proc.kill()
    import h5py

    with h5py.File(out) as f:
        assert f.attrs["kind"] == "telemetry" and "robot:" in f.attrs["config_yaml"]
        g = f["telemetry"]
        t, phi, phase = g["t"][()], g["phi"][()], g["phase"][()]
        actuators = g["actuators"][()]
        image = bytes(g["image"][()])
    assert decode(image).generation == 1  # the image the device runs, read back
    assert t.size == 600 and t[-1] == pytest.approx(5.99)  # the duration asked for, every frame
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)
    exp = load_experiment(EXPERIMENTS / "paper-flat.yaml")
    sim = walk_samples(exp, image, 12)
    ten = t < sim["heel_strikes"][9]
    assert t[0] == 0.0 and ten.sum() > 400  # 10 steps of a ~0.59 s gait at 10 ms
    ref = at(sim, t[ten])
    np.testing.assert_array_equal(phase[ten], ref["phase"])
    # the joints are read in Q16 and reported in Q10: within half a Q10 step and a Q16 one
    np.testing.assert_allclose(phi[ten], ref["phi"], atol=0.5 / 1024 + 0.5 / 65536 + 1e-12)
    # bit for bit the Python emulator's stream of this image and floor, from either device:
    # from the C firmware, its own policy (pdw_fis) and packing (pdw_telemetry)
    stream = [parse(payload(walk_samples(exp, image), float(x))) for x in t]
    np.testing.assert_array_equal(phase, [r["phase"] for r in stream])
    np.testing.assert_array_equal(phi, np.array([r["phi"] for r in stream]))
    np.testing.assert_array_equal(actuators, np.array([r["actuators"] for r in stream]))
    assert len({tuple(r["actuators"]) for r in stream}) > 6  # the policy acts, event by event
    figs = tmp_path / "figs"
    assert CliRunner().invoke(app, ["plot", str(out), "-o", str(figs)]).exit_code == 0
    assert (figs / "telemetry.png").stat().st_size > 10_000


def test_reading_an_erased_slot_is_an_error_not_a_long_read(tmp_path, images, emulator):
    proc, link = emulator(tmp_path)
    port = open_port(str(link), 115200, 1.0)
    try:
        host = Host(port)
        host.flash(images[0][1])
        assert decode(host.read_slot(0)).generation == 1
        assert host.active_image() == host.read_slot(0)
        with pytest.raises(DeviceRefusedError, match="slot 1 holds no image"):
            host.read_slot(1)  # never written: erased flash, 0xFF
    finally:
        port.close()
        proc.kill()


def test_telemetry_without_an_image_is_drawn_alone(tmp_path):
    from pdwctl import results
    from pdwctl.plots import plot_result

    records = [
        {
            "time_ms": 10 * i,
            "phase": 1 + i // 10 % 3,
            "stance_leg": 0,
            "switches": 1,
            "phi": np.array([0.1, -0.1, -0.2]) * np.sin(i / 10),
            "actuators": np.zeros(6),
        }
        for i in range(60)
    ]
    path = tmp_path / "tele.h5"
    with results.result_file(path, "telemetry", 0, "") as f:
        results.write_telemetry(f, records)
    (png,) = plot_result(path, tmp_path / "figs")
    assert png.name == "telemetry.png" and png.stat().st_size > 5_000


def test_monitor_that_receives_no_frame_fails_and_writes_nothing(tmp_path, images, monkeypatch):
    """A device that acknowledges TELEMETRY but never streams: exit 15, a message, no file."""
    from pdwctl.deploy import emulator as emu
    from pdwctl.deploy import host
    from pdwctl.errors import NoTelemetryError

    monkeypatch.setattr(emu, "_telemetry", lambda *args: None)  # the stream never starts
    monkeypatch.setattr(host, "FIRST_FRAME_WAIT", 0.5)  # not the 30 s a slow start may take
    bench = Bench(tmp_path, Faults(), Flash())
    bench.host().flash(images[0][1])
    out = tmp_path / "tele.h5"
    args = ["monitor", "--port", str(bench.link), "--duration", "1", "--wait", "0.5"]
    result = CliRunner().invoke(app, [*args, "-o", str(out)])
    assert result.exit_code == NoTelemetryError.exit_code == 15, result.output
    assert "sent no frame" in result.stderr and "Traceback" not in result.output
    assert not out.exists()


def test_plot_of_a_record_without_frames_is_an_error(tmp_path):
    from pdwctl import results
    from pdwctl.errors import ResultFileError

    path = tmp_path / "empty.h5"
    with results.result_file(path, "telemetry", 0, "robot: {}\n") as f:
        results.write_telemetry(f, [], None)
    result = CliRunner().invoke(app, ["plot", str(path), "-o", str(tmp_path / "figs")])
    assert result.exit_code == ResultFileError.exit_code, result.output
    assert "no telemetry frames" in result.stderr
    assert not (tmp_path / "figs" / "telemetry.png").exists()


def test_a_killed_emulators_link_gets_a_hint_not_a_doubled_errno(tmp_path, images, emulator):
    import signal as sig

    proc, link = emulator(tmp_path)
    proc.send_signal(sig.SIGKILL)  # no clean-up possible: the link is left dangling
    proc.wait()
    assert link.is_symlink()
    if link.exists():  # its pty number was given to another test's emulator meanwhile
        link.unlink()
        link.symlink_to("/dev/pts/999999")  # the same dangling link, to a number not in use
    assert not link.exists()
    result = flash_cli(tmp_path / "none.pdwc", link)  # any port use; deploy too
    img = tmp_path / "a.pdwc"
    img.write_bytes(images[0][1])
    result = flash_cli(img, link)
    assert result.exit_code == 14, result.output
    message = result.stderr.strip()
    assert len(message.splitlines()) == 1 and "no longer exists" in message
    assert "pdwctl emulate --link" in message and message.count("Errno") == 0


def test_a_terminated_emulator_removes_its_link(tmp_path, emulator):
    proc, link = emulator(tmp_path)
    proc.terminate()
    assert proc.wait(timeout=60) == 0
    assert not link.is_symlink()


def test_a_sigterm_just_after_the_link_is_made_still_removes_it(tmp_path, monkeypatch):
    """The window that failed test_a_terminated_emulator_removes_its_link on a loaded
    machine: the test terminates the emulator as soon as the link exists, and a SIGTERM
    (SystemExit(0) from the emulator's handler) between making the link and serving left
    the link behind. Here the exit is raised exactly there."""
    from pdwctl.deploy import emulator as em

    link = tmp_path / "tty"
    made = Path.symlink_to

    def then_sigterm(self, target, *args):
        made(self, target, *args)
        em._exit_on_sigterm(15, None)

    monkeypatch.setattr(Path, "symlink_to", then_sigterm)
    with pytest.raises(SystemExit), em._pty_at(link):
        pass
    assert not link.is_symlink()


def small_device(bench: Bench, max_payload: int = 64, major: int = 1, hello: bytes | None = None):
    """The emulated device, made to report another HELLO and to refuse payloads above its max."""
    execute = bench.device._execute
    seen: list[int] = []

    def narrower(cmd: int, p: bytes):
        seen.append(len(p))
        if len(p) > max_payload:
            return fr.BAD_LEN, b""
        status, out = execute(cmd, p)
        if cmd == fr.HELLO:
            out = hello if hello is not None else bytes([major, 0, max_payload]) + out[3:]
        return status, out

    bench.device._execute = narrower
    return seen


def test_the_host_heeds_the_devices_max_payload(tmp_path, images):
    bench = Bench(tmp_path, Faults(), Flash())
    seen = small_device(bench, max_payload=64)
    result = bench.host().flash(images[0][1])
    assert result["active"] == 0 and max(seen) <= 64
    assert decode(bench.host().read_slot(0)) == decode(stamp(images[0][1], 1))


def test_a_device_of_another_protocol_major_is_refused_before_any_write(tmp_path, images):
    bench = Bench(tmp_path, Faults(), Flash())
    small_device(bench, major=2)
    with pytest.raises(VersionRefusedError, match=r"protocol 2\.0"):
        bench.host().flash(images[0][1])
    assert bench.device.upload is None and bench.device.active == 0xFF


def test_a_short_hello_is_an_error_not_a_traceback(tmp_path, images):
    bench = Bench(tmp_path, Faults(), Flash())
    small_device(bench, hello=b"\x01")
    img = tmp_path / "a.pdwc"
    img.write_bytes(images[0][1])
    result = flash_cli(img, bench.link)
    assert result.exit_code == 13 and "HELLO reply has 1 bytes" in result.stderr


def test_erased_slots_do_not_count_as_generation_0xffffffff(tmp_path, images):
    """A device that reports an erased slot as it reads, generation 0xFFFFFFFF, uncommitted."""
    bench = Bench(tmp_path, Faults(), Flash())
    erased = struct.pack("<IIB", 0xFFFFFFFF, 0xFFFFFFFF, 0)
    small_device(bench, max_payload=128, hello=bytes([1, 0, 128, 0xFF]) + erased * 2 + b"dev")
    result = bench.host().flash(images[0][1])
    assert result["generation"] == 1 and result["active"] == 0


def test_the_success_line_prints_the_images_own_crc(tmp_path, images):
    bench = Bench(tmp_path, Faults(), Flash())
    img = tmp_path / "a.pdwc"
    img.write_bytes(images[0][1])
    result = flash_cli(img, bench.link)
    assert result.exit_code == 0, result.output
    stamped = stamp(images[0][1], 1)
    assert f"CRC-32 {stamped[-4:][::-1].hex()}" in result.stdout
    assert "2144df1c" not in result.stdout  # the residue over image and trailer


def test_monitor_keeps_what_it_received_when_frames_go_wrong_or_the_device_goes_quiet(
    tmp_path, images, monkeypatch
):
    """A frame of the wrong length is skipped with a warning (it was a traceback, nothing
    written); a stop request that goes unanswered keeps the frames (it was exit 10)."""
    from pdwctl.deploy import telemetry

    real = telemetry.payload

    def sometimes_long(samples, t):
        p = real(samples, t)
        return p + b"\0\0" if round(t * 1000) % 100 == 50 else p

    monkeypatch.setattr(telemetry, "payload", sometimes_long)
    bench = Bench(tmp_path, Faults(), Flash())
    bench.host().flash(images[0][1])
    handle = bench.device.handle

    def quiet_at_the_end(frame):
        if frame.cmd == fr.TELEMETRY and frame.payload == b"\0\0":
            return b""  # the device went quiet: no reply to the stop request
        return handle(frame)

    bench.device.handle = quiet_at_the_end
    out = tmp_path / "t.h5"
    args = ["monitor", "--port", str(bench.link), "--duration", "1", "--retries", "0"]
    result = CliRunner().invoke(app, [*args, "--timeout", "0.3", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "a frame of 27 bytes, not 25, skipped" in result.stderr
    assert "the stop request went unanswered" in result.stderr
    import h5py

    with h5py.File(out) as f:
        assert 80 <= f["telemetry"].attrs["frames"] <= 90  # 100 ticks, every tenth skipped


@pytest.mark.parametrize("firmware", [[], ["--firmware"]])
@pytest.mark.parametrize(
    "how, says",
    [
        ("no folder", "no such folder"),
        ("a folder", "is a folder"),
        ("an image", "not an emulator's flash"),
    ],
)
def test_a_flash_file_that_cannot_be_the_flash_is_refused_before_the_link(
    tmp_path, images, firmware, how, says
):
    """Before: the Python emulator started, and died with an internal error at an upload's
    first erase (a folder that does not exist), or took a controller image of the wrong size
    for its two sectors."""
    flash = {
        "no folder": tmp_path / "missing" / "flash.bin",
        "a folder": tmp_path,
        "an image": tmp_path / "a.pdwc",
    }[how]
    (tmp_path / "a.pdwc").write_bytes(images[0][1])
    link = tmp_path / "tty"
    result = CliRunner().invoke(
        app, ["emulate", "--link", str(link), "--flash", str(flash), "--duration", "2", *firmware]
    )  # --duration: without the check, an emulator that started ends by itself
    assert result.exit_code == 1, result.output
    assert f"--flash {flash}: " in result.stderr and says in result.stderr
    assert "Traceback" not in result.output
    assert not link.exists()


@pytest.mark.parametrize(
    "option",
    [
        ["--delay", "-1"],
        ["--delay", "nan"],
        ["--delay", "inf"],
        ["--cut-after", "-5"],
        ["--duration", "-3"],
        ["--duration", "nan"],
        ["--drop", "0"],
        ["--corrupt", "-1"],
    ],
)
def test_a_fault_option_out_of_range_is_a_usage_error_before_the_link(tmp_path, option):
    """Before: a negative or NaN delay started an emulator whose first reply raised
    (time.sleep refuses it); a negative duration or cut, or request 0, started one that did
    nothing the option said."""
    link = tmp_path / "tty"
    result = CliRunner().invoke(app, ["emulate", "--link", str(link), *option])
    assert result.exit_code == 2 and f"Invalid value for '{option[0]}'" in result.output
    assert not link.exists()


def test_sigterm_ends_monitor_keeping_the_frames_received(tmp_path, walking_policy, emulator):
    """SIGTERM keeps what Ctrl-C keeps: the record so far is written, and monitor exits 143
    (not 0: the record is shorter than asked for)."""
    import signal

    import h5py
    from signals import signal_when

    proc, link = emulator(tmp_path, "--speed", "10")
    try:
        deployed = CliRunner().invoke(app, ["deploy", str(walking_policy), "--port", str(link)])
        assert deployed.exit_code == 0, deployed.output
        out = tmp_path / "tele.h5"
        args = ["--duration", "600", "--period", "10", "--wait", "120", "-o", str(out)]
        code, stdout, err = signal_when(
            ["monitor", "--port", str(link), *args], b"recording (1", [signal.SIGTERM]
        )
    finally:
        proc.kill()
    assert code == 143, err
    assert "Traceback" not in err and "telemetry frames" in stdout
    with h5py.File(out) as f:
        assert 1 <= f["telemetry/t"].shape[0] < 60000


class ShortReplies:
    """An in-process port to a Python Device whose replies to one command lose their last
    payload byte (CRC restamped): a device answering outside docs/protocol.md."""

    def __init__(self, cmd: int, keep: int | None = None) -> None:
        from pdwctl.deploy import frames as fr

        self.fr, self.cmd, self.keep = fr, cmd, keep
        self.device, self.reader, self.out = Device(Flash()), fr.FrameReader(), b""
        self.in_waiting = 0

    def write(self, data: bytes) -> None:
        fr = self.fr
        for frame in self.reader.feed(data):
            reply = self.device.handle(frame)
            if frame.cmd == self.cmd:
                got = fr.FrameReader().feed(reply)[0]
                cut = len(got.payload) - 1 if self.keep is None else self.keep
                reply = fr.encode_frame(got.cmd, got.seq, got.payload[:cut])
            self.out += reply
        self.in_waiting = len(self.out)

    def read(self, n: int) -> bytes:
        data, self.out = self.out[:n], self.out[n:]
        self.in_waiting = len(self.out)
        return data

    def reset_input_buffer(self) -> None:
        self.out, self.in_waiting = b"", 0


@pytest.mark.parametrize("command", ["BEGIN", "END", "READ", "COMMIT"])
def test_a_short_reply_is_a_protocol_error_not_an_internal_one(images, command):
    """Short BEGIN, END, COMMIT or READ replies were exit 70 (an IndexError or struct.error);
    for COMMIT, after the image was already committed, which the message now says."""
    from pdwctl.deploy import frames as fr
    from pdwctl.errors import ProtocolError

    port = ShortReplies(getattr(fr, command))
    with pytest.raises(ProtocolError, match=f"{command} reply has") as exc:
        Host(port, timeout=0.2, retries=0).flash(images[0][1])
    assert exc.value.exit_code == 17
    if command == "COMMIT":
        assert "may be committed" in str(exc.value)


def test_a_partial_frame_left_on_the_line_costs_the_next_flash_nothing(tmp_path, images, emulator):
    """A host that went away mid-frame left a partial DATA frame (of 128 bytes' length) in
    the device's parser: it swallowed the next host's first requests, and two flashes failed
    with "is the robot powered?". Each device now drops it after the inter-byte gap."""
    proc, link = emulator(tmp_path)
    try:
        port = open_port(str(link), 115200, 1.0)
        port.write(fr.encode_frame(fr.DATA, 9, bytes(128))[:40])
        while port.out_waiting:  # until the device side has taken the partial frame
            time.sleep(0.01)
        port.close()
        # then a pause well past the gap: ten times it, so a loaded machine that is slow to
        # hand the bytes on (the C firmware sits behind a proxy) still sees the pause
        time.sleep(10 * fr.GAP_MS / 1000)
        port = open_port(str(link), 115200, 1.0)
        try:
            host = Host(port, retries=0)  # no retry to hide a swallowed request
            assert host.flash(images[0][1])["active"] == 0
            assert host.resends == 0
        finally:
            port.close()
    finally:
        proc.terminate()
        proc.wait(timeout=60)


def test_a_live_link_is_never_taken_over(tmp_path, emulator):
    """A second emulator on a running one's --link replaced the link without a word, and the
    first one's host lost its device. It is refused now (exit 1, naming the link); the
    first keeps answering."""
    proc, link = emulator(tmp_path)
    try:
        target = link.resolve()
        second = CliRunner().invoke(app, ["emulate", "--link", str(link), "--duration", "1"])
        assert second.exit_code == 1, second.output
        message = second.stderr.strip()
        assert len(message.splitlines()) == 1 and "a running emulator serves it" in message
        assert str(link) in message and link.resolve() == target
        assert hello(link)["proto"] == (1, 0)
    finally:
        proc.terminate()
        proc.wait(timeout=60)
    assert not link.is_symlink()
    # once it has stopped (or was killed: its link dangles) the path is free again
    link.symlink_to("/dev/pts/999999")
    again = CliRunner().invoke(app, ["emulate", "--link", str(link), "--duration", "0.2"])
    assert again.exit_code == 0, again.output


@pytest.mark.skipif(CC is None, reason="no C compiler: no host port to run")
def test_the_host_port_does_not_take_over_a_live_link(tmp_path, emulator):
    from pdwctl.deploy.native import host_firmware

    proc, link = emulator(tmp_path)
    try:
        run = subprocess.run(
            [str(host_firmware()), "--flash", str(tmp_path / "f2.bin"), "--pty", str(link)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert run.returncode == 1 and "a running emulator serves it" in run.stderr
        assert hello(link)["proto"] == (1, 0)
    finally:
        proc.terminate()
        proc.wait(timeout=60)


def test_a_link_in_a_folder_that_cannot_be_written_is_refused_before_it_appears(
    tmp_path, monkeypatch
):
    """emulate --link in a read-only folder was exit 70 (PermissionError at the symlink).
    Refused before the link (mode 555, for a user it binds) or when it is made (what root
    meets on a read-only mount, here a symlink call that fails so)."""
    import os

    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        if os.access(folder, os.W_OK):  # root: the folder's mode does not stop it

            def read_only(self, target):
                raise PermissionError(30, "Read-only file system")

            monkeypatch.setattr(Path, "symlink_to", read_only)
        result = CliRunner().invoke(app, ["emulate", "--link", str(folder / "tty")])
        assert result.exit_code == 1, result.output
        message = result.stderr.strip().splitlines()[-1]  # after the banner, when root
        assert "Traceback" not in result.output and "Errno" not in message
        assert "read-only" in message.lower() and str(folder / "tty") in message
    finally:
        folder.chmod(0o755)


def test_monitor_on_a_device_whose_read_returns_no_bytes_ends_with_a_protocol_error(images):
    """monitor reads the active image back first: a READ answered OK with no bytes once
    looped for ever (the offset never moved). Now the reply's length is checked: exit 17."""
    from pdwctl.deploy import frames as fr
    from pdwctl.errors import ProtocolError

    good = ShortReplies(0x7F)  # no command is spoilt: an image goes on first
    Host(good, timeout=0.2, retries=0).flash(images[0][1])
    port = ShortReplies(fr.READ, keep=1)  # the status byte alone
    port.device = good.device
    with pytest.raises(ProtocolError, match="READ reply has 0 bytes") as exc:
        Host(port, timeout=0.2, retries=0).active_image()
    assert exc.value.exit_code == 17


def test_a_trace_whose_reader_goes_away_still_flashes_the_whole_image(tmp_path, images, emulator):
    """`flash --trace 2>&1 | head` aborted the upload half way (issue 33): the trace ends
    with its reader, the upload goes on, and the device holds the whole image."""
    proc, link = emulator(tmp_path)
    image = tmp_path / "a.pdwc"
    image.write_bytes(images[0][1])
    try:
        shell = (
            f"set -o pipefail; {shlex.quote(sys.executable)} -m pdwctl flash {image} "
            f"--port {link} --trace 2>&1 | head -n 2"
        )
        piped = subprocess.run(["bash", "-c", shell], capture_output=True, text=True, cwd=ROOT)
        assert len(piped.stdout.splitlines()) == 2  # head read its two lines, then left
        assert "Traceback" not in piped.stdout + piped.stderr
        port = open_port(str(link), 115200, 1.0)
        try:
            active = Host(port).active_image()
        finally:
            port.close()
    finally:
        proc.kill()
    assert active == stamp(images[0][1], 1)  # committed, every byte

"""The controller image of docs/protocol.md: CRCs, Q10, records, round trips."""

from __future__ import annotations

import shutil
import struct
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.deploy.image import (
    HEADER_SIZE,
    Controller,
    ImageError,
    Joint,
    c_header,
    controller_of,
    crc16_ccitt_false,
    crc32,
    decode,
    encode,
    q10,
    stamp,
)


def test_crc_check_values():
    assert crc16_ccitt_false(b"123456789") == 0x29B1
    assert crc32(b"123456789") == 0xCBF43926


def test_q10_rounds_to_nearest_and_refuses_to_clamp():
    assert q10(1.0, "x") == 1024
    assert q10(0.5 / 1024, "x") == 1  # halves away from zero
    assert q10(-0.5 / 1024, "x") == -1
    assert q10(-32.0, "x") == -32768
    with pytest.raises(ImageError, match="gait phase 1 k1 = 32"):
        q10(32.0, "gait phase 1 k1")


q10_values = st.integers(-32768, 32767).map(lambda r: r / 1024)


def controllers():
    arr = lambda n: st.lists(q10_values, min_size=n, max_size=n).map(np.array)  # noqa: E731
    joint = st.builds(
        Joint,
        *[st.integers(0, 65535)] * 4,
        *[st.integers(-32768, 32767)] * 4,
        st.integers(0, 65535),
        st.integers(0, 65535),
    )
    return st.builds(
        lambda g, a, c, p, k, n, r, j: Controller(
            g.reshape(3, 4),
            a.reshape(3, 6),
            c.reshape(4, 3),
            p,
            k,
            n,
            np.array(r).reshape(81, 3) % np.array([7, 7, 3]),
            tuple(j),
        ),
        arr(12),
        arr(18),
        st.lists(
            st.lists(st.integers(-32768, 32767), min_size=3, max_size=3, unique=True).map(sorted),
            min_size=4,
            max_size=4,
        ).map(lambda c: np.array(c, dtype=float) / 1024),  # strong partitions: centres increase
        arr(7),
        arr(7),
        arr(3),
        st.lists(st.integers(0, 20), min_size=243, max_size=243),
        st.lists(joint, min_size=4, max_size=4),
    )


@settings(max_examples=60, deadline=None)
@given(controllers(), st.integers(0, 2**32 - 1))
def test_encode_decode_round_trip(ctrl, created):
    image = encode(ctrl, created)
    d = decode(image)
    assert (d.major, d.minor, d.generation, d.created) == (1, 0, 0, created)
    assert d.size == len(image) and len(image) % 2 == 0
    back = controller_of(d)
    for name in ("gait_state", "gait_actions", "centres", "phi_hip", "k_hip", "phi_knee", "rules"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ctrl, name))
    assert back.joints == ctrl.joints
    assert encode(back, created) == image  # and back again, byte for byte


def sample() -> Controller:
    return Controller(
        np.full((3, 4), 0.3),
        np.full((3, 6), 1.5),
        np.tile([-0.08, 0, 0.08], (4, 1)),
        np.linspace(-1.2, 1.2, 7),
        np.linspace(-0.8, 0.8, 7),
        np.array([-0.4, 0, 0.4]),
        np.zeros((81, 3), dtype=int),
    )


def test_same_inputs_same_bytes_apart_from_created():
    a, b = encode(sample(), 100), encode(sample(), 200)
    diff = [i for i in range(len(a)) if a[i] != b[i]]
    created = set(range(16, 20)) | {28, 29} | set(range(len(a) - 4, len(a)))  # and its CRCs
    assert set(diff) <= created and set(diff) & set(range(16, 20))
    assert encode(sample(), 100) == a


def test_header_layout():
    image = encode(sample(), 1_700_000_000)
    assert image[:4] == b"PDWC" and image[4:6] == b"\x01\x00"
    assert struct.unpack_from("<HI", image, 6) == (32, len(image))
    assert tuple(image[20:28]) == (3, 4, 3, 81, 7, 7, 3, 0)
    assert struct.unpack_from("<I", image, len(image) - 4)[0] == crc32(image[:-4])


def test_decode_refuses_a_foreign_major_and_corruption():
    image = bytearray(encode(sample(), 1))
    image[4] = 2
    with pytest.raises(ImageError, match="format 2"):
        decode(bytes(image))
    good = bytearray(encode(sample(), 1))
    good[40] ^= 1
    with pytest.raises(ImageError, match="CRC-32"):
        decode(bytes(good))


def test_stamp_sets_the_generation_and_renews_both_crcs():
    image = stamp(encode(sample(), 1), 7)
    assert decode(image).generation == 7


def test_out_of_range_value_is_an_error_naming_it():
    bad = sample()
    bad.gait_actions[1, 0] = 40.0
    with pytest.raises(ImageError, match="gait phase 2 k1 = 40"):
        encode(bad, 0)


@pytest.fixture(scope="module")
def gait_file(tmp_path_factory):
    from conftest import EXPERIMENTS

    out = tmp_path_factory.mktemp("g") / "gait.h5"
    assert (
        CliRunner()
        .invoke(app, ["find-gait", str(EXPERIMENTS / "paper-flat.yaml"), "-o", str(out)])
        .exit_code
        == 0
    )
    return out


def test_a_gait_alone_exports_with_zero_offsets_everywhere(tmp_path, gait_file):
    out = tmp_path / "c.pdwc"
    result = CliRunner().invoke(app, ["export", str(gait_file), "-o", str(out)])
    assert result.exit_code == 0, result.output
    ctrl = controller_of(decode(out.read_bytes()))
    np.testing.assert_array_equal(ctrl.phi_hip[ctrl.rules[:, 0]], 0.0)
    np.testing.assert_array_equal(ctrl.k_hip[ctrl.rules[:, 1]], 0.0)
    np.testing.assert_array_equal(ctrl.phi_knee[ctrl.rules[:, 2]], 0.0)
    np.testing.assert_allclose(ctrl.gait_actions[0, 0], 7.7, atol=1 / 1024)
    assert len(ctrl.joints) == 4


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_c_header_compiles_and_holds_the_tables(tmp_path):
    (tmp_path / "c.h").write_text(c_header(sample()))
    (tmp_path / "m.c").write_text(
        '#include <stdio.h>\n#include "c.h"\nint main(void){printf("%d %d %d\\n",'
        " pdwc_gait[0][4], pdwc_phi_hip[6], pdwc_rules[80][2]); return 0;}\n"
    )
    subprocess.run(
        ["cc", "-std=c99", "-Wall", "-Werror", "-o", str(tmp_path / "m"), str(tmp_path / "m.c")],
        check=True,
        cwd=tmp_path,
    )
    out = subprocess.run([str(tmp_path / "m")], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1536", "1229", "0"]


def broken_images(good: bytes) -> dict[str, bytes]:
    """Images with valid CRCs but broken structure (issue 13's four, and more)."""
    d = decode(good)
    head = bytearray(good[:HEADER_SIZE])

    def build(body: bytes, dims: bytes | None = None) -> bytes:
        h = bytearray(head)
        if dims is not None:
            h[20:28] = dims
        struct.pack_into("<I", h, 8, HEADER_SIZE + len(body) + 4)
        struct.pack_into("<H", h, 28, crc16_ccitt_false(bytes(h[:28])))
        image = bytes(h) + body
        return image + struct.pack("<I", crc32(image))

    body = good[HEADER_SIZE:-4]
    rec = lambda kind, payload: struct.pack("<BBH", kind, 0, len(payload)) + payload  # noqa: E731
    gait = rec(1, d.records[1])
    rest = body[len(gait) :]
    return {
        "no records": build(b""),
        "n_phases 9": build(body, bytes([9, 4, 3, 81, 7, 7, 3, 0])),
        "a length past the end": build(body[:-2] + b"\0\0"[:0] + struct.pack("<BBH", 9, 0, 400)),
        "records cut off": build(body[: len(body) // 2]),
        "no GAIT record": build(rest),
        "GAIT twice": build(gait + body),
        "a short RULES record": build(
            body.replace(rec(4, d.records[4]), rec(4, d.records[4][:-4]))
        ),
        "a rule beyond its action set": build(
            body.replace(rec(4, d.records[4]), rec(4, bytes([200]) + d.records[4][1:]))
        ),
    }


def sample_controller() -> Controller:
    """Table II's partition and Table III's action sets around an all-zero gait."""
    zero = Joint(20000, 60000, 1000, 10000, 1500, 300, 1500, 20, 900, 2100)
    return Controller(
        np.zeros((3, 4)),
        np.zeros((3, 6)),
        np.array([[-0.08, 0, 0.08], [-0.08, 0, 0.08], [-0.24, 0, 0.24], [-0.24, 0, 0.24]]),
        np.array([-1.2, -0.6, -0.2, 0.0, 0.2, 0.6, 1.2]),
        np.array([-0.8, -0.4, -0.2, 0.0, 0.2, 0.4, 0.8]),
        np.array([-0.4, 0.0, 0.4]),
        np.zeros((81, 3), dtype=int),
        (zero,) * 4,
    )


def test_an_image_with_valid_crcs_but_broken_records_is_refused_on_both_sides(tmp_path):
    """Refused by the local check, never committed by the device (BAD_IMAGE at COMMIT, after
    a clean upload and read-back), and the previous image stays active, after a reset too."""
    from bench import Bench

    from pdwctl.deploy.device import Faults, Flash
    from pdwctl.deploy.host import DeviceRefusedError

    good = encode(sample_controller(), 0)
    assert decode(good).dimensions == (3, 4, 3, 81, 7, 7, 3, 0)
    for name, bad in broken_images(good).items():
        with pytest.raises(ImageError):
            decode(bad)
        bench = Bench(tmp_path, Faults(), Flash())
        host = bench.host()
        host.flash(good)
        with pytest.raises(DeviceRefusedError, match="BAD_IMAGE"):
            host.flash(bad, check=False)
        assert bench.device.active == 0, name
        bench.device.boot()
        assert bench.device.active == 0, name
        assert decode(bench.device.active_image()).generation == 1, name


def test_action_sets_of_other_sizes_read_back_as_they_were():
    ctrl = sample_controller()
    small = Controller(
        ctrl.gait_state,
        ctrl.gait_actions,
        ctrl.centres,
        np.array([-0.6, 0.0, 0.6]),
        np.array([-0.4, 0.0, 0.4]),
        np.array([0.0]),
        np.zeros((81, 3), dtype=int),
        ctrl.joints,
    )
    d = decode(encode(small, 0))
    assert d.dimensions[4:7] == (3, 3, 1)
    back = controller_of(d)
    for name in ("phi_hip", "k_hip", "phi_knee"):  # to Q10's resolution
        np.testing.assert_allclose(getattr(back, name), getattr(small, name), atol=0.5 / 1024)


def _direct_upload(device, image: bytes) -> int:
    """BEGIN, DATA…, END and COMMIT straight into the emulated device; COMMIT's status."""
    from pdwctl.deploy import frames as fr

    ex = device._execute
    ex(fr.BEGIN, struct.pack("<II", len(image), struct.unpack_from("<I", image, len(image) - 4)[0]))
    for off in range(0, len(image), 124):
        ex(fr.DATA, struct.pack("<I", off) + image[off : off + 124])
    ex(fr.END, b"")
    slot = 1 if device.active == 0 else 0
    status, _ = ex(fr.COMMIT, struct.pack("<BI", slot, decode_generation(image)))
    return status


def decode_generation(image: bytes) -> int:
    return struct.unpack_from("<I", image, 12)[0]


def recrc(image: bytearray) -> bytes:
    """Restamp both CRCs, as a crafted image would carry them."""
    struct.pack_into("<H", image, 28, crc16_ccitt_false(bytes(image[:28])))
    body = bytes(image[:-4])
    return body + struct.pack("<I", crc32(body))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), min_size=1, max_size=6))
def test_mutated_images_with_valid_crcs_are_active_only_if_they_can_run(mutations):
    """Random byte mutations anywhere but the CRCs, both CRCs then made valid: the device
    commits the image exactly when decode accepts it, and an accepted image runs."""
    from pdwctl.deploy.device import Device, Flash
    from pdwctl.deploy.fixed import FixedPointController
    from pdwctl.deploy.frames import OK

    good = stamp(encode(sample_controller(), 0), 1)
    image = bytearray(good)
    for at, value in mutations:
        at %= len(image) - 4
        if at not in (28, 29):
            image[at] = value
    image = recrc(image)
    try:
        d = decode(image)
    except ImageError:
        d = None
    device = Device(Flash())
    status = _direct_upload(device, image)
    assert (status == OK) == (d is not None)
    if status == OK:
        assert device.active is not None and device.active != 0xFF
        fx = FixedPointController(controller_of(decode(device.active_image())))
        fx.offsets(1, np.zeros(4))
    else:
        assert device.active == 0xFF


def test_a_calibration_file_sets_the_joints_and_a_bad_one_is_one_line(tmp_path, gait_file):
    """--calibration: a deploy section alone (or a whole experiment's) changes the image; an
    unknown field or a NaN is one line naming the file and the field, exit 1."""
    base = tmp_path / "base.pdwc"
    assert CliRunner().invoke(app, ["export", str(gait_file), "-o", str(base)]).exit_code == 0
    cal = tmp_path / "cal.yaml"
    cal.write_text("hip0: {pulse_min: 950}\n")
    tuned = tmp_path / "tuned.pdwc"
    ok = CliRunner().invoke(
        app, ["export", str(gait_file), "-o", str(tuned), "--calibration", str(cal)]
    )
    assert ok.exit_code == 0, ok.output
    assert tuned.read_bytes()[40:-4] != base.read_bytes()[40:-4]  # the records, not the stamp
    for bad, field in (
        ("hip0: {colour: red}\n", "hip0.colour"),
        ("deploy:\n  hip0: {pulse_min: .nan}\n", "hip0.pulse_min"),
    ):
        cal.write_text(bad)
        res = CliRunner().invoke(
            app,
            ["export", str(gait_file), "-o", str(tmp_path / "x.pdwc"), "--calibration", str(cal)],
        )
        assert res.exit_code == 1
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"{cal}:") and field in lines[0], lines

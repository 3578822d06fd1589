"""The device side in C: the two-slot image store (pdw_store) under power cuts.

The store and a host harness (tests/deploy/firmware/store_harness.c, a simulated NOR flash
whose power can go after any byte it programs) are built with the system C compiler, with
warnings as errors and the address and undefined-behaviour sanitizers. Without a compiler the
tests skip, saying so.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT
from typer.testing import CliRunner

from pdwctl.cli import app

FIRMWARE = ROOT / "pdwctl" / "deploy" / "firmware"
HARNESS = ROOT / "tests" / "deploy" / "firmware" / "store_harness.c"
CC = shutil.which("cc") or shutil.which("gcc")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")


@pytest.fixture(scope="module")
def harness(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fw") / "store_harness"
    subprocess.run(
        [
            CC,
            *STRICT,
            "-O1",
            "-g",
            "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all",
            f"-I{FIRMWARE}",
            str(FIRMWARE / "pdw_store.c"),
            str(HARNESS),
            "-o",
            str(out),
        ],
        check=True,
    )
    return out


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


def test_the_store_compiles_clean_as_c99_on_its_own(tmp_path):
    for source in ("pdw_store.c", "pdw_fis.c"):
        subprocess.run(
            [CC, *STRICT, "-Os", "-c", str(FIRMWARE / source), "-o", str(tmp_path / "x.o")],
            check=True,
        )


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

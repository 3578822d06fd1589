"""`pdwctl reproduce --quick`: the pipeline through the sweep runner, REPORT.md filled."""

from __future__ import annotations

from typer.testing import CliRunner

from pdwctl.cli import app
from pdwctl.reproduce import report_is_filled


def test_quick_reproduction_fills_every_row(tmp_path):
    out = tmp_path / "repro"
    result = CliRunner().invoke(app, ["reproduce", "--quick", "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = (out / "REPORT.md").read_text()
    assert report_is_filled(text)
    for claim in (
        "Q(λ) finds a stable gait",
        "FAL learns to walk",
        "−4/+2 cm floor",
        "FAL where it can",
    ):
        assert claim in text
    for line in text.splitlines():
        if line.startswith("!["):
            target = line[line.index("(") + 1 : line.index(")")]
            assert (out / target).exists(), target
    assert "nan" not in text.split("## Figures")[0]
    # it is not silent while it works: each stage says it starts and counts its runs
    for stage in ("learn-gait: ", "train-fal: ", "evaluate: ", "search bounds: "):
        assert stage in result.stderr, stage
    assert "learn-gait: 3/3 runs" in result.stderr  # QUICK: three learn-gait seeds


def test_report_check_spots_an_empty_row():
    text = "| claim | the paper | pdwctl |\n| --- | --- | --- |\n" + "| a | b | c |\n" * 3
    assert not report_is_filled(text + "| d | e |  |\n")
    assert report_is_filled(text + "| d | e | f |\n")

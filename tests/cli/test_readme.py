"""The README's console blocks, run as written, print what the README says they print.

Each ```console block is a sequence of ``$ command`` lines, each followed by the output the
README shows. Every shown line must appear, in order, in what the command prints to stdout;
``...`` stands for lines left out. Two things are not as written, on purpose: a fixed path
under /tmp becomes one under the test's own folder (two runs at once must not share a
pseudo-terminal), and a CRC-32 that the README says changes with the image's creation time is
compared as eight hex digits. The fast blocks run in every test run; the slow ones (minutes
of learning and evaluation) run with ``PDWCTL_README_ALL=1``, and are skipped, with that said,
otherwise.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT

README = ROOT / "README.md"
# minutes: learn-gait over 10 seeds, the blocks that train and evaluate on its result, and
# analyze (a minute on 2 cores; tests/learning/test_robustness.py runs it small)
SLOW = ("--seeds 10", "--seeds 5", "fal-moderate", "pdwctl analyze")
VARIABLE = re.compile(r"CRC-32 [0-9a-f]{8}")


def console_blocks() -> list[list[tuple[str, list[str]]]]:
    """Every ```console block as (command, the lines shown after it)."""
    blocks, current, inside = [], [], False
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith("```console"):
            inside, current = True, []
        elif inside and line.startswith("```"):
            inside = False
            blocks.append(current)
        elif inside and line.startswith("$ "):
            current.append((line[2:], []))
        elif inside and current:
            current[-1][1].append(line)
    return blocks


BLOCKS = console_blocks()


def _slow(block: list[tuple[str, list[str]]]) -> bool:
    return any(s in cmd for cmd, _ in block for s in SLOW)


def _shown_in(shown: list[str], printed: list[str]) -> str | None:
    """None if every shown line (but ``...``) stands in ``printed`` in order, else the first
    that does not."""
    at = 0
    for want in shown:
        if want.strip() == "...":
            continue
        pattern = VARIABLE.sub("CRC-32 ########", want)
        while at < len(printed) and VARIABLE.sub("CRC-32 ########", printed[at]) != pattern:
            at += 1
        if at == len(printed):
            return want
        at += 1
    return None


def test_the_readme_has_console_blocks_and_says_what_they_print():
    assert len(BLOCKS) >= 4 and all(BLOCKS)
    assert sum(len(out) for block in BLOCKS for _, out in block) >= 10


def _run_blocks(blocks: list[list[tuple[str, list[str]]]], where: Path) -> None:
    """The blocks' commands in order, in one folder (a later block reads what an earlier one
    wrote, as a reader following the README would)."""
    for folder in ("experiments", "examples"):  # as a reader in a checkout has them
        (where / folder).symlink_to(ROOT / folder)
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}
    background: list[subprocess.Popen] = []
    try:
        for command, shown in (step for block in blocks for step in block):
            command = command.replace("/tmp/", f"{where}/")
            if command.endswith(" &"):
                args = shlex.split(command[:-2])
                background.append(subprocess.Popen(args, cwd=where, env=env))
                link = Path(args[args.index("--link") + 1])
                deadline = time.monotonic() + 120  # a bound on a hang, not a speed
                while not link.exists() and time.monotonic() < deadline:
                    time.sleep(0.05)
                continue
            run = subprocess.run(
                shlex.split(command), cwd=where, env=env, capture_output=True, text=True
            )
            assert run.returncode == 0, f"$ {command}\n{run.stderr}"
            missing = _shown_in(shown, run.stdout.splitlines())
            assert missing is None, f"$ {command}\nREADME shows: {missing}\nprinted:\n{run.stdout}"
    finally:
        for proc in background:
            proc.kill()
            proc.wait()


def test_the_fast_console_blocks_run_as_written(tmp_path):
    """Every block but the minutes-long learning ones (and those that read their results)."""
    _run_blocks([b for b in BLOCKS if not _slow(b)], tmp_path)


@pytest.mark.skipif(
    not os.environ.get("PDWCTL_README_ALL"), reason="minutes of learning: PDWCTL_README_ALL=1"
)
def test_every_console_block_runs_as_written_in_order(tmp_path):
    _run_blocks(BLOCKS, tmp_path)


def test_no_link_in_the_docs_leaves_the_repository():
    """Every Markdown link of README, ARCHITECTURE, CHANGELOG and docs/ points at a file in
    the repository (a clone has nothing else)."""
    pages = [ROOT / "README.md", ROOT / "ARCHITECTURE.md", ROOT / "CHANGELOG.md"]
    pages += sorted((ROOT / "docs").glob("*.md"))
    for page in pages:
        text = page.read_text(encoding="utf-8")
        assert "../shared" not in text, page
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            assert not re.match(r"[a-z]+://", target), f"{page.name}: {target} leaves the repo"
            path = (page.parent / target.split("#", 1)[0]).resolve()
            assert path.exists(), f"{page.name}: {target} does not exist"


def _command_table() -> dict[str, set[str]]:
    """The README's command table: each command it lists and the options its rows name."""
    rows: dict[str, set[str]] = {}
    for line in README.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\| `pdwctl ([a-z-]+)([^`]*)` \|", line)
        if m:
            rows.setdefault(m.group(1), set()).update(
                re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", m.group(2))
            )
    return rows


def test_the_readme_command_table_is_the_cli():
    """Every command has a row, every option a row names exists, and every option the
    command takes is named in its rows (`-o` for `--output`/`--outdir`): the table is
    checked against the CLI itself, so it cannot drift from the tool."""
    from typer.main import get_command

    from pdwctl.cli import app

    table = _command_table()
    commands = get_command(app).commands  # type: ignore[attr-defined]
    problems = [
        f"{name}: no row in the README's command table" for name in commands if name not in table
    ]
    for name, named in sorted(table.items()):
        if name not in commands:
            problems.append(f"{name}: in the table, not a command")
            continue
        params = [p for p in commands[name].params if p.param_type_name == "option"]
        known = {o for p in params for o in (*p.opts, *p.secondary_opts)}
        problems += [
            f"{name}: the table names {o}, which it does not take" for o in sorted(named - known)
        ]
        for p in params:
            if "--help" in p.opts:
                continue
            if not set(p.opts) & named:
                problems.append(f"{name}: takes {'/'.join(p.opts)}, which its row does not name")
    assert problems == []


DURATION = re.compile(
    r"\b(?:ran|runs|took|takes|in about|in|about)\s+(?:about\s+)?\d[\d.,–]*\s*(?:s|min|minutes)\b"
)
DATED = re.compile(r"20\d\d-\d\d-\d\d")


def _paragraphs() -> list[str]:
    """The README's prose, a paragraph (or list item, or table row) a string; code blocks
    left out (the console blocks run in the suite)."""
    out, current, fenced = [], [], False
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        if not line.strip() or line.startswith(("- ", "| ", "#")):
            if current:
                out.append(" ".join(current))
            current = [line] if line.strip() else []
        else:
            current.append(line)
    return [*out, " ".join(current)] if current else out


def test_every_timing_in_the_readme_is_dated():
    """A wall time in prose goes stale as the code and the machine change: each says when it
    was measured (the console blocks, which the suite runs, need not)."""
    undated = [p[:100] for p in _paragraphs() if DURATION.search(p) and not DATED.search(p)]
    assert undated == []

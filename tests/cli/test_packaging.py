"""A regular install: the wheel carries the bundled experiments and the schema, and start-up
loads only what a command needs. The run from an installed wheel, outside the source tree (no
editable install, no checkout to lean on), is tests/results/test_reproduce.py's: it runs the
quick reproduction from one."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import ROOT


def test_the_wheels_package_list_is_the_tree():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(project["tool"]["setuptools"]["packages"])
    tree = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "pdwctl").rglob("__init__.py")
    }
    assert tree == {p for p in listed if not p.startswith("pdwctl._bundled")}
    mapped = project["tool"]["setuptools"]["package-dir"]
    for package, folder in mapped.items():
        assert package in listed and (ROOT / folder).is_dir()


def test_bundled_experiments_are_found_by_name(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from pdwctl.cli import app

    monkeypatch.chdir(tmp_path)  # nowhere near the tree
    result = CliRunner().invoke(app, ["validate", "compass-gait"])
    assert result.exit_code == 0 and result.stdout.startswith("name: compass-gait")
    result = CliRunner().invoke(app, ["validate", "no-such-experiment"])
    assert result.exit_code == 1 and "bundled: compass-gait" in result.stderr
    assert CliRunner().invoke(app, ["schema"]).exit_code == 0
    assert (tmp_path / "schemas" / "experiment.schema.json").is_file()  # not inside the package


def test_the_bundled_sweep_is_found_by_name(tmp_path, monkeypatch):
    """`pdwctl sweep learn-gait-seeds` named no file (issue 33); the bundled sweep is found
    as bundled experiments are. The run is refused at its -o (a file, not a folder), which
    is checked only once the sweep has been read and validated."""
    from typer.testing import CliRunner

    from pdwctl.bundled import sweep_file, sweep_names
    from pdwctl.cli import app

    monkeypatch.chdir(tmp_path)  # nowhere near the tree
    assert "learn-gait-seeds" in sweep_names()
    assert sweep_file(Path("learn-gait-seeds")).is_file()
    (tmp_path / "taken").write_text("a file")
    result = CliRunner().invoke(app, ["sweep", "learn-gait-seeds", "-o", "taken"])
    assert result.exit_code == 1 and "taken" in result.stderr, result.output
    assert "cannot read the sweep" not in result.stderr
    result = CliRunner().invoke(app, ["sweep", "no-such-sweep", "-o", "x"])
    assert result.exit_code == 1 and "no-such-sweep: cannot read the sweep" in result.stderr


def test_help_validate_and_schema_load_neither_numba_nor_scipy():
    """Start-up: `pdwctl --help`, `validate` and `schema` never import the physics' heavy
    dependencies (they cost most of a second before anything printed)."""
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from pdwctl.cli import app\n"
        "for args in (['--help'], ['validate', 'paper-flat'], ['schema', '-o', sys.argv[1]]):\n"
        "    assert CliRunner().invoke(app, args).exit_code == 0, args\n"
        "heavy = sorted(m for m in ('numba', 'scipy', 'h5py', 'matplotlib') if m in sys.modules)\n"
        "print(','.join(heavy))\n"
    )
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [sys.executable, "-c", code, f"{tmp}/s.json"], capture_output=True, text=True
        )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"loaded at start-up: {out.stdout.strip()}"


def test_help_builds_no_experiment_model():
    """`pdwctl --help` lists the commands without importing NumPy, pydantic or the experiment's
    models (pdwctl.config): they were 0.2 s of a 0.5 s --help."""
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from pdwctl.cli import app\n"
        "assert CliRunner().invoke(app, ['--help']).exit_code == 0\n"
        "heavy = ('numpy', 'pydantic', 'pdwctl.config', 'yaml')\n"
        "print(','.join(sorted(m for m in heavy if m in sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"loaded by --help: {out.stdout.strip()}"


def test_the_packages_names_load_on_first_use():
    import pdwctl
    from pdwctl.config import Experiment
    from pdwctl.walker.engine import simulate

    assert pdwctl.Experiment is Experiment and pdwctl.simulate is simulate
    assert set(pdwctl.__all__) <= set(dir(pdwctl))
    with pytest.raises(AttributeError):
        _ = pdwctl.no_such_name


def test_version_prints_the_packages_version():
    from typer.testing import CliRunner

    from pdwctl import __version__
    from pdwctl.cli import app

    result = CliRunner().invoke(app, ["--version"])
    assert result.exit_code == 0 and result.stdout.strip() == f"pdwctl {__version__}"


def test_every_package_pdwctl_imports_is_declared():
    """A regular install gets only the declared dependencies: every third-party module that
    pdwctl imports must come from one of them (the core, or the extra that guards it). The
    test environment has more installed (click came with dask), so only this check sees it."""
    import ast
    import importlib.metadata as md
    import re

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]

    def names(specs: list[str]) -> set[str]:
        return {re.split(r"[<>=!\[ ;]", s, maxsplit=1)[0].lower().replace("_", "-") for s in specs}

    core = names(project["dependencies"])
    extras = {k: names(v) for k, v in project["optional-dependencies"].items()}
    owners = md.packages_distributions()
    for path in (ROOT / "pdwctl").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                modules = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
            else:
                continue
            for module in modules:
                top = module.split(".")[0]
                if top in sys.stdlib_module_names or top == "pdwctl":
                    continue
                dists = {d.lower().replace("_", "-") for d in owners.get(top, [top])}
                extra = {"gymnasium": "gym", "distributed": "cluster"}.get(top)
                allowed = core | (extras[extra] if extra else set())
                assert dists & allowed, f"{path.relative_to(ROOT)} imports {module}: not declared"

"""Where pdwctl finds the files it ships: the bundled experiments, sweeps and the schema.

The one place that knows the layout. In a wheel they sit inside the package, under
``pdwctl/_bundled/`` (pyproject.toml maps the repository's top-level ``experiments/`` and
``schemas/`` there); in a source checkout (an editable install, or running from the tree)
they are those top-level folders themselves.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent
SCHEMA_PATH = Path("schemas") / "experiment.schema.json"  # `pdwctl schema`'s default output


def folder(name: str) -> Path:
    """A bundled folder (``experiments`` or ``schemas``): the installed copy, else the
    checkout's."""
    installed = _HERE / "_bundled" / name
    return installed if installed.is_dir() else _HERE.parent / name


def experiments() -> Path:
    return folder("experiments")


def schema() -> Path:
    return folder("schemas") / "experiment.schema.json"


def experiment_names() -> list[str]:
    """The bundled experiments, by the name ``pdwctl simulate NAME`` takes."""
    return sorted(p.stem for p in experiments().glob("*.yaml"))


def experiment(name: str) -> Path:
    """A bundled experiment's file by its name (``paper-flat``)."""
    return experiments() / f"{name}.yaml"


def sweep_names() -> list[str]:
    """The bundled sweeps, by the name ``pdwctl sweep NAME`` takes."""
    return sorted(p.stem for p in (experiments() / "sweeps").glob("*.yaml"))


def sweep_file(given: Path) -> Path:
    """``given`` as a sweep file: the path itself when it exists or looks like a path, else
    the bundled sweep of that name (``pdwctl sweep learn-gait-seeds``)."""
    if given.exists() or given.suffix or len(given.parts) > 1:
        return given
    bundled = experiments() / "sweeps" / f"{given}.yaml"
    return bundled if bundled.is_file() else given

"""Every kind of result reads without pdwctl: bare h5py sees units and column names on every
dataset, and xarray (through h5netcdf) opens every group with named dimensions, the time axes
as dimension scales, no ``phony_dim_N``, and text as str."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from conftest import EXPERIMENTS
from typer.testing import CliRunner

from pdwctl import results
from pdwctl.cli import app

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")


def cli(*args: str) -> None:
    r = CliRunner().invoke(app, list(args))
    assert r.exit_code in (0, 3), r.output  # 3: learned nothing, the file is still written


@pytest.fixture(scope="module")
def every_kind(tmp_path_factory) -> dict[str, str]:
    """One file of each kind a command writes."""
    tmp = tmp_path_factory.mktemp("kinds")
    f = {k: str(tmp / f"{k}.h5") for k in ("sim", "gait", "learned", "fal", "ev", "sweep")}
    paper = str(EXPERIMENTS / "paper-flat.yaml")
    cli("simulate", paper, "--steps", "3", "-o", f["sim"])
    cli("find-gait", paper, "-o", f["gait"])
    small = tmp / "small.yaml"
    small.write_text(
        (EXPERIMENTS / "paper-uneven.yaml").read_text().replace("fal: {variant: paper}\n", "")
        + "\nfal: {variant: paper, trials: 12, steps_per_trial: 5, validation_floors: 2}\n"
        + "evaluate: {terrains: 3, steps: 4, ranges: [[flat, 0, 0], [steps, -0.005, 0.005]]}\n"
    )
    cli("learn-gait", "compass-gait", "--seeds", "2", "-o", f["learned"])
    cli("train-fal", str(small), "--gait", f["gait"], "--seeds", "2", "-o", f["fal"])
    cli("evaluate", str(small), "--policy", f["fal"], "-o", f["ev"])
    sweep = tmp / "sweep.yaml"
    sweep.write_text(
        f"name: kinds\nexperiment: {paper}\ncommand: simulate\naxes: {{simulation.steps: [1, 2]}}\n"
    )
    cli("sweep", str(sweep), "-o", str(tmp / "sw"), "--workers", "1")
    f["sweep"] = str(tmp / "sw" / "summary.h5")
    records = [
        {
            "time_ms": 20 * i,
            "phase": 1 + i % 3,
            "stance_leg": i % 2,
            "phi": [0.1, -0.1, 0.0],
            "switches": 1,
            "actuators": [1.0] * 6,
        }
        for i in range(5)
    ]
    f["telemetry"] = str(tmp / "telemetry.h5")
    with results.result_file(f["telemetry"], "telemetry", 0, "") as out:
        results.write_telemetry(out, records, b"PDWC" + bytes(8))
    return f


def _datasets(path: str) -> list[tuple[str, h5py.Dataset]]:
    found: list[tuple[str, h5py.Dataset]] = []
    with h5py.File(path) as f:
        f.visititems(
            lambda n, o: (
                found.append((n, dict(o.attrs), o.dtype, o.ndim))
                if isinstance(o, h5py.Dataset)
                else None
            )
        )
    return found


def _groups(path: str) -> list[str]:
    """Every group that holds a dataset."""
    with h5py.File(path) as f:
        names: set[str] = set()
        f.visititems(lambda n, o: names.add(o.parent.name) if isinstance(o, h5py.Dataset) else None)
    return sorted(names)


KINDS = ["sim", "gait", "learned", "fal", "ev", "sweep", "telemetry"]


@pytest.mark.parametrize("kind", KINDS)
def test_every_dataset_has_units_and_its_columns_named(every_kind, kind):
    rows = _datasets(every_kind[kind])
    assert rows
    for name, attrs, dtype, _ndim in rows:
        names_axis = attrs.get("CLASS") == b"DIMENSION_SCALE" and h5py.check_string_dtype(dtype)
        assert "units" in attrs or "column_units" in attrs or names_axis, f"{kind}: /{name}"
        # CF: `units` is one unit for the whole variable; mixed columns say theirs apart
        assert ", " not in str(attrs.get("units", "")), f"{kind}: /{name} has mixed units"
        assert results.dataset_layout(name) is not None or attrs.get("CLASS") == b"DIMENSION_SCALE"
        if dtype.kind in "SO" and not h5py.check_string_dtype(dtype):
            pytest.fail(f"{kind}: /{name} is bytes, not UTF-8 text")
    q = dict((n, a) for n, a, *_ in rows).get("trajectory/q")
    if q is not None:
        assert q["columns"] == "x_h, y_h, theta1, theta3, theta4, theta5"
        assert q["column_units"] == "m, m, rad, rad, rad, rad" and "units" not in q


@pytest.mark.parametrize("kind", KINDS)
def test_xarray_opens_every_group_with_named_dimensions(every_kind, kind):
    path = every_kind[kind]
    for group in _groups(path):
        with xr.open_dataset(path, group=group, engine="h5netcdf", phony_dims="sort") as ds:
            phony = [d for d in ds.dims if str(d).startswith("phony_dim")]
            assert not phony, f"{kind}: {group} has {phony}"
            for name, var in ds.variables.items():
                assert var.dtype.kind != "S", f"{kind}: {group}/{name} reads as bytes"
            if group in ("/trajectory", "/events", "/telemetry"):
                assert "t" in ds.coords and ds["t"].attrs["units"] == "s"


def test_the_trajectory_reads_in_xarray_as_it_means(every_kind):
    with xr.open_dataset(every_kind["sim"], group="trajectory", engine="h5netcdf") as ds:
        assert list(ds["q"].dims) == ["t", "q_column"]
        assert list(ds["q_column"].values) == ["x_h", "y_h", "theta1", "theta3", "theta4", "theta5"]
        theta1 = ds["q"].sel(q_column="theta1")
        with h5py.File(every_kind["sim"]) as f:
            np.testing.assert_array_equal(theta1.values, f["trajectory/q"][:, 2])


def test_a_column_of_mixed_units_reads_with_no_wrong_unit(every_kind):
    """CF and xarray take ``units`` as the whole variable's one unit: q's "m, m, rad, …" is
    ``column_units``, so xarray labels θ1 by its name alone, not "q [m, m, rad, …]"."""
    import matplotlib

    matplotlib.use("Agg")
    with xr.open_dataset(every_kind["sim"], group="trajectory", engine="h5netcdf") as ds:
        assert "units" not in ds["q"].attrs
        assert ds["q"].attrs["column_units"] == "m, m, rad, rad, rad, rad"
        (line,) = ds["q"].sel(q_column="theta1").plot()
        assert "[" not in line.axes.get_ylabel() and line.axes.get_xlabel() == "t [s]"

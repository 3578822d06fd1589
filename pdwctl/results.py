"""The HDF5 result files of docs/results.md: the only module that imports h5py.

Every file is written to a temporary name beside its target and renamed into place when it
is complete, so an interrupted or failed command never leaves a half-written result.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import itertools
import json
import mmap
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import h5py
import numpy as np

from . import __version__
from .errors import ResultFileError, WriteError
from .files import replacing, write_error
from .policy.target import TargetGait, target_from

FORMAT_VERSION = 1


def source_commit() -> str | None:
    """The git commit of the code, where it runs from a checkout ("+dirty" if modified)."""
    here = Path(__file__).resolve().parent
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        )
        # an installed copy inside some other checkout (a venv in a clone) is no checkout
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != here.parent:
            return None
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        if sha.returncode != 0:
            return None
        dirty = subprocess.run(
            # results/ holds outputs (a committed reproduction rewrites itself): not code
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ".",
                ":(exclude)results",
            ],
            cwd=here.parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
        return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


@contextlib.contextmanager
def result_file(
    path: str | Path,
    kind: str,
    seed: int,
    config_yaml: str,
    command: str | None = None,
    seeds: Any = None,
) -> Iterator[h5py.File]:
    """Open a new result file with docs/results.md's root attributes; in place on success.
    ``seeds``: the seeds of a file of several runs (a multi-seed file, a sweep's summary over
    a seed axis), its root ``seeds``; ``seed`` is then the first.

    The file is built in memory (HDF5's core driver, no backing store) and its image written
    by ``files.replacing``: HDF5 never meets the disk itself. When the library's own writes
    fail (a full disk at its close), h5py raises a RuntimeError and HDF5 crashes the process
    at exit (exit 139); a failing Python write is an OSError, replacing's WriteError."""
    f = h5py.File(f"{Path(path).name}.in-memory", "w", driver="core", backing_store=False)
    try:
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["pdwctl_version"] = __version__
        f.attrs["kind"] = kind
        f.attrs["command"] = command if command is not None else " ".join(sys.argv)
        f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        f.attrs["seed"] = int(seed)
        if seeds is not None and len(seeds):
            f.attrs["seeds"] = np.asarray([int(s) for s in seeds], dtype=np.int64)
        f.attrs["config_yaml"] = config_yaml
        commit = source_commit()
        if commit:
            f.attrs["source_commit"] = commit
        yield f
        describe_datasets(f)
        f.flush()
        image = f.id.get_file_image()
    except OSError as exc:  # a writer's own I/O on the way
        raise write_error(Path(path), exc) from None
    finally:
        f.close()
    with replacing(path) as tmp, open(tmp, "xb") as out:
        out.write(image)


# Every dataset's units and dimensions (docs/results.md), applied to each file as it is
# finished (``describe_datasets``): a reader without pdwctl, bare h5py or xarray through
# h5netcdf, sees what each number is. Units "1": a count, index, flag or ratio.
Q = ("x_h", "y_h", "theta1", "theta3", "theta4", "theta5")
Q_UNITS, QD_UNITS = "m, m, rad, rad, rad, rad", "m/s, m/s, rad/s, rad/s, rad/s, rad/s"
ACT_UNITS = "N m/rad, N m/rad, N m/rad, rad, rad, rad"
SECTION_UNITS = "rad, rad, rad/s, rad/s"
COORDINATES: dict[str, tuple[Any, ...]] = {  # dimensions whose entries have names
    "q_column": Q,
    "actuator": ("k1", "k3", "k4", "phi1_bar", "phi3_bar", "phi4_bar"),
    "section": ("theta1", "theta3", "theta1_dot", "theta3_dot"),
    "foothold_column": ("x", "h"),
    "force": ("F_x", "N"),
    "energy_column": ("kinetic", "gravitational", "spring", "dissipated"),
    "phi": ("phi1", "phi3", "phi4"),
    "membership": ("low", "zero", "high"),
    "output": ("phi_hip", "k_hip", "phi_knee"),
    "validation_column": ("trial", "mean_steps"),
    "phase": (1, 2, 3),
}
LAYOUT: tuple[tuple[str, str, tuple[str, ...]], ...] = (  # (path pattern, units, dimensions)
    (r"(trajectory|events|telemetry)/t", "s", ("t",)),
    (r"trajectory/q", Q_UNITS, ("t", "q_column")),
    (r"trajectory/qd", QD_UNITS, ("t", "q_column")),
    (r"trajectory/(phase|stance_leg)", "1", ("t",)),
    (r"(trajectory|telemetry)/actuators", ACT_UNITS, ("t", "actuator")),
    (r"trajectory/foothold", "m", ("t", "foothold_column")),
    (r"trajectory/ground_force", "N", ("t", "force")),
    (r"trajectory/energy", "J", ("t", "energy_column")),
    (r"trajectory/footholds", "m", ("foothold_index",)),
    (r"events/(kind|step)", "1", ("t",)),
    (r"events/q_(minus|plus)", Q_UNITS, ("t", "q_column")),
    (r"events/qd_(minus|plus)", QD_UNITS, ("t", "q_column")),
    (r"gait/state", SECTION_UNITS, ("phase", "section")),
    (r"gait/actions", ACT_UNITS, ("phase", "actuator")),
    (r"gait/fixed_point", SECTION_UNITS, ("section",)),
    (r"gait/multipliers", "1", ("multiplier",)),
    (r"learning/(return|success)", "1", ("trial",)),
    (r"learning/steps", "steps", ("trial",)),
    (r"learning/(q_table|valid)", "1", ("q_state", "q_action")),
    (r"learning/validation", "trial, steps", ("validation", "validation_column")),
    (r"learning/seeds", "1", ("seed",)),
    (r"learning/return_all", "1", ("seed", "trial")),
    (r"learning/steps_all", "steps", ("seed", "trial")),
    (r"learning/learned_at_all", "trial", ("seed",)),
    (r"learning/trials_all", "trials", ("seed",)),
    (r"seeds/(seed|found|max_multiplier|residual|interrupted)", "1", ("seed",)),
    (r"seeds/trials_to_gait", "trial", ("seed",)),
    (r"seeds/fixed_point", SECTION_UNITS, ("seed", "section")),
    (r"seeds/settled_distance", "rad or rad/s (∞-norm over the section)", ("seed",)),
    (r"seeds/(trials)", "trials", ("seed",)),
    (r"seeds/(return|success)", "1", ("seed", "trial")),
    (r"seeds/steps", "steps", ("seed", "trial")),
    (r"seeds/q_table", "1", ("seed", "q_state", "q_action")),
    (r"seeds/rng_state", "1", ("seed",)),
    (r"fal/centres", SECTION_UNITS, ("section", "membership")),
    (r"fal/actions/(phi_hip|phi_knee)", "rad", ("{0}",)),
    (r"fal/actions/(k_hip)", "N m/rad", ("{0}",)),
    (r"fal/advantages/(phi_hip|k_hip|phi_knee)", "1", ("rule", "{0}_action")),
    (r"learning/w_last/(phi_hip|k_hip|phi_knee)", "1", ("rule", "{0}_action")),
    (
        r"learning/(?:w_all|w_last_all)/(phi_hip|k_hip|phi_knee)",
        "1",
        ("seed", "rule", "{0}_action"),
    ),
    (r"learning/joint_all", "1", ("seed", "rule", "offset")),
    (r"learning/known_all", "1", ("seed", "rule")),
    (r"learning/success_all", "1", ("seed", "trial")),
    (r"learning/rng_state_all", "1", ("seed",)),
    (r"learning/kept_at_all", "trial", ("seed",)),
    (r"learning/validation_all", "trial, steps", ("seed", "validation", "validation_column")),
    (r"fal/greedy", "1", ("rule", "output")),
    (r"fal/offsets", "rad, N m/rad, rad", ("offset", "output")),
    (r"fal/advantages/joint", "1", ("rule", "offset")),
    (r"fal/known", "1", ("rule",)),
    (r"evaluation/[^/]+/[^/]+/steps", "steps", ("floor",)),
    (r"evaluation/[^/]+/[^/]+/failure", "1", ("floor",)),
    (r"gaits/fixed_point", SECTION_UNITS, ("gait", "section")),
    (r"gaits/state", SECTION_UNITS, ("gait", "phase", "section")),
    (r"gaits/actions", ACT_UNITS, ("gait", "phase", "actuator")),
    (r"gaits/(largest_step_down|largest_step_up|step_length)", "m", ("gait",)),
    (r"gaits/gait_sensitivity_norm", "s/m", ("gait",)),
    (r"gaits/validation_mean_steps", "steps", ("gait",)),
    (r"gaits/(seeds|first_seed|max_multiplier|validation_walked|chosen_mask)", "1", ("gait",)),
    (r"robustness/[^/]+/fixed_point", SECTION_UNITS, ("section",)),
    (r"robustness/[^/]+/multipliers", "1", ("multiplier",)),
    (r"robustness/[^/]+/step_time_response", "s/m", ("step_after",)),
    (r"robustness/[^/]+/first_passage/[^/]+/steps", "steps", ("walk",)),
    (r"robustness/[^/]+/first_passage/[^/]+/fell", "1", ("walk",)),
    (r"robustness/bounds/(greedy_steps|reactive_steps|trial_steps)", "steps", ("floor",)),
    (r"robustness/bounds/trials", "trial", ("floor",)),
    (r"robustness/bounds/trial_walked", "1", ("floor",)),
    (r"telemetry/(phase|stance_leg|switches)", "1", ("t",)),
    (r"telemetry/phi", "rad", ("t", "phi")),
    (r"telemetry/image", "1", ("image_byte",)),
    (r"sweep/.+", "1", ("run",)),
)


def dataset_layout(name: str) -> tuple[str, tuple[str, ...]] | None:
    """(units, dimension names) of a dataset by its path, from LAYOUT; None if unknown."""
    for pattern, units, dims in LAYOUT:
        hit = re.fullmatch(pattern, name)
        if hit:
            return units, tuple(d.format(*hit.groups()) for d in dims)
    return None


def describe_datasets(f: h5py.File) -> None:
    """Give every dataset of a finished result its ``units``, ``columns`` (where its last
    dimension has named entries) and a dimension scale per axis, in its own group: the time
    axis ``t`` (or the dataset that names the axis, like /sweep/run), else a coordinate made
    here (names, or 0 … n − 1; footholds −1 … S)."""
    found: list[tuple[str, h5py.Dataset]] = []
    f.visititems(lambda n, o: found.append((n, o)) if isinstance(o, h5py.Dataset) else None)
    for name, ds in found:
        layout = dataset_layout(name)
        if layout is None:  # a coordinate made here, or nothing docs/results.md names
            continue
        units, dims = layout
        # CF's `units` is one unit for the whole variable: a dataset whose columns differ
        # (q: m and rad) gives them as `column_units` (xarray labelled θ1 "q [m, m, rad, …]")
        ds.attrs["column_units" if ", " in units else "units"] = units
        if dims[-1] in COORDINATES and ds.ndim == len(dims):
            ds.attrs["columns"] = ", ".join(str(c) for c in COORDINATES[dims[-1]])
        for axis, dim in enumerate(dims[: ds.ndim]):
            _attach(ds, axis, dim)


def _attach(ds: h5py.Dataset, axis: int, dim: str) -> None:
    """Attach (making it first if need be) the scale ``dim`` of the dataset's group to one
    axis; a scale of another length gets its own name, ``dim_n``."""
    group, n = ds.parent, ds.shape[axis]
    own = ds.name.rsplit("/", 1)[-1] == dim and ds.ndim == 1
    name = dim if dim not in group or group[dim].shape == (n,) else f"{dim}_{n}"
    if own:
        ds.make_scale(dim)
        return
    if name not in group:
        values = COORDINATES.get(dim)
        if values is not None and len(values) == n:
            text = isinstance(values[0], str)
            group.create_dataset(
                name, data=np.array(values, dtype=h5py.string_dtype("utf-8") if text else None)
            )
            if not text:
                group[name].attrs["units"] = "1"
        else:
            first = -1 if dim == "foothold_index" else 0
            group.create_dataset(name, data=np.arange(first, first + n))
            group[name].attrs["units"] = "1"
    scale = group[name]
    if scale.attrs.get("CLASS") != b"DIMENSION_SCALE":
        scale.make_scale(name)
    ds.dims[axis].attach_scale(scale)


BYTES_PER_SAMPLE = 8 * (1 + 6 + 6 + 1 + 1 + 6 + 2 + 2 + 4)  # a /trajectory row, uncompressed


def write_run_attrs(
    f: h5py.File, fingerprint: str, interrupted: bool, headline: dict[str, Any]
) -> None:
    """A sweep run's root attributes: what makes it reusable, and its headline numbers."""
    f.attrs["run_fingerprint"] = fingerprint
    f.attrs["run_interrupted"] = interrupted
    for key, value in headline.items():
        f.attrs[f"headline/{key}"] = value


def check_space(path: str | Path, samples: int) -> None:
    """WriteError unless the folder of ``path`` has room for ``samples`` trajectory rows
    (uncompressed, with a margin): refused before HDF5 runs out of disk half way."""
    folder = Path(path).parent
    need = int(samples * BYTES_PER_SAMPLE * 1.2) + 1_000_000
    free = shutil.disk_usage(folder if folder.exists() else Path(".")).free
    if free < need:
        raise WriteError(
            f"{path}: not enough disk: the result needs up to {need / 1e6:.0f} MB, "
            f"{free / 1e6:.0f} MB are free"
        )


def write_trajectory(
    f: h5py.File, ex: Any, walk: Any, outcome: dict[str, Any], compression: str = "none"
) -> None:
    """``/trajectory`` and ``/events`` of a walk (an ``Expansion`` of the simulator's
    ``Walk``), the samples streamed a block at a time into datasets made at their full size.

    ``compression`` "none" writes each dataset contiguous: for the compass's 1 kHz recording
    that was 0.09 ms a step, where gzip at level 1 (any HDF5 reader has it) cost 1.2 ms a
    step, five times the walk itself, for a file 2.2 times smaller
    (benchmarks/bench_simulate_cli.py; at the 200 Hz default, 0.3 ms more a step for 46 %
    of the bytes); level 1 writes 0.8 % larger than level 4 and 18 % faster. h5py's own
    chunking by column compressed faster than chunks of whole rows."""
    g = f.create_group("trajectory")
    opts: dict[str, Any] = (
        {"compression": "gzip", "compression_opts": 1, "shuffle": True}
        if compression == "gzip"
        else {}
    )
    n = ex.n
    columns = {  # dataset: (columns, file type)
        "t": (0, np.float64),
        "q": (6, np.float64),
        "qd": (6, np.float64),
        "phase": (0, np.int8),
        "stance_leg": (0, np.int8),
        "actuators": (6, np.float64),
        "foothold": (2, np.float64),
        "ground_force": (2, np.float64),
        "energy": (4, np.float64),
    }
    ds = {
        name: g.create_dataset(name, shape=(n, c) if c else (n,), dtype=dt, **opts)
        for name, (c, dt) in columns.items()
    }
    for lo, block in ex.blocks():
        for name, (_, file_type) in columns.items():
            # NumPy narrows phase and stance leg to int8 faster than HDF5's conversion does
            _write_rows(ds[name], lo, getattr(block, name).astype(file_type, copy=False))
    g["energy"].attrs["columns"] = "kinetic, gravitational, spring, dissipated by dampers (J)"
    g.create_dataset("footholds", data=walk.heights)
    g["footholds"].attrs["meaning"] = "terrain heights of footholds -1, 0, 1, ... (m)"
    for key, value in outcome.items():
        g.attrs[key] = value
    e = f.create_group("events")
    e.create_dataset("t", data=walk.ev_t)
    names = np.array(["MFC"[k] for k in walk.ev_kind], dtype=h5py.string_dtype("utf-8"))
    e.create_dataset("kind", data=names)
    e.create_dataset("step", data=walk.ev_step.astype(np.int32))
    e.create_dataset("q_minus", data=ex.ev_q[:, 0])
    e.create_dataset("qd_minus", data=ex.ev_qd[:, 0])
    e.create_dataset("q_plus", data=ex.ev_q[:, 1])
    e.create_dataset("qd_plus", data=ex.ev_qd[:, 1])


def _write_rows(d: h5py.Dataset, lo: int, rows: np.ndarray) -> None:
    """``d[lo : lo + len(rows)] = rows`` through h5py's low-level calls. The slice assignment
    cost about 50 µs a call in selection objects, and 380 µs against 250 µs for a block of
    32,768 rows of six numbers: 25 µs a compass step of the trajectory's write."""
    rows = np.ascontiguousarray(rows, dtype=d.dtype)
    space = d.id.get_space()
    space.select_hyperslab((lo,) + (0,) * (rows.ndim - 1), rows.shape)
    d.id.write(h5py.h5s.create_simple(rows.shape), space, rows)


def write_gait(f: h5py.File, gait: Any, extra: dict[str, Any] | None = None) -> None:
    """``/gait``: θ_p^d, A_p^d, s*, multipliers and the gait's figures."""
    g = f.create_group("gait")
    g.create_dataset("state", data=gait.state)
    g.create_dataset("actions", data=gait.actions)
    g.create_dataset("fixed_point", data=gait.fixed_point)
    g.create_dataset("multipliers", data=np.asarray(gait.multipliers, dtype=complex))
    g.attrs["step_length"] = gait.step_length
    g.attrs["step_period"] = gait.step_period
    g.attrs["speed"] = gait.speed
    g.attrs["cost_of_transport"] = gait.cost_of_transport
    g.attrs["cost_of_transport_net"] = gait.cost_of_transport_net
    g.attrs["residual"] = gait.residual
    g.attrs["stable"] = gait.stable
    g.attrs["min_normal_force"] = gait.min_normal_force
    g.attrs["max_friction_demand"] = gait.max_friction_demand
    for key, value in (extra or {}).items():
        g.attrs[key] = value


def open_result(path: str | Path, need: str | None = None) -> h5py.File:
    """Open a pdwctl result for reading; ResultFileError if it is not one or lacks ``need``."""
    p = Path(path)
    if not p.exists():
        raise ResultFileError(f"{p}: no such result file")
    if p.is_dir():
        raise ResultFileError(f"{p}: is a folder, not a result file")
    if not p.is_file():  # h5py would block on a FIFO until a writer came
        raise ResultFileError(f"{p}: not a regular file (a device, FIFO or socket)")
    _check_raw(p)
    try:
        f = h5py.File(p, "r")
    except OSError as exc:  # HDF5's messages can run over several lines: one line here
        raise ResultFileError(f"{p}: not an HDF5 file ({' '.join(str(exc).split())})") from None
    except Exception as exc:  # damaged superblock or metadata: h5py raises what it meets
        raise ResultFileError(f"{p}: damaged HDF5 file ({_one_line(exc)})") from None
    try:
        return _checked(f, p, need)
    except ResultFileError:
        f.close()
        raise
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
        f.close()
        raise ResultFileError(f"{p}: damaged result file ({_one_line(exc)})") from None


GCOL = b"GCOL"  # a global heap collection's signature: where HDF5 keeps variable-length text
GCOL_HEADER = 16  # signature, version, 3 reserved bytes, the collection's size (8 bytes)
HEAP_OBJECT_HEADER = 16  # index (2), references (2), reserved (4), size (8)
MIN_GCOL = 4096  # HDF5's smallest collection: four bytes "GCOL" in data are not one


def _check_raw(p: Path) -> None:
    """What HDF5 would not survive, found in the bytes before HDF5 opens the file: a global
    heap it would read for ever, and a virtual dataset's mapping, whose damage crashes it."""
    with p.open("rb") as fh:
        if p.stat().st_size < GCOL_HEADER:
            return
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            collections = _check_global_heaps(p, data)
            _check_no_virtual_layout(p, data, collections)


def _check_global_heaps(p: Path, data: mmap.mmap) -> dict[int, set[int]]:
    """Refuse a global heap collection that HDF5 would never finish reading: its free-space
    object (index 0) of size 0 leaves HDF5 1.14's parser on the same byte for ever (the
    fuzz campaign at seed 31 found a read of one text attribute still running after 30
    minutes). Every collection in the file is walked as HDF5 walks it; a collection that
    runs past the file is HDF5's to refuse. Gives each collection's offset and the indices
    of the objects in it."""
    import struct

    collections: dict[int, set[int]] = {}
    at = data.find(GCOL)
    while at >= 0:
        head = data[at + 4 : at + GCOL_HEADER]
        (size,) = struct.unpack_from("<Q", head, 4) if len(head) == 12 else (0,)
        if head[:4] != b"\x01\x00\x00\x00" or size < MIN_GCOL or at + size > len(data):
            at = data.find(GCOL, at + len(GCOL))  # not a collection HDF5 would read
            continue
        end, q = at + size, at + GCOL_HEADER
        indices = collections.setdefault(at, set())
        while q + HEAP_OBJECT_HEADER <= end:
            (index,) = struct.unpack_from("<H", data, q)
            indices.add(index)
            (length,) = struct.unpack_from("<Q", data, q + 8)
            step = HEAP_OBJECT_HEADER + (-(-length // 8) * 8) if index else length
            if step == 0:
                raise ResultFileError(
                    f"{p}: a damaged global heap at byte {at} (an empty free-space "
                    "object: HDF5 would never finish reading it)"
                )
            q += step
        at = data.find(GCOL, at + len(GCOL))
    return collections


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
LAYOUT_VIRTUAL = 3  # a data layout message's class byte for a virtual dataset
LAYOUT_VERSIONS = (4, 5)  # the layout message versions that can hold a virtual dataset


def _check_no_virtual_layout(p: Path, data: mmap.mmap, collections: dict[int, set[int]]) -> None:
    """Refuse a virtual dataset before HDF5 decodes it. Its layout message is a version
    byte (4 or 5), the class byte 3 and a global heap ID, the address of a collection and an
    object's index in it, where the mapping (file and dataset names, two selections) is
    kept. HDF5 2.0 decodes the mapping before it checks the mapping's checksum, so one
    changed byte of a selection crashed the process (SIGSEGV in ``h5o.open``, before
    ``_check_storage`` could refuse it). No pdwctl result holds a virtual dataset, so its
    layout is refused, damaged or not, wherever the 14 bytes name a real heap object (the
    address alone is a small integer: 2,048 matched a symbol table's entry count). Addresses
    count from the superblock (HDF5's base address; 0 unless a user block precedes it)."""
    import struct

    base = next((at for at in (0, 512, 1024, 2048, 4096) if data[at : at + 8] == HDF5_SIGNATURE), 0)
    for at, indices in collections.items():
        objects = indices - {0}  # index 0 is the collection's free space
        if at < base or not objects:
            continue
        needle = bytes([LAYOUT_VIRTUAL]) + struct.pack("<Q", at - base)
        found = data.find(needle, 1)
        while found >= 0:
            end = found + len(needle)
            (index,) = struct.unpack_from("<I", data, end) if end + 4 <= len(data) else (0,)
            if data[found - 1] in LAYOUT_VERSIONS and index in objects:
                raise ResultFileError(
                    f"{p}: a virtual dataset's layout at byte {found - 1}; "
                    "results hold their own data"
                )
            found = data.find(needle, found + 1)


def _checked(f: h5py.File, p: Path, need: str | None) -> h5py.File:
    """``open_result``'s checks of an open file: a pdwctl result of this format version,
    whose tree holds nothing a reader must not follow, with ``need``."""
    if "format_version" not in f.attrs:
        f.close()
        raise ResultFileError(f"{p}: not a pdwctl result (no format_version attribute)")
    raw = f.attrs["format_version"]
    try:
        version = int(raw)
    except (TypeError, ValueError):
        f.close()
        raise ResultFileError(f"{p}: format_version {raw!r} is not a version number") from None
    if version != FORMAT_VERSION:
        f.close()
        raise ResultFileError(f"{p}: format_version {version}, this pdwctl reads {FORMAT_VERSION}")
    try:
        check_tree(f, p)
    except BaseException:
        f.close()
        raise
    if need and need not in f:
        f.close()
        raise ResultFileError(f"{p}: has no /{need} group")
    return f


MAX_OBJECTS = 100_000  # groups and datasets in one result: far beyond any pdwctl writes


def check_tree(f: h5py.File, path: str | Path) -> None:
    """Refuse, from the metadata alone, what no pdwctl result holds and readers must not
    follow: soft or external links (a link loop, a file elsewhere), names that are not UTF-8
    (h5py hands them over as bytes), an object reached twice (a hard-link cycle),
    references, attributes with no dataspace, and more than MAX_OBJECTS objects. Nothing is
    read but names, types and shapes.

    HDF5's own visitors walk the tree (links, then objects, each once: a cycle cannot loop
    them), at about 0.5 ms per object where h5py's groups took 2 ms."""
    hard, unnamed = 0, False

    def on_link(name: bytes, info: Any) -> bytes | None:
        nonlocal hard, unnamed
        if info.type != h5py.h5l.TYPE_HARD:
            return name  # stops the visit: this one is refused below
        try:
            name.decode("utf-8")
        except UnicodeDecodeError:  # h5py then hands readers bytes where they expect str
            unnamed = True
            return name
        hard += 1
        return None if hard <= MAX_OBJECTS else name

    stopped = f.id.links.visit(on_link, info=True)
    if stopped is not None:
        if hard > MAX_OBJECTS:
            raise ResultFileError(f"{path}: more than {MAX_OBJECTS:,} objects")
        if unnamed:
            shown = stopped.decode(errors="replace")
            raise ResultFileError(f"{path}: /{shown} is not a UTF-8 name; result names are")
        raise ResultFileError(f"{path}: /{stopped.decode(errors='replace')} is a link; "
                              "result files hold none")  # fmt: skip
    objects: list[tuple[bytes, int, int]] = []
    h5py.h5o.visit(f.id, lambda name, i: objects.append((name, i.type, i.num_attrs)), info=True)
    if hard != len(objects):  # every object but the root is reached by exactly one link
        raise ResultFileError(f"{path}: an object is reached twice (a hard link)")
    _check_attrs(f.id, "/", len(f.attrs), path)
    for name, kind, attrs in objects:
        where = f"{path}: /{name.decode(errors='replace')}"
        oid = h5py.h5o.open(f.id, name)
        if kind == h5py.h5o.TYPE_DATASET:
            dtype = oid.dtype
            if h5py.check_dtype(ref=dtype) is not None or dtype.kind == "V" or _wide(dtype):
                raise ResultFileError(f"{where} holds {dtype}, not numbers or text")
            if dtype.kind == "O" and h5py.check_dtype(vlen=dtype) not in (str, bytes):
                raise ResultFileError(f"{where} holds objects, not numbers or text")
            _check_storage(oid, where)
        elif kind != h5py.h5o.TYPE_GROUP:
            raise ResultFileError(f"{where} is a named type, not data")
        _check_attrs(oid, name.decode(errors="replace"), attrs, path)


def _check_storage(oid: Any, where: str) -> None:
    """A dataset keeps its data in this file, as every pdwctl result does: no external raw
    storage (a file elsewhere, /dev/zero) and no virtual dataset (a mapping of other files'
    data)."""
    dcpl = oid.get_create_plist()
    if dcpl.get_external_count():
        raise ResultFileError(f"{where} keeps its data in another file; results hold their own")
    if dcpl.get_layout() == h5py.h5d.VIRTUAL:
        raise ResultFileError(f"{where} is a virtual dataset; results hold their own data")


def _wide(dtype: np.dtype) -> bool:
    """A number wider than pdwctl writes (a long double: flipped type bits make one, and
    NumPy has no Python value for it)."""
    return (dtype.kind in "fiu" and dtype.itemsize > 8) or (
        dtype.kind == "c" and dtype.itemsize > 16
    )


def _type_name(aid: Any) -> str:
    vlen = h5py.check_dtype(vlen=aid.dtype)
    return f"a sequence of {vlen}" if vlen is not None else str(aid.dtype)


# attribute types told from HDF5's type class alone: numbers of a width pdwctl writes, text
_NUMBER_CLASSES = (h5py.h5t.INTEGER, h5py.h5t.FLOAT)


def _check_attrs(oid: Any, owner: str, count: int, path: str | Path) -> None:
    for k in range(count):
        aid = h5py.h5a.open(oid, index=k)

        def where(aid: Any = aid) -> str:  # built only for a message
            name = aid.name.decode(errors="replace")
            return f"{path}: attribute {name!r} of /{owner.strip('/')}"

        if aid.get_space().get_simple_extent_type() == h5py.h5s.NULL:
            raise ResultFileError(f"{where()} is empty (no dataspace)")
        tid = aid.get_type()
        kind = tid.get_class()
        if kind == h5py.h5t.STRING or (kind in _NUMBER_CLASSES and tid.get_size() <= 8):
            continue  # no reference, sequence or long double: the common case, without NumPy
        dtype = aid.dtype
        if h5py.check_dtype(ref=dtype) is not None:
            raise ResultFileError(f"{where()} is a reference")
        scales = aid.name in (b"DIMENSION_LIST", b"REFERENCE_LIST")  # HDF5's own, never read
        if _wide(dtype) or (
            dtype.kind in "VO" and not scales and h5py.check_dtype(vlen=dtype) not in (str, bytes)
        ):
            # no result holds one; a string whose type bits were flipped reads as a sequence,
            # and reading it crashed HDF5 (found by tests/results/fuzz_campaign.py)
            raise ResultFileError(f"{where()} holds {_type_name(aid)}, not numbers or text")


@contextlib.contextmanager
def _reading(path: str | Path, need: str | None = None) -> Iterator[h5py.File]:
    """A result open for reading whose missing datasets and attributes are ResultFileError
    naming the file, as every reader below promises; read within ``_memory_bound``."""
    with _memory_bound(path):
        f = open_result(path, need)
        try:
            yield f
        except KeyError as exc:
            what = exc.args[0] if exc.args else exc
            raise ResultFileError(f"{path}: malformed result: {what}") from None
        except (OSError, RuntimeError, ValueError, TypeError, MemoryError) as exc:
            if not isinstance(exc, MemoryError) and not _raised_by_h5py(exc):
                raise  # a reader's own bug is not the file's fault: exit 70
            raise ResultFileError(f"{path}: damaged result file ({_one_line(exc)})") from None
        finally:
            f.close()


READ_MARGIN = 128 << 20  # bytes a read may allocate beyond 64 times the file's size


@contextlib.contextmanager
def _memory_bound(path: str | Path) -> Iterator[None]:
    """While a result is read, the process may map at most READ_MARGIN more than now, plus
    64 times the file's size (what its data can hold even gzip-compressed), by lowering
    RLIMIT_AS's soft limit and restoring it after. A damaged variable-length string can
    declare gigabytes that HDF5 allocates before it finds the heap object shorter (3.4 GB
    once); with the bound, its allocation fails and HDF5 reports it, which is exit 4.
    Where the limit cannot be read or set (not Linux), the read is unbounded."""
    import resource

    try:
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        with open("/proc/self/statm") as statm:
            mapped = int(statm.read().split()[0]) * resource.getpagesize()
        cap = mapped + READ_MARGIN + 64 * Path(path).stat().st_size
    except (OSError, ValueError, AttributeError):
        yield
        return
    infinite = resource.RLIM_INFINITY
    if (soft != infinite and soft <= cap) or (hard != infinite and cap > hard):
        yield  # a tighter limit is in force already
        return
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _raised_by_h5py(exc: BaseException) -> bool:
    """Whether ``exc`` came out of h5py (damaged bytes, as HDF5 meets them) rather than out
    of pdwctl's own code: an OSError always does; others by where they were raised."""
    if isinstance(exc, OSError):
        return True
    tb, last = exc.__traceback__, ""
    while tb is not None:
        last, tb = tb.tb_frame.f_code.co_filename, tb.tb_next
    return "h5py" in Path(last).parts or last.startswith("h5py")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 160 else text[:157] + "..."


def groups(path: str | Path) -> frozenset[str]:
    """The top-level groups a result holds (``trajectory``, ``gait``, ``fal``, ...)."""
    with _reading(path) as f:
        return frozenset(f)


def root_attrs(path: str | Path) -> dict[str, Any]:
    """The root attributes (docs/results.md): kind, seed, config_yaml, run_fingerprint, ...;
    text stored as fixed-length bytes comes back as str."""
    with _reading(path) as f:
        return {k: _text(f, k, path) if _is_text(v) else v for k, v in f.attrs.items()}


def _is_text(v: Any) -> bool:
    return isinstance(v, bytes | np.bytes_ | str) or (
        isinstance(v, np.ndarray) and v.shape == () and v.dtype.kind in "SUO"
    )


PROVENANCE = ("kind", "pdwctl_version", "source_commit", "seed", "seeds", "created", "command")


def describe(path: str | Path) -> dict[str, Any]:
    """What ``pdwctl show`` prints: a result's kind and provenance, every group's scalar and
    small attributes (its headline figures, three levels deep), each dataset's shape and units,
    and the resolved experiment it ran."""
    with _reading(path) as f:
        out: dict[str, Any] = {
            "file": str(path),
            "provenance": {k: plain(f.attrs[k]) for k in PROVENANCE if k in f.attrs},
            "groups": {},
            "config_yaml": config_text(f) if "config_yaml" in f.attrs else "",
        }
        run = {k: plain(v) for k, v in f.attrs.items() if str(k).startswith(("run_", "headline"))}
        if run:
            out["sweep_run"] = run

        def visit(name: str, obj: Any) -> None:
            if name.count("/") > 2:  # /evaluation/<range>/<controller> is the deepest
                return
            if isinstance(obj, h5py.Group):
                attrs = {k: plain(v) for k, v in obj.attrs.items() if np.size(v) <= 8}
                out["groups"][name] = {"attributes": attrs, "datasets": {}}
            else:
                parent = name.rsplit("/", 1)[0] if "/" in name else ""
                entry = {"shape": list(obj.shape), "dtype": str(obj.dtype)}
                for key in ("units", "column_units"):
                    if key in obj.attrs:
                        entry[key] = plain(obj.attrs[key])
                out["groups"].setdefault(parent, {"attributes": {}, "datasets": {}})
                out["groups"][parent]["datasets"][name.rsplit("/", 1)[-1]] = entry

        f.visititems(visit)
        return out


def plain(v: Any) -> Any:
    """An attribute or value as plain Python: str for bytes, lists for arrays, (re, im) for
    complex numbers."""
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray):
        return [plain(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        x = v.item()
        if isinstance(x, np.generic):  # no Python equivalent (a long double): its nearest
            return float(x) if isinstance(x, np.floating) else str(x)
        return plain(x)
    if isinstance(v, complex):
        return [v.real, v.imag]
    return v


def read_trajectory(path: str | Path, data: bool = True) -> dict[str, Any]:
    """``/trajectory``: its attributes (``attrs``), the file's ``config_yaml`` and, with
    ``data``, the samples (t, q, qd, phase, stance_leg, foothold) and the footholds."""
    with _reading(path, need="trajectory") as f:
        g = f["trajectory"]
        out: dict[str, Any] = {"attrs": dict(g.attrs), "config_yaml": config_text(f)}
        if data:
            n = _samples(f, path)
            for k, cols in (("t", ()), ("q", (6,)), ("qd", (6,)), ("phase", ()),
                            ("stance_leg", ()), ("foothold", (2,))):  # fmt: skip
                out[k] = _array(
                    f, f"trajectory/{k}", (n, *cols), limit=n * (cols[0] if cols else 1)
                )
            out["footholds"] = (
                _array(f, "trajectory/footholds", (None,)) if "footholds" in g else np.zeros(2)
            )
            _walk_domains(out, path)
        return out


def _walk_domains(walk: dict[str, Any], path: str | Path) -> None:
    """A trajectory's values within what a walk can be: time never runs back, phases are 1,
    2 or 3 and stance legs 0 or 1 (NaN and infinity ``_array`` refuses already)."""
    bad = (
        "time runs backwards" if np.any(np.diff(walk["t"]) < 0)
        else "a phase other than 1, 2, 3" if not np.isin(walk["phase"], (1, 2, 3)).all()
        else "a stance leg other than 0, 1" if not np.isin(walk["stance_leg"], (0, 1)).all()
        else None
    )  # fmt: skip
    if bad:
        raise ResultFileError(f"{path}: /trajectory holds {bad}: not a walk pdwctl wrote")


def _samples(f: h5py.File, path: str | Path) -> int:
    """The samples of a file's /trajectory, from its metadata, within what its stored
    experiment can record (steps × step time limit × record rate, as the experiment's own
    check bounds it, for the longest walk any command records): a small file that declares
    10⁸ samples is refused unread."""
    t = f.get("trajectory/t")
    if not isinstance(t, h5py.Dataset) or t.shape is None or len(t.shape) != 1:
        raise ResultFileError(f"{path}: /trajectory/t is missing or not one column")
    if t.shape[0] == 0:
        raise ResultFileError(f"{path}: /trajectory holds no samples")
    exp = stored_experiment(path, config_text(f))
    steps = max(
        exp.simulation.steps, exp.learn_gait.episode_steps, exp.fal.steps_per_trial,
        exp.evaluate.steps,
    )  # fmt: skip
    # beyond the rate's grid a step records both ends of each of its three phases, and a
    # failure's state (walker.engine.Stepper)
    per_step = exp.failure.step_time_limit * exp.simulation.record_rate + 7
    most = int(steps * per_step * 1.01) + 1000
    if t.shape[0] > most:
        raise ResultFileError(
            f"{path}: /trajectory declares {t.shape[0]:,} samples; its experiment records "
            f"at most {most:,}"
        )
    return int(t.shape[0])


def read_telemetry(path: str | Path) -> dict[str, Any]:
    """``/telemetry``: t, phi, phase, stance_leg, the image it ran (or None), config_yaml."""
    with _reading(path, need="telemetry") as f:
        g = f["telemetry"]
        t = _array(f, "telemetry/t", (None,))
        n = len(t)
        return {
            "t": t,
            "phi": _array(f, "telemetry/phi", (n, 3)),
            "phase": _array(f, "telemetry/phase", (n,), kinds="iu"),
            "stance_leg": _array(f, "telemetry/stance_leg", (n,), kinds="iu"),
            "image": (
                bytes(_array(f, "telemetry/image", (None,), kinds="u", limit=1 << 20))
                if "image" in g
                else None
            ),
            "config_yaml": config_text(f),
        }


def read_evaluation(path: str | Path) -> tuple[dict[str, dict[str, dict[str, Any]]], dict]:
    """``/evaluation``: per floor range and controller its attributes with ``steps`` and
    ``failure``, in the file's order; and the group's own attributes."""
    with _reading(path, need="evaluation") as f:
        ev = f["evaluation"]
        table = {
            r: {
                c: {
                    **dict(ev[r][c].attrs),
                    "steps": _array(f, f"evaluation/{r}/{c}/steps", (None,)),
                }
                for c in ev[r]
            }
            for r in ev
        }
        return table, dict(ev.attrs)


def read_learning_curve(path: str | Path) -> dict[str, Any] | None:
    """``/learning``'s curves and attributes (None: the file has none): return, steps, and
    with several seeds return_all and seeds (a seed stopped early padded with NaN)."""
    with _reading(path) as f:
        if "learning" not in f:
            return None
        g = f["learning"]
        ret = _array(f, "learning/return", (None,))
        n = len(ret)
        return {
            "attrs": dict(g.attrs),
            "return": ret,
            "steps": _array(f, "learning/steps", (n,)),
            "return_all": _array(f, "learning/return_all", (None, None), finite=False)
            if "return_all" in g
            else None,
            "seeds": _array(f, "learning/seeds", (None,), kinds="iu") if "seeds" in g else None,
        }


def read_sweep_summary(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """A sweep's ``summary.h5``: its ``axes`` and ``headline`` columns, one entry per run, and
    ``status``."""
    with _reading(path, need="sweep") as f:
        g = f["sweep"]

        def columns(name: str) -> dict[str, np.ndarray]:
            if name not in g:
                return {}
            return {
                k: _table_column(f, f"sweep/{name}/{k}", 1)
                for k in g[name]
                if k not in ("run",) and getattr(g[name][k], "ndim", 0)
            }

        status = _table_column(f, "sweep/status", 1) if "status" in g else np.array([])
        return {"axes": columns("axes"), "headline": columns("headline"), "status": status}


def read_gait_figures(path: str | Path) -> dict[str, Any]:
    """``/gait``'s attributes (step length, period, ...) and its ``multipliers``."""
    with _reading(path, need="gait") as f:
        return {
            **dict(f["gait"].attrs),
            "multipliers": _array(f, "gait/multipliers", (4,), finite=False, kinds="fc"),
        }


def write_learning(f: h5py.File, learning: Any) -> None:
    """``/learning``: per-trial return, steps and success, and the Q-table to resume from."""
    g = f.create_group("learning")
    g.create_dataset("return", data=np.asarray(learning.returns, dtype=float))
    g.create_dataset("steps", data=np.asarray(learning.steps, dtype=np.int32))
    g.create_dataset("success", data=np.asarray(learning.success, dtype=bool))
    g.create_dataset("q_table", data=learning.q)
    g.create_dataset("valid", data=learning.valid)
    g.attrs["trials"] = learning.trials
    g.attrs["seed"] = learning.seed
    g.attrs["trials_to_gait"] = learning.trials_to_gait or -1
    if learning.settled_distance is not None:
        g.attrs["settled_distance"] = learning.settled_distance
    g.attrs["interrupted"] = learning.interrupted
    if learning.rng_state is not None:
        g.attrs["rng_state"] = json.dumps(learning.rng_state)


def read_learning(path: str | Path) -> dict[str, Any]:
    """What ``--resume`` needs from a learn-gait file."""
    with _reading(path, need="learning") as f:
        g = f["learning"]
        returns = _array(f, "learning/return", (None,))
        n = returns.shape[0]
        try:
            rng = json.loads(g.attrs["rng_state"]) if "rng_state" in g.attrs else None
            seed = int(g.attrs["seed"])
        except (KeyError, TypeError, ValueError):
            raise ResultFileError(
                f"{path}: /learning lacks a readable seed or generator state"
            ) from None
        return {
            "q": _array(f, "learning/q_table", (None, None)),
            "returns": returns.tolist(),
            "steps": _array(f, "learning/steps", (n,)).tolist(),
            "success": _array(f, "learning/success", (n,), kinds="biu").tolist(),
            "seed": seed,
            "rng_state": rng,
            "trials_to_gait": int(g.attrs.get("trials_to_gait", -1)),
            "config_yaml": config_text(f),
        }


FAL_OUTPUTS = ("phi_hip", "k_hip", "phi_knee")


def read_fal_resume(path: str | Path) -> dict[str, Any]:
    """What ``train-fal --resume`` needs from a one-seed train-fal file: /learning's curves
    and the state after the last whole trial (``w_last``, ``rng_state``), the kept
    advantages (/fal) and its experiment."""
    fal = read_fal(path)
    focused = fal.get("variant") == "focused"  # draws nothing: /fal is its state
    with _reading(path, need="learning") as f:
        g = f["learning"]
        if not focused and ("w_last" not in g or "rng_state" not in g.attrs):
            raise ResultFileError(
                f"{path}: /learning holds no state to resume from (w_last, rng_state): "
                "written by a pdwctl that could not resume train-fal"
            )
        returns = _array(f, "learning/return", (None,))
        n = returns.shape[0]
        w_last = (
            None
            if focused
            else [
                _array(f, f"learning/w_last/{name}", w.shape)
                for name, w in zip(FAL_OUTPUTS, fal["w"], strict=True)
            ]
        )
        try:
            rng = None if focused else json.loads(_text(g, "rng_state", path))
            seed, kept = int(g.attrs["seed"]), g.attrs.get("kept_at")
            learned = int(g.attrs.get("learned_at", -1))
        except (KeyError, TypeError, ValueError):
            raise ResultFileError(
                f"{path}: /learning's seed or generator state is unreadable"
            ) from None
        validation = (
            [(int(t), float(v)) for t, v in _array(f, "learning/validation", (None, 2))]
            if "validation" in g
            else []
        )
        return {
            "seed": seed,
            "returns": returns.tolist(),
            "steps": _array(f, "learning/steps", (n,), kinds="iu").tolist(),
            "success": _array(f, "learning/success", (n,), kinds="biu").astype(bool).tolist(),
            "learned_at": learned if learned > 0 else None,
            "validation": validation,
            "kept_at": int(kept) if kept is not None else None,
            "w": fal["w"],
            "w_last": w_last,
            "rng_state": rng,
            "fal": fal,
            "config_yaml": config_text(f),
        }


def read_fal_seeds(path: str | Path) -> dict[str, Any] | None:
    """What ``train-fal --resume`` needs from a multi-seed train-fal file (None: it holds
    one seed): every seed that ran, as far as it went (``read_fal_resume``'s fields; the
    focused variant's values and known rules in ``joint`` and ``known``), the seeds never
    started, whether a stop cut the file short, its /fal and its experiment."""
    fal = read_fal(path)
    focused = fal.get("variant") == "focused"
    with _reading(path, need="learning") as f:
        g = f["learning"]
        if "seeds" not in g:
            return None
        # deliberately read_seed_learning's shape (the group, its state, the curves): two
        # layouts, learn-gait's /seeds and train-fal's /learning (duplicates lists the pair)
        state = "joint_all" if focused else "rng_state_all"
        if state not in g:
            raise ResultFileError(
                f"{path}: /learning keeps no seed's state ({state}): written before "
                "multi-seed train-fal files could be resumed"
            )
        names = ("seeds", "trials_all", "return_all", "steps_all", "success_all")
        curves = _seed_curves(f, path, [f"learning/{name}" for name in names])
        n = len(curves)
        learned = _array(f, "learning/learned_at_all", (n,), kinds="iu")
        if focused:
            joint = _array(f, "learning/joint_all", (n, *fal["w"][0].shape))
            known = _array(f, "learning/known_all", (n, fal["known"].shape[0]), kinds="b")
        else:
            kept_w = [
                _array(f, f"learning/w_all/{name}", (n, *w.shape))
                for name, w in zip(FAL_OUTPUTS, fal["w"], strict=True)
            ]
            last_w = [
                _array(f, f"learning/w_last_all/{name}", (n, *w.shape))
                for name, w in zip(FAL_OUTPUTS, fal["w"], strict=True)
            ]
            text = _array(f, "learning/rng_state_all", (n,), kinds="OSU")
            validation = (
                _array(f, "learning/validation_all", (n, None, 2), finite=False)
                if "validation_all" in g
                else None
            )
            kept_at = (
                _array(f, "learning/kept_at_all", (n,), kinds="iu")
                if validation is not None
                else None
            )
        runs = []
        for i, run in enumerate(curves):
            run |= {
                "learned_at": int(learned[i]) if learned[i] > 0 else None,
                "validation": [],
                "kept_at": None,
                "w_last": None,
                "rng_state": None,
            }
            if focused:
                run |= {"w": [joint[i]], "known": known[i]}
            else:
                run["rng_state"] = _json_row(text, i, f"{path}: /learning/rng_state_all")
                run["w"] = [w[i] for w in kept_w]
                run["w_last"] = [w[i] for w in last_w]
                if validation is not None:
                    rows = validation[i][np.isfinite(validation[i, :, 0])]
                    run["validation"] = [(int(t), float(v)) for t, v in rows]
                    run["kept_at"] = int(kept_at[i]) if kept_at[i] >= 0 else None
            runs.append(run)
        not_started, cut = _cut_short_marks(g, path)
        return {
            "runs": runs,
            "not_started": not_started,
            "interrupted": cut,
            "fal": fal,
            "config_yaml": config_text(f),
        }


def _seed_curves(f: h5py.File, path: str | Path, names: list[str]) -> list[dict[str, Any]]:
    """Each seed's curves in a multi-seed file, from its datasets ``names`` (seeds, trials
    each, and the padded per-trial return, steps and success): seed, returns, steps and
    success of the trials it ran. ResultFileError if a seed's row does not hold them."""
    seeds = _array(f, names[0], (None,), kinds="iu")
    n = seeds.shape[0]
    trials = _array(f, names[1], (n,), kinds="iu")
    returns = _array(f, names[2], (n, None), finite=False)
    width = returns.shape[1]
    steps = _array(f, names[3], (n, width), kinds="iu")
    success = _array(f, names[4], (n, width), kinds="biu").astype(bool)
    out = []
    for i in range(n):
        k, seed = int(trials[i]), int(seeds[i])
        if not 0 <= k <= width or not np.all(np.isfinite(returns[i, :k])):
            raise ResultFileError(
                f"{path}: /{names[2]} of seed {seed} does not hold its {k} trials"
            )
        out.append(
            {
                "seed": seed,
                "returns": returns[i, :k].tolist(),
                "steps": steps[i, :k].tolist(),
                "success": success[i, :k].tolist(),
            }
        )
    return out


def _json_row(text: np.ndarray, i: int, where: str) -> Any:
    """Row ``i`` of a text dataset, read as JSON; ResultFileError naming ``where`` if not."""
    try:
        raw = text[i].decode() if isinstance(text[i], bytes) else str(text[i])
        return json.loads(raw)
    except (UnicodeDecodeError, ValueError):
        raise ResultFileError(f"{where}: row {i} is not JSON") from None


def _cut_short_marks(g: h5py.Group, path: str | Path) -> tuple[list[int], bool]:
    """A multi-seed group's ``not_started`` seeds and ``interrupted`` flag (``_mark_cut_short``),
    read back; ResultFileError if they are not what a run writes."""
    try:
        left = str(_text(g, "not_started", path)) if "not_started" in g.attrs else ""
        not_started = [int(s) for s in left.split(", ") if s]
        cut = g.attrs.get("interrupted", False)
        if np.shape(cut) != () or np.asarray(cut).dtype.kind not in "biu":
            raise ValueError(cut)
    except ValueError:
        raise ResultFileError(
            f"{path}: {g.name}@not_started or @interrupted is not what a run writes"
        ) from None
    return not_started, bool(cut)


def write_seed_table(
    f: h5py.File,
    rows: list[dict[str, Any]],
    stats: dict[str, float],
    not_started: list[int] | tuple = (),
    interrupted: bool = False,
) -> None:
    """``/seeds``: one row per seed of a multi-seed learn-gait run, and the statistics; a
    run that a stop signal cut short says which seeds never started."""
    g = f.create_group("seeds")
    _mark_cut_short(g, not_started, interrupted)
    g.create_dataset("interrupted", data=np.array([r["interrupted"] for r in rows], dtype=bool))
    g.create_dataset("seed", data=np.array([r["seed"] for r in rows], dtype=np.int64))
    g.create_dataset("trials_to_gait", data=np.array([r["trials_to_gait"] for r in rows]))
    g.create_dataset("found", data=np.array([r["found"] for r in rows], dtype=bool))
    g.create_dataset("fixed_point", data=np.array([r["fixed_point"] for r in rows], dtype=float))
    g.create_dataset("max_multiplier", data=np.array([r["max_multiplier"] for r in rows]))
    g.create_dataset("residual", data=np.array([r["residual"] for r in rows]))
    g.create_dataset("settled_distance", data=np.array([r["settled_distance"] for r in rows]))
    g["settled_distance"].attrs["meaning"] = (
        "∞-norm distance of the greedy episode's last post-heel-strike section from s*"
    )
    for key, value in stats.items():
        g.attrs[key] = value


def write_seed_learning(f: h5py.File, runs: list[Any]) -> None:
    """Each seed's own learning in ``/seeds`` of a multi-seed learn-gait file, what
    ``read_seed_learning`` gives ``--resume``: its trials, per-trial return, steps and success
    (a seed that ran fewer trials padded after its last with NaN, −1 and false), its Q-table
    and its generator's state (JSON)."""
    g = f["seeds"]
    g.create_dataset("trials", data=np.array([r.trials for r in runs], dtype=np.int64))
    g.create_dataset("return", data=_padded([r.returns for r in runs], np.nan, float))
    g.create_dataset("steps", data=_padded([r.steps for r in runs], -1, np.int32))
    g.create_dataset("success", data=_padded([r.success for r in runs], False, bool))
    g.create_dataset("q_table", data=np.stack([r.q for r in runs]))
    states = [json.dumps(r.rng_state) for r in runs]
    g.create_dataset("rng_state", data=np.array(states, dtype=h5py.string_dtype("utf-8")))


def read_seed_learning(path: str | Path) -> dict[str, Any] | None:
    """What ``--resume`` needs from a multi-seed learn-gait file (None: it holds one seed):
    the seeds that ran, each as far as it went (``read_learning``'s fields, its gait's
    fixed point, whether a stop signal cut it), those never started, and the experiment.
    ResultFileError naming the file and the dataset where the record cannot say."""
    with _reading(path, need="learning") as f:
        g = f.get("seeds")
        if not isinstance(g, h5py.Group):
            return None
        if "q_table" not in g:
            raise ResultFileError(
                f"{path}: /seeds keeps no seed's learning (q_table, rng_state): written "
                "before multi-seed files could be resumed"
            )
        names = ("seed", "trials", "return", "steps", "success")
        curves = _seed_curves(f, path, [f"seeds/{name}" for name in names])
        n = len(curves)
        q = _array(f, "seeds/q_table", (n, None, None))
        found = _array(f, "seeds/found", (n,), kinds="biu").astype(bool)
        stopped = _array(f, "seeds/interrupted", (n,), kinds="biu").astype(bool)
        to_gait = _array(f, "seeds/trials_to_gait", (n,), kinds="iu")
        fixed = _array(f, "seeds/fixed_point", (n, 4), finite=False)
        text = _array(f, "seeds/rng_state", (n,), kinds="OSU")
        runs = [
            run
            | {
                "q": q[i],
                "rng_state": _json_row(text, i, f"{path}: /seeds/rng_state"),
                "trials_to_gait": int(to_gait[i]) if found[i] else -1,
                "fixed_point": fixed[i],
                "interrupted": bool(stopped[i]),
            }
            for i, run in enumerate(curves)
        ]
        not_started, cut = _cut_short_marks(g, path)
        return {
            "runs": runs,
            "not_started": not_started,
            "interrupted": cut,
            "config_yaml": config_text(f),
        }


def write_gaits(f: h5py.File, table: dict[str, Any], select: str) -> None:
    """``/gaits``: every distinct gait of a multi-seed learn-gait run, its seeds and its
    robustness measures on validation floors, and which one /gait holds."""
    g = f.create_group("gaits")
    g.attrs["select"] = select
    g.attrs["metric"] = table["metric"]
    g.attrs["chosen"] = table["chosen"]
    groups, measures = table["groups"], table["measures"]
    text = h5py.string_dtype("utf-8")
    g.create_dataset(
        "seeds",
        data=np.array([", ".join(str(r.seed) for r in runs) for runs in groups], dtype=text),
    )
    g.create_dataset("first_seed", data=np.array([runs[0].seed for runs in groups], dtype=np.int64))
    gaits = [runs[0].gait for runs in groups]
    g.create_dataset("fixed_point", data=np.array([x.fixed_point for x in gaits]).reshape(-1, 4))
    g.create_dataset("state", data=np.array([x.state for x in gaits]).reshape(-1, 3, 4))
    g.create_dataset("actions", data=np.array([x.actions for x in gaits]).reshape(-1, 3, 6))
    g.create_dataset("step_length", data=np.array([x.step_length for x in gaits], dtype=float))
    g.create_dataset(
        "max_multiplier", data=np.array([np.max(np.abs(x.multipliers)) for x in gaits], dtype=float)
    )
    for key in (
        "gait_sensitivity_norm",
        "largest_step_down",
        "largest_step_up",
        "validation_walked",
        "validation_mean_steps",
    ):
        g.create_dataset(key, data=np.array([m[key] for m in measures], dtype=float))
    g.create_dataset("chosen_mask", data=np.arange(len(groups)) == table["chosen"])


def read_gaits(path: str | Path) -> dict[str, Any]:
    """``/gaits`` as arrays, with its attributes ``select``, ``metric`` and ``chosen``."""
    with _reading(path, "gaits") as f:
        g = f["gaits"]
        out: dict[str, Any] = {k: plain(v) for k, v in g.attrs.items()}
        for name, ds in g.items():
            if isinstance(ds, h5py.Dataset) and name != "gait":
                out[name] = _table_column(f, f"gaits/{name}", ds.ndim)
        return out


MAX_READ = 10**7  # elements of one dataset a reader takes whole (80 MB of float64)
NUMBERS = "fiu"  # dtype kinds of a real number: float, signed and unsigned integer


def _array(
    f: h5py.File,
    name: str,
    shape: tuple[int | None, ...],
    finite: bool = True,
    kinds: str = NUMBERS,
    limit: int = MAX_READ,
) -> Any:
    """Dataset ``name`` of an open result, checked: present, of ``shape`` (None: any length)
    and of a dtype kind in ``kinds`` (real numbers unless told: no bool, text or complex),
    both from its metadata before anything is read, at most MAX_READ elements, and finite
    where numbers must be; ResultFileError naming the file and the dataset if not."""
    where = f"{f.filename}: /{name}"
    obj = f.get(name)
    if not isinstance(obj, h5py.Dataset):
        raise ResultFileError(f"{where} is missing")
    got = obj.shape
    if got is None:
        raise ResultFileError(f"{where} is empty (no dataspace)")
    if len(got) != len(shape) or any(
        n is not None and n != g for n, g in zip(shape, got, strict=True)
    ):
        want = "×".join("N" if n is None else str(n) for n in shape) or "a scalar"
        raise ResultFileError(f"{where} has shape {got}, expected {want}")
    if int(np.prod(got, dtype=object)) > limit:
        raise ResultFileError(f"{where} declares {got}: more than {limit:,} values")
    if obj.dtype.kind not in kinds:
        raise ResultFileError(
            f"{where} holds {obj.dtype} values, expected {_KIND_NAMES.get(kinds, kinds)}"
        )
    data = obj[()]
    if finite and obj.dtype.kind in "fc" and not np.all(np.isfinite(data)):
        raise ResultFileError(f"{where} holds NaN or infinity")
    return data


_KIND_NAMES = {
    NUMBERS: "real numbers",
    "b": "booleans",
    "biu": "booleans or integers",
    "fiub": "numbers or booleans",
}


def _table_column(f: h5py.File, name: str, rank: int) -> Any:
    """A table's column of any length (and ``rank`` dimensions): text (h5py's variable-length
    strings) or numbers and booleans (NaN allowed: a run that failed has none), checked as
    ``_array`` checks, from the metadata first."""
    obj = f.get(name)
    if isinstance(obj, h5py.Dataset) and h5py.check_dtype(vlen=obj.dtype) in (str, bytes):
        if obj.shape is None or len(obj.shape) != rank or obj.size > MAX_READ:
            raise ResultFileError(f"{f.filename}: /{name} has shape {obj.shape}, expected a column")
        return obj.asstr()[()]
    return _array(f, name, (None,) * rank, finite=False, kinds="fiub")


def _text(obj: Any, name: str, path: str | Path) -> str:
    """Attribute ``name`` of a group or file as text: a str, or UTF-8 bytes (fixed-length
    strings read as bytes), else ResultFileError naming the file and the attribute."""
    where = f"{path}: attribute {name!r} of {obj.name}"
    if name not in obj.attrs:
        raise ResultFileError(f"{where} is missing")
    v = obj.attrs[name]
    if isinstance(v, np.ndarray) and v.shape == () and v.dtype.kind in "SUO":
        v = v[()]
    if isinstance(v, bytes | np.bytes_):
        try:
            return bytes(v).decode("utf-8")
        except UnicodeDecodeError:
            raise ResultFileError(f"{where} is not UTF-8 text") from None
    if isinstance(v, str):
        return v
    raise ResultFileError(f"{where} is {type(v).__name__}, not text")


def config_text(f: h5py.File) -> str:
    """The resolved experiment a result file holds, as YAML text."""
    return _text(f, "config_yaml", f.filename)


@functools.lru_cache(maxsize=32)
def _parsed(text: str, path: str) -> Any:
    """The experiment of a stored config text, validated once per text and file name (every
    reader of a file validates it; the models are frozen, so sharing one is safe)."""
    from .config import parse_experiment

    return parse_experiment(text, f"{path}:config_yaml")


def stored_experiment(path: str | Path, text: str) -> Any:
    """A result file's stored experiment, validated as one: ResultFileError (exit 4) naming
    the file when it is not, since the file is what is wrong, not the command line."""
    from .errors import ConfigError

    try:
        return _parsed(text, str(path))
    except ConfigError as exc:
        first = exc.problems[0] if exc.problems else str(exc)
        raise ResultFileError(
            f"{path}: its stored experiment does not validate ({first})"
        ) from None


def read_gait(path: str | Path) -> dict[str, np.ndarray]:
    """A result file's ``/gait``: state (3, 4), actions (3, 6) and fixed point (4,), checked."""
    with _reading(path, need="gait") as f:
        return {
            "state": _array(f, "gait/state", (3, 4)),
            "actions": _array(f, "gait/actions", (3, 6)),
            "fixed_point": _array(f, "gait/fixed_point", (4,)),
        }


def write_fal(
    f: h5py.File,
    centres: np.ndarray,
    values: list[np.ndarray],
    w: list[np.ndarray],
    target: dict[str, np.ndarray],
) -> None:
    """``/fal`` (docs/results.md) and the target gait it corrects as ``/gait``."""
    g = f.create_group("fal")
    g.create_dataset("centres", data=np.asarray(centres, dtype=float))
    names = ("phi_hip", "k_hip", "phi_knee")
    for name, v, wk in zip(names, values, w, strict=True):
        g.create_dataset(f"actions/{name}", data=np.asarray(v, dtype=float))
        g.create_dataset(f"advantages/{name}", data=wk)
    g.create_dataset("greedy", data=np.stack([np.argmax(wk, axis=1) for wk in w], axis=1))
    gait = f.create_group("gait")
    for key, value in target.items():
        gait.create_dataset(key, data=value)


def write_focused(f: h5py.File, policy: Any, values: list[np.ndarray]) -> None:
    """``/fal`` of a ``fal.variant: focused`` policy (docs/results.md): its joint offsets,
    the (R, A) advantages, which rules are known, and the target gait as ``/gait``."""
    g = f.create_group("fal")
    g.attrs["variant"] = "focused"
    g.attrs["branch"] = int(policy.branch)
    g.attrs["per_step"] = bool(policy.per_step)
    g.create_dataset("centres", data=np.asarray(policy.centres, dtype=float))
    for name, v in zip(("phi_hip", "k_hip", "phi_knee"), values, strict=True):
        g.create_dataset(f"actions/{name}", data=np.asarray(v, dtype=float))
    g.create_dataset("offsets", data=np.asarray(policy.offsets, dtype=float))
    g.create_dataset("advantages/joint", data=np.asarray(policy.w, dtype=float))
    g.create_dataset("known", data=np.asarray(policy.known, dtype=bool))
    if policy.rise_centres is not None:
        g.create_dataset("rise_centres", data=np.asarray(policy.rise_centres, dtype=float))
    gait = f.create_group("gait")
    for key in ("state", "actions", "fixed_point"):
        gait.create_dataset(key, data=getattr(policy.target, key))


def _read_focused(f: h5py.File, path: str | Path) -> dict[str, Any]:
    offsets = _array(f, "fal/offsets", (None, 3))
    w = _array(f, "fal/advantages/joint", (None, offsets.shape[0]))
    known = _array(f, "fal/known", (w.shape[0],), kinds="b")
    rise = _array(f, "fal/rise_centres", (None,)) if "rise_centres" in f["fal"] else None
    base = 81 * (1 if rise is None else rise.size)
    if w.shape[0] == 0 or w.shape[0] % base:
        raise ResultFileError(
            f"{path}: /fal/advantages/joint has {w.shape[0]} rows, not a multiple of {base}"
        )
    if rise is not None and (rise.size < 2 or not np.all(np.diff(rise) > 0)):
        raise ResultFileError(f"{path}: /fal/rise_centres must be 2 or more increasing values")
    return {
        "variant": "focused",
        "centres": _array(f, "fal/centres", (4, 3)),
        "values": [
            _array(f, f"fal/actions/{n}", (None,)) for n in ("phi_hip", "k_hip", "phi_knee")
        ],
        "offsets": offsets,
        "w": [w],
        "known": known.astype(bool),
        "rise_centres": rise,
        "branch": int(f["fal"].attrs["branch"]),
        "per_step": bool(f["fal"].attrs["per_step"]),
        "gait": {
            "state": _array(f, "gait/state", (3, 4)),
            "actions": _array(f, "gait/actions", (3, 6)),
            "fixed_point": _array(f, "gait/fixed_point", (4,)),
        },
        "config_yaml": config_text(f),
    }


def _agree(path: str | Path, fal: dict[str, Any]) -> dict[str, Any]:
    """``fal`` with its stored experiment (``experiment``), once the experiment validates and
    agrees with the tables it describes: the partitions (increasing centres), the action
    sets, the offsets and the number of rules. ResultFileError naming the file if not:
    evaluate once accepted tables that export refused."""
    exp = stored_experiment(path, fal["config_yaml"])
    cfg = exp.fal
    bad = f"{path}: /fal disagrees with its stored experiment:"
    centres = np.asarray(fal["centres"])
    if not np.all(np.diff(centres, axis=1) > 0):
        raise ResultFileError(f"{path}: /fal/centres must increase along each input")
    if not np.allclose(centres, np.array(cfg.centres), rtol=0, atol=1e-12):
        raise ResultFileError(f"{bad} centres {centres.tolist()}, fal.centres {cfg.centres}")
    for name, got, want in zip(
        ("phi_hip", "k_hip", "phi_knee"), fal["values"], cfg.output_values(), strict=True
    ):
        if got.shape != want.shape or not np.allclose(got, want, rtol=0, atol=1e-12):
            raise ResultFileError(
                f"{bad} actions/{name} {got.tolist()}, fal.{name} {want.tolist()}"
            )
    rows = fal["w"][0].shape[0]
    if fal.get("variant") == "focused":
        if cfg.variant != "focused":
            raise ResultFileError(f"{bad} a focused table, fal.variant {cfg.variant!r}")
        offsets = np.array(list(itertools.product(cfg.phi_hip, cfg.k_hip, cfg.phi_knee)))
        if fal["offsets"].shape != offsets.shape or not np.allclose(fal["offsets"], offsets):
            raise ResultFileError(f"{bad} /fal/offsets are not Table III's joint offsets")
        perceptive = cfg.inputs == "state_and_foothold"
        rise = fal["rise_centres"]
        if perceptive != (rise is not None) or (
            rise is not None and not np.allclose(rise, cfg.rise_centres, rtol=0, atol=1e-12)
        ):
            raise ResultFileError(f"{bad} rise_centres, fal.inputs {cfg.inputs!r}")
        per_step = cfg.rule_bases == "per_phase_and_step"
        if fal["per_step"] != per_step:
            raise ResultFileError(f"{bad} per_step, fal.rule_bases {cfg.rule_bases!r}")
        want_rows = 81 * (len(cfg.rise_centres) if perceptive else 1)
        want_rows *= cfg.steps_per_trial if per_step else 1
    else:
        if cfg.variant != "paper":
            raise ResultFileError(f"{bad} the paper's tables, fal.variant {cfg.variant!r}")
        blocks = {"shared": 1, "per_phase": 3, "per_phase_and_step": 3 * cfg.steps_per_trial}
        want_rows = 81 * blocks[cfg.rule_bases]
    if rows != want_rows:
        raise ResultFileError(
            f"{bad} {rows} rules, where fal.rule_bases {cfg.rule_bases!r} gives {want_rows}"
        )
    return {**fal, "experiment": exp}


def read_fal(path: str | Path) -> dict[str, Any]:
    """A policy file's ``/fal`` and its ``/gait`` (with ``variant`` 'focused': that
    learner's joint table, offsets and known rules)."""
    with _reading(path, need="fal") as f:
        if plain(f["fal"].attrs.get("variant", "paper")) == "focused":
            return _agree(path, _read_focused(f, path))
        names = ("phi_hip", "k_hip", "phi_knee")
        values = [_array(f, f"fal/actions/{n}", (None,)) for n in names]
        w = [
            _array(f, f"fal/advantages/{n}", (None, v.size))
            for n, v in zip(names, values, strict=True)
        ]
        if len({a.shape[0] for a in w}) != 1 or w[0].shape[0] % 81:
            raise ResultFileError(f"{path}: /fal/advantages tables of {[a.shape for a in w]} rows")
        fal = {
            "centres": _array(f, "fal/centres", (4, 3)),
            "values": values,
            "w": w,
            "gait": {
                "state": _array(f, "gait/state", (3, 4)),
                "actions": _array(f, "gait/actions", (3, 6)),
                "fixed_point": _array(f, "gait/fixed_point", (4,)),
            },
            "config_yaml": config_text(f),
        }
        return _agree(path, fal)


class PolicyRecord(NamedTuple):
    """What a policy file holds (evaluate --policy, analyze, export): its target gait, and
    its FAL (None: a learn-gait or find-gait file, whose policy is the gait alone)."""

    target: TargetGait
    fal: dict[str, Any] | None


def read_policy(path: str | Path) -> PolicyRecord:
    """A train-fal file's policy (its /fal and the /gait it corrects), or a gait file's."""
    with _reading(path) as f:
        has_fal = "fal" in f
    fal = read_fal(path) if has_fal else None
    return PolicyRecord(target_from(fal["gait"] if fal else read_gait(path)), fal)


def _mark_cut_short(g: h5py.Group, not_started: list[int] | tuple, interrupted: bool) -> None:
    g.attrs["interrupted"] = bool(interrupted)
    g.attrs["not_started"] = ", ".join(str(s) for s in not_started)


def _padded(curves: list[list], fill: float, dtype: Any) -> np.ndarray:
    """Per-seed curves as one (seeds, trials) table; a seed stopped early is padded with
    ``fill`` after its last trial."""
    n = max((len(c) for c in curves), default=0)
    out = np.full((len(curves), n), fill, dtype=dtype)
    for i, c in enumerate(curves):
        out[i, : len(c)] = c
    return out


def write_fal_learning(
    f: h5py.File,
    run: Any,
    runs: list | None = None,
    not_started: list[int] | tuple = (),
    interrupted: bool = False,
) -> None:
    """``/learning`` of the policy's seed; with several seeds also every seed's curves (a
    seed stopped early padded: return NaN, steps −1) and which seeds never started."""
    g = f.create_group("learning")
    g.create_dataset("return", data=np.asarray(run.returns, dtype=float))
    g.create_dataset("steps", data=np.asarray(run.steps, dtype=np.int32))
    g.create_dataset("success", data=np.asarray(run.success, dtype=bool))
    g.attrs["trials"] = run.trials
    g.attrs["seed"] = run.seed
    g.attrs["learned_at"] = run.learned_at or -1
    g.attrs["interrupted"] = run.interrupted
    if run.validation:  # fal.keep 'best': which trial's advantages /fal holds, and why
        g.create_dataset("validation", data=np.asarray(run.validation, dtype=float))
        g.attrs["kept_at"] = run.kept_at
    if run.w_last is not None and run.rng_state is not None:  # --resume's
        for name, w in zip(FAL_OUTPUTS, run.w_last, strict=True):
            g.create_dataset(f"w_last/{name}", data=w)
        g.attrs["rng_state"] = json.dumps(run.rng_state)
    if runs:
        g.attrs["interrupted"] = bool(interrupted or run.interrupted)
        g.attrs["not_started"] = ", ".join(str(s) for s in not_started)
        g.create_dataset("seeds", data=np.array([r.seed for r in runs], dtype=np.int64))
        returns = _padded([r.returns for r in runs], np.nan, float)
        g.create_dataset("return_all", data=returns)
        g.create_dataset("steps_all", data=_padded([r.steps for r in runs], -1, np.int32))
        g.create_dataset("trials_all", data=np.array([r.trials for r in runs], dtype=np.int64))
        g.create_dataset("learned_at_all", data=np.array([r.learned_at or -1 for r in runs]))
        _write_fal_seed_states(g, runs)


def _write_fal_seed_states(g: h5py.Group, runs: list[Any]) -> None:
    """Each seed's own state in a multi-seed train-fal file's ``/learning``, what
    ``read_fal_seeds`` gives ``--resume``: success per trial; the focused variant's values
    and known rules; the paper variant's kept and last advantages, generator state, and
    validations (padded with NaN) and kept trial with fal.keep 'best'."""
    g.create_dataset("success_all", data=_padded([r.success for r in runs], False, bool))
    if all(r.policy is not None for r in runs):  # focused: it draws nothing
        g.create_dataset("joint_all", data=np.stack([r.policy.w for r in runs]))
        g.create_dataset("known_all", data=np.stack([r.policy.known for r in runs]))
        return
    if any(r.w_last is None or r.rng_state is None for r in runs):
        return
    for k, name in enumerate(FAL_OUTPUTS):
        g.create_dataset(f"w_all/{name}", data=np.stack([r.w[k] for r in runs]))
        g.create_dataset(f"w_last_all/{name}", data=np.stack([r.w_last[k] for r in runs]))
    states = [json.dumps(r.rng_state) for r in runs]
    g.create_dataset("rng_state_all", data=np.array(states, dtype=h5py.string_dtype("utf-8")))
    if any(r.validation for r in runs):
        most = max(len(r.validation) for r in runs)
        table = np.full((len(runs), most, 2), np.nan)
        for i, r in enumerate(runs):
            if r.validation:
                table[i, : len(r.validation)] = r.validation
        g.create_dataset("validation_all", data=table)
        kept = [r.kept_at if r.kept_at is not None else -1 for r in runs]
        g.create_dataset("kept_at_all", data=np.array(kept, dtype=np.int64))


def write_evaluation(f: h5py.File, table: dict[str, Any], attrs: dict[str, Any]) -> None:
    """``/evaluation/<floor range>/<controller>`` (docs/results.md)."""
    ev = f.create_group("evaluation")
    for key, value in attrs.items():
        ev.attrs[key] = value
    for rng_name, controllers in table.items():
        for cname, res in controllers.items():
            g = ev.create_group(f"{rng_name}/{cname}")
            for key in ("success_rate", "mean_steps", "speed", "cost_of_transport"):
                g.attrs[key] = res[key]
            g.attrs["mean_steps_ci"] = res["mean_steps_ci"]
            g.create_dataset("steps", data=np.asarray(res["steps"], dtype=np.int32))
            text = [str(x) for x in res["failure"]]
            g.create_dataset("failure", data=np.array(text, dtype=h5py.string_dtype("utf-8")))


def write_robustness(f: h5py.File, table: dict[str, Any], attrs: dict[str, Any]) -> None:
    """``/robustness`` (docs/results.md): per controller its gait sensitivity norm, largest
    single steps and first-passage times; the search and trial bounds of the gait."""
    rb = f.create_group("robustness")
    for key, value in attrs.items():
        rb.attrs[key] = value
    for cname, res in table["controllers"].items():
        g = rb.create_group(cname)
        sen = res["sensitivity"]
        g.attrs["closed_loop_gait"] = sen is not None
        g.attrs["gait_sensitivity_norm"] = np.nan if sen is None else sen.norm
        g.attrs["stable"] = sen is not None and sen.stable
        g.attrs["step_time"] = np.nan if sen is None else sen.step_time
        g.attrs["largest_step_down"] = res["step_down"]
        g.attrs["largest_step_up"] = res["step_up"]
        g.create_dataset("fixed_point", data=np.full(4, np.nan) if sen is None else sen.fixed_point)
        g.create_dataset(
            "multipliers",
            data=np.full(4, np.nan, dtype=complex) if sen is None else sen.multipliers,
        )
        g.create_dataset(
            "step_time_response", data=np.full(30, np.nan) if sen is None else sen.response(30)
        )
        for rng_name, (fp, steps, fell) in res["passage"].items():
            p = g.create_group(f"first_passage/{rng_name}")
            p.attrs["mean"] = fp.mean
            p.attrs["mean_ci"] = np.array(fp.ci, dtype=float)
            for key in ("walks", "falls", "attempted", "max_steps"):
                p.attrs[key] = getattr(fp, key)
            p.create_dataset("steps", data=np.asarray(steps, dtype=np.int32))
            p.create_dataset("fell", data=np.asarray(fell, dtype=bool))
    bounds = table.get("bounds")
    if bounds:
        b = rb.create_group("bounds")
        for key, value in table["bounds_attrs"].items():
            b.attrs[key] = value
        b.attrs["greedy_walked"] = sum(x["greedy"].walked for x in bounds)
        b.attrs["reactive_walked"] = sum(x["reactive"].walked for x in bounds)
        b.attrs["trial_walked"] = sum(x["trial"].walked for x in bounds)
        b.create_dataset("greedy_steps", data=np.array([x["greedy"].deepest for x in bounds]))
        b.create_dataset("reactive_steps", data=np.array([x["reactive"].deepest for x in bounds]))
        b.create_dataset("trial_walked", data=np.array([x["trial"].walked for x in bounds]))
        b.create_dataset("trials", data=np.array([x["trial"].trials for x in bounds]))
        b.create_dataset("trial_steps", data=np.array([x["trial"].deepest for x in bounds]))


def read_robustness(path: str | Path) -> dict[str, Any]:
    """``/robustness`` as plain values: attributes, per controller its attributes and
    first-passage ranges, and the bounds' attributes (None where not measured)."""
    with _reading(path, "robustness") as f:
        rb = f["robustness"]
        out: dict[str, Any] = {"attrs": {k: plain(v) for k, v in rb.attrs.items()}}
        out["controllers"] = {}
        order = {"open_loop": 0, "baseline": 1, "fal": 2}
        for cname in sorted(rb, key=lambda c: (order.get(c, 3), c)):
            g = rb[cname]
            if cname == "bounds" or not isinstance(g, h5py.Group):
                continue
            entry = {k: plain(v) for k, v in g.attrs.items()}
            passages = g.get("first_passage")
            entry["first_passage"] = (
                {}
                if passages is None
                else {r: {k: plain(v) for k, v in p.attrs.items()} for r, p in passages.items()}
            )
            out["controllers"][cname] = entry
        b = rb.get("bounds")
        out["bounds"] = None if b is None else {k: plain(v) for k, v in b.attrs.items()}
        return out


def write_telemetry(
    f: h5py.File, records: list[dict[str, Any]], image: bytes | None = None
) -> None:
    """``/telemetry``: what the device streamed (kind ``telemetry``), and the image it ran."""
    g = f.create_group("telemetry")
    if image is not None:
        g.create_dataset("image", data=np.frombuffer(image, dtype=np.uint8))
    g.create_dataset("t", data=np.array([r["time_ms"] for r in records], dtype=float) / 1000)
    g.create_dataset("phase", data=np.array([r["phase"] for r in records], dtype=np.int8))
    g.create_dataset("stance_leg", data=np.array([r["stance_leg"] for r in records], dtype=np.int8))
    g.create_dataset("phi", data=np.array([r["phi"] for r in records]).reshape(-1, 3))
    g.create_dataset("switches", data=np.array([r["switches"] for r in records], dtype=np.uint8))
    g.create_dataset("actuators", data=np.array([r["actuators"] for r in records]).reshape(-1, 6))
    g.attrs["frames"] = len(records)


def _column(values: list[Any]) -> np.ndarray:
    """A summary column as its natural HDF5 type: integers, floats, bools, else UTF-8 text."""
    plain = [v.item() if isinstance(v, np.generic) else v for v in values]
    if all(isinstance(v, bool) for v in plain):
        return np.array(plain, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in plain):
        return np.array(plain, dtype=np.int64)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in plain):
        return np.array(plain, dtype=float)
    text = [v.decode() if isinstance(v, bytes) else str(v) for v in plain]
    return np.array(text, dtype=h5py.string_dtype("utf-8"))


def write_sweep_summary(path: Path, sweep_yaml: str, columns: dict[str, list[Any]]) -> None:
    """``summary.h5`` of a sweep (kind ``sweep``): one dataset per column under ``/sweep``,
    one row per run; axis values keep their type (an integer axis stays integer)."""
    seeds = sorted({int(s) for s in columns.get("axes/seed", [])})  # a seed axis: its seeds
    with result_file(path, "sweep", seeds[0] if seeds else 0, sweep_yaml, seeds=seeds) as f:
        g = f.create_group("sweep")
        for name, values in columns.items():
            g.create_dataset(name, data=_column(values))

"""The package's shape: the rules a newcomer relies on, checked on the source."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "pdwctl"


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path, ast.parse(path.read_text(encoding="utf-8"))


def test_only_results_reads_or_writes_hdf5():
    """results.py owns the layout of docs/results.md: nothing else imports h5py, opens a
    result file itself or touches a file's attributes."""
    offenders = []
    for path, tree in _modules():
        if path.name == "results.py":
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                if any(n.split(".")[0] == "h5py" for n in names):
                    offenders.append(f"{path.name}:{node.lineno} imports h5py")
            if isinstance(node, ast.Attribute) and node.attr in ("open_result", "attrs"):
                offenders.append(f"{path.name}:{node.lineno} uses .{node.attr}")
    assert offenders == []


def test_import_pdwctl_loads_no_physics():
    import subprocess
    import sys

    code = "import sys, pdwctl; print(sorted(m for m in sys.modules if m.startswith('pdwctl')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "['pdwctl']", out.stdout + out.stderr


def test_cli_commands_are_thin():
    """A command parses, calls the application layer, prints and exits: at most 15 lines of
    body (docstring aside); the work lives in run.py and below."""
    tree = ast.parse((PACKAGE / "cli.py").read_text(encoding="utf-8"))
    long = {}
    for node in tree.body:
        is_command = isinstance(node, ast.FunctionDef) and any(
            (isinstance(d, ast.Call) and getattr(d.func, "attr", "") == "command")
            or (isinstance(d, ast.Attribute) and d.attr == "command")
            for d in node.decorator_list
        )
        if not is_command:
            continue
        body = node.body
        doc = isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
        first = body[1] if doc and len(body) > 1 else body[0]
        lines = node.end_lineno - first.lineno + 1
        if lines > 15:
            long[node.name] = lines
    assert long == {}

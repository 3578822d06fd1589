"""The package's shape: the rules a newcomer relies on, checked on the source."""

from __future__ import annotations

import ast
from collections.abc import Callable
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
    body (docstring aside); the work lives in pdwctl.app and below."""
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


def _imported(path: Path, tree: ast.Module) -> list[tuple[int, str]]:
    """Every pdwctl module ``path`` imports, anywhere in it (functions included), by its
    dotted name: ``from ..learning import gait`` in pdwctl/deploy/x.py is pdwctl.learning.gait."""
    package = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts[:-1])
    if path.name == "__init__.py":
        package = ".".join(path.relative_to(PACKAGE.parent).parts[:-1])
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("pdwctl")]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                if (node.module or "").startswith("pdwctl"):
                    found.append((node.lineno, node.module))
                continue
            base = package.split(".")[: len(package.split(".")) - node.level + 1]
            module = ".".join(base + ([node.module] if node.module else []))
            if node.module:
                found.append((node.lineno, module))
            else:  # from . import a, b: each a module of the package
                found += [(node.lineno, f"{module}.{a.name}") for a in node.names]
    return found


def _offenders(paths: list[Path], allowed: Callable[[str], bool]) -> list[str]:
    return [
        f"{p.relative_to(PACKAGE.parent)}:{line} imports {name}"
        for p in paths
        for line, name in _imported(p, ast.parse(p.read_text(encoding="utf-8")))
        if not allowed(name)
    ]


def _under(name: str, *roots: str) -> bool:
    return any(name == r or name.startswith(r + ".") for r in roots)


def test_the_cli_imports_only_the_application_layer_and_its_display():
    """cli.py declares the commands and maps errors to exit codes; terminal.py is what it
    shows. The work is pdwctl.app's: besides it they import only the leaf modules that do
    none (errors, interrupt's signal bookkeeping, bundled's file names)."""
    leaves = ("pdwctl.errors", "pdwctl.interrupt", "pdwctl.bundled", "pdwctl.__version__")
    cli = _offenders(
        [PACKAGE / "cli.py"], lambda n: _under(n, "pdwctl.app", "pdwctl.terminal", *leaves)
    )
    display = _offenders([PACKAGE / "terminal.py"], lambda n: _under(n, "pdwctl.errors"))
    assert cli + display == []


def test_deploy_and_plots_import_no_learning_module():
    """A policy reaches the device and the figures through pdwctl.policy and the result
    readers, not through the code that trained it."""
    paths = [*sorted((PACKAGE / "deploy").rglob("*.py")), PACKAGE / "plots.py"]
    assert _offenders(paths, lambda n: not _under(n, "pdwctl.learning")) == []


def test_walker_imports_nothing_above_it():
    """The physics knows no config, learner, result file or command."""
    paths = sorted((PACKAGE / "walker").rglob("*.py"))
    assert _offenders(paths, lambda n: _under(n, "pdwctl.walker")) == []


def test_the_probe_sees_every_kind_of_import():
    """The rules above would pass vacuously if _imported missed a form of import."""
    fake = PACKAGE / "deploy" / "x.py"
    tree = ast.parse(
        "import pdwctl.learning.gait\n"
        "from ..learning import gait\n"
        "def f():\n    from ..learning.train_fal import train_fal\n"
        "from . import host\n"
        "from .. import results\n"
    )
    names = sorted(n for _, n in _imported(fake, tree))
    assert names == [
        "pdwctl.deploy.host",
        "pdwctl.learning",
        "pdwctl.learning.gait",
        "pdwctl.learning.train_fal",
        "pdwctl.results",
    ]


def test_no_command_is_dispatched_by_an_if_outside_the_application_layer():
    """What a command does is its object's (app.commands.COMMANDS): no ``if command ==
    "train-fal"`` elsewhere, where a copy could disagree with it."""
    from pdwctl.app.commands import COMMANDS

    names = set(COMMANDS) | {"analyze"}

    def names_a_command(node: ast.AST) -> bool:
        if isinstance(node, ast.Constant):
            return node.value in names
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            return any(names_a_command(e) for e in node.elts)
        return False

    offenders = []
    for path, tree in _modules():
        if _under(".".join(path.relative_to(PACKAGE.parent).parts), "pdwctl.app"):
            continue
        for node in ast.walk(tree):
            tests = []
            if isinstance(node, ast.If | ast.IfExp | ast.While):
                tests = [node.test]
            elif isinstance(node, ast.Match):
                tests = [c.pattern for c in node.cases]
            for t in tests:
                for sub in ast.walk(t):
                    compared = isinstance(sub, ast.Compare) and any(
                        names_a_command(x) for x in [sub.left, *sub.comparators]
                    )
                    matched = isinstance(sub, ast.MatchValue) and names_a_command(sub.value)
                    if compared or matched:
                        offenders.append(f"{path.relative_to(PACKAGE.parent)}:{sub.lineno}")
    assert offenders == []


def test_compiled_code_lives_where_the_cache_key_looks():
    """The compile cache is named after every source of walker.COMPILED_FOLDERS: compiled
    code anywhere else would be cached stale when a callee it was compiled with changed."""
    from pdwctl.walker import COMPILED_FOLDERS

    users = set()
    for path, tree in _modules():
        for node in ast.walk(tree):
            decorators = getattr(node, "decorator_list", [])
            names = [getattr(d, "id", getattr(d, "attr", "")) for d in decorators]
            if any(n in ("compiled", "compiled_nogil", "njit", "jit") for n in names):
                users.add(path.relative_to(PACKAGE).parts[0])
    assert users and users <= set(COMPILED_FOLDERS), users


def test_the_fuzzy_policys_arithmetic_has_one_implementation():
    """Memberships, truth values, the greedy U and eq. 15 are policy/kernel.py's, which the
    greedy policy, the focused learner and the compiled trial all call (issue 32). Anything
    else of that name is a thin wrapper that calls the kernel, or the device's Q14 integers
    (deploy/fixed.py: the firmware's arithmetic, another number format on purpose)."""
    import re

    kernel = {
        n.name
        for n in ast.walk(ast.parse((PACKAGE / "policy" / "kernel.py").read_text()))
        if isinstance(n, ast.FunctionDef)
    }
    wrappers = {
        ("policy/fis.py", "memberships"),
        ("policy/target.py", "apply_offsets"),
        ("learning/train_fal.py", "block_truth_values"),
    }
    named = re.compile(r"membership|truth_value|greedy_u|apply_offsets")
    seen = set()
    for path, tree in _modules():
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in ("policy/kernel.py", "deploy/fixed.py"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and named.search(node.name):
                assert (rel, node.name) in wrappers, f"{rel}: {node.name} outside policy/kernel"
                calls = {
                    getattr(c.func, "id", getattr(c.func, "attr", ""))
                    for c in ast.walk(node)
                    if isinstance(c, ast.Call)
                }
                assert calls & kernel, f"{rel}: {node.name} computes what the kernel does"
                seen.add((rel, node.name))
    assert seen == wrappers


def test_every_name_the_examples_and_benchmarks_import_exists():
    """examples/ and benchmarks/ run on demand, outside the suite: a module moved in the
    package must not break them unseen. Every ``from pdwctl... import name`` in them names a
    module and an attribute that exist."""
    import importlib

    root = PACKAGE.parent
    missing = []
    for path in sorted([*(root / "examples").glob("*.py"), *(root / "benchmarks").glob("*.py")]):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pdwctl"):
                try:
                    module = importlib.import_module(node.module)
                except ImportError as exc:
                    missing.append(f"{path.name}:{node.lineno}: {exc}")
                    continue
                for alias in node.names:
                    if not hasattr(module, alias.name):
                        try:
                            importlib.import_module(f"{node.module}.{alias.name}")
                        except ImportError:
                            missing.append(f"{path.name}:{node.lineno}: {node.module}.{alias.name}")
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("pdwctl"):
                        try:
                            importlib.import_module(alias.name)
                        except ImportError as exc:
                            missing.append(f"{path.name}:{node.lineno}: {exc}")
    assert missing == []

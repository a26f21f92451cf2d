"""The core imports no Qt; resources are found from an installed wheel."""

import ast
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT

CORE = ROOT / "app" / "stereorig" / "core"
FORBIDDEN = ("PySide6", "PyQt5", "PyQt6", "pyqtgraph", "shiboken6", "superqt", "qtpy")


def test_core_sources_import_no_qt():
    offenders = []
    for path in CORE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                if n.split(".")[0] in FORBIDDEN:
                    offenders.append(f"{path.name}: {n}")
    assert offenders == []


def test_importing_every_core_module_loads_no_qt():
    mods = [_module_name(p) for p in CORE.rglob("*.py")]
    code = (
        "import importlib, sys\n"
        f"for m in {mods!r}: importlib.import_module(m)\n"
        "import stereorig.cli\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def _module_name(path: Path) -> str:
    rel = path.relative_to(CORE.parent.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _module_imports(path: Path) -> set[str]:
    """stereorig modules imported at module level (imports inside functions are deferred)."""
    out = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("stereorig"):
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("stereorig")}
    return out


def test_core_modules_import_each_other_without_a_circle():
    graph = {_module_name(p): _module_imports(p) for p in CORE.rglob("*.py")}
    mods = set(graph)
    graph = {m: {d for d in deps if d in mods and d != m} for m, deps in graph.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(m, stack):
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d) :] + [d] if d in stack else [m, d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert cycles == []


# Each layer imports only from layers below it (or within its own package); acquire and depth
# sit side by side and do not know each other. Checked for every import, deferred ones too.
LAYERS = {
    "errors": 0, "model": 0, "atomic": 0, "jobs": 0, "colour": 0, "lens": 0, "rectification": 0,
    "resources": 0, "settings": 0, "camera_settings": 0, "text": 0,
    "io": 1, "calibrate": 2, "acquire": 3, "depth": 3, "rig": 4, "describe": 5, "bench": 5, "soak": 5,
}  # fmt: skip


def test_core_is_split_by_the_data_path_in_layers():
    for pkg in ("acquire", "calibrate", "depth", "io"):
        assert (CORE / pkg / "__init__.py").exists(), pkg
    assert not (CORE / "formats.py").exists()
    found = {
        p.relative_to(CORE).parts[0].removesuffix(".py") for p in CORE.iterdir() if p.name != "__init__.py"
    }
    assert found - {"__pycache__"} == set(LAYERS)
    wrong = []
    for path in CORE.rglob("*.py"):
        here = path.relative_to(CORE).parts[0].removesuffix(".py")
        if here == "__init__":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("stereorig.core."):
                there = node.module.split(".")[2]
                # the small base modules may use each other (the circle test covers them)
                if there != here and LAYERS[there] >= max(1, LAYERS[here]):
                    wrong.append(f"{path.relative_to(CORE)} imports {node.module}")
    assert wrong == []


@pytest.mark.slow
def test_wheel_contains_resources_and_finds_them_when_installed(tmp_path):
    wheel_dir = tmp_path / "wheel"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(wheel_dir),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:  # hatchling not in this environment: build with isolation
        r = subprocess.run(
            [sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(wheel_dir), str(ROOT)],
            capture_output=True,
            text=True,
        )
    assert r.returncode == 0, r.stderr[-2000:]
    (whl,) = wheel_dir.glob("stereorig-*.whl")
    names = zipfile.ZipFile(whl).namelist()
    assert "stereorig/resources/presets/matcher.json" in names
    assert not any(n.startswith("tests/") for n in names)
    target = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--target", str(target), str(whl)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    code = (
        "import stereorig, stereorig.core.resources as r, stereorig.core.depth.matching as m\n"
        "print(stereorig.__file__); print(r.resources_dir()); print(sorted(m.presets()))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(target))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert Path(lines[0]).is_relative_to(target)
    assert Path(lines[1]).is_relative_to(target)
    assert lines[2] == "['balanced', 'fast', 'quality']"

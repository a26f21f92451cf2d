"""The desktop bundle: build it with packaging/build.sh, start it under Xvfb on the synthetic rig
until the main window shows, run the CLI bench from it, and check it holds no test data or
development tools. Slow (about two minutes) but run in CI."""

import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    out = tmp_path_factory.mktemp("bundle")
    env = dict(os.environ, PYTHON=sys.executable, DIST=str(out / "dist"), WORK=str(out / "build"))
    r = subprocess.run(
        ["bash", str(ROOT / "packaging" / "build.sh")], capture_output=True, text=True, env=env, timeout=1500
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    exe = out / "dist" / "stereorig" / "stereorig"
    assert exe.exists()
    return exe


@pytest.mark.slow
def test_bundle_runs_the_cli_bench(bundle, tmp_path):
    r = subprocess.run(
        [str(bundle), "bench", "--frames", "30", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    assert j["frames"] == 30 and j["fps"] > 0 and set(j["stages_ms"]) >= {"match", "rectify"}


@pytest.mark.slow
def test_bundle_opens_the_main_window_and_quits(bundle, tmp_path):
    if not os.environ.get("DISPLAY"):
        pytest.skip("needs a display (scripts/test.sh runs the tests under Xvfb)")
    env = dict(os.environ, STEREORIG_CONFIG_DIR=str(tmp_path / "cfg"), QT_QPA_PLATFORM="xcb")
    r = subprocess.run(
        [str(bundle), "gui", "--quit-after", "4"], capture_output=True, text=True, timeout=120, env=env
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "main window shown, 6 steps, source synthetic rig" in r.stdout


@pytest.mark.slow
def test_bundle_is_lean(bundle):
    root = bundle.parent
    names = {p.name.lower() for p in root.rglob("*")}
    for unwanted in (
        "pytest",
        "hypothesis",
        "pytestqt",
        "ruff",
        "pyinstaller",
        "tests",
        "middlebury2014-quarter",
    ):
        assert unwanted not in names, unwanted
    assert (root / "_internal" / "stereorig" / "resources" / "presets" / "matcher.json").exists()
    size_mb = sum(p.stat().st_size for p in root.rglob("*") if p.is_file() and not p.is_symlink()) / 2**20
    print(f"bundle size {size_mb:.0f} MB")
    assert size_mb < 600  # measured 505 MB (Qt essentials, OpenCV headless, numpy, scipy 87 MB)

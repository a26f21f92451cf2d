#!/usr/bin/env bash
# Builds the one-folder desktop bundle into dist/stereorig/ (run from anywhere).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
"$PY" -m pip install -q "pyinstaller>=6.5"
"$PY" -m PyInstaller --noconfirm --clean --log-level WARN --distpath "${DIST:-dist}" --workpath "${WORK:-build}" \
  packaging/stereorig.spec
cp packaging/stereorig.desktop packaging/stereorig.svg "${DIST:-dist}/stereorig/"
du -sh "${DIST:-dist}/stereorig"

#!/usr/bin/env bash
# The README's test command: installs what is missing (system packages for Qt under Xvfb,
# a venv with the test extras), then runs the tests under Xvfb.
#   scripts/test.sh            the fast default suite (every module's behaviour, a few minutes)
#   scripts/test.sh --full     everything, the slow tests too (what CI runs)
# Any other arguments go to pytest (e.g. scripts/test.sh tests/test_rig.py -x).
set -euo pipefail
cd "$(dirname "$0")/.."

MARK=()  # plain pytest runs the fast suite (pyproject addopts: -m 'not slow')
ARGS=()
for a in "$@"; do
  if [ "$a" = "--full" ]; then MARK=(-m "slow or not slow"); else ARGS+=("$a"); fi
done
set -- ${ARGS[@]+"${ARGS[@]}"}

SYS_PKGS=(xvfb xauth libgl1-mesa-dri libegl1 libxkbcommon-x11-0 libxcb-cursor0 libxcb-icccm4
  libxcb-image0 libxcb-keysyms1 libxcb-randr0 libxcb-render-util0 libxcb-shape0 libxcb-xinerama0
  libxcb-xkb1 libfontconfig1 libdbus-1-3)
if command -v dpkg-query >/dev/null 2>&1; then
  missing=()
  for p in "${SYS_PKGS[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "installing system packages: ${missing[*]}"
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -e '.[test]'

export PATH="$PWD/.venv/bin:$PATH"  # the installed stereorig entry point
export QT_QPA_PLATFORM=${QT_QPA_PLATFORM:-xcb}
if command -v xvfb-run >/dev/null 2>&1 && [ -z "${DISPLAY:-}" ]; then
  exec xvfb-run -a -s "-screen 0 1920x1080x24 +extension GLX" .venv/bin/python -m pytest ${MARK[@]+"${MARK[@]}"} "$@"
else
  exec .venv/bin/python -m pytest ${MARK[@]+"${MARK[@]}"} "$@"
fi

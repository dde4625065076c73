#!/usr/bin/env bash
# Sets up what the build and the tests need: missing Debian packages (installed with
# apt-get when run as root, else the exact line to run is printed) and the Python venv.
# Usage: tools/deps.sh PYTHON VENV_DIR [extra Debian packages...]
set -eu
py=${1:-python3}; venv=${2:-.venv}; shift 2 || true
pkgs="gcc make pkg-config libgsl-dev chromium $*"
missing=""
if command -v dpkg-query >/dev/null 2>&1; then
  for p in $pkgs; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
  done
fi
# a venv needs ensurepip: Debian's own python3 has it in python3-venv
if ! "$py" -c 'import ensurepip, venv' >/dev/null 2>&1; then missing="$missing python3-venv"; fi
if [ -n "$missing" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "deps: installing$missing"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing
  else
    echo "deps: missing Debian packages. Run:"
    echo "  sudo apt-get install -y$missing"
    exit 1
  fi
fi
if [ ! -x "$venv/bin/python" ]; then
  echo "deps: creating $venv"
  "$py" -m venv "$venv"
fi
here=$(cd "$(dirname "$0")/.." && pwd)
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$here/bindings/python/requirements.txt"

#!/usr/bin/env bash
# Sets up the peers' venv for make bench-peers: creates it if missing and installs
# tools/bench/peers/requirements.txt plus the binding's requirements (cffi, numpy: the
# libparticle extension built by make python is imported from bindings/python). Skips pip
# when the venv was set up from the same requirement files. PySPH builds from source
# (a few minutes); pip keeps the built wheel in its cache, so a fresh clone on the same
# machine installs it in seconds.
# Usage: tools/bench/peers/setup.sh PYTHON VENV_DIR
set -eu
py=${1:-python3}; venv=${2:-.venv-peers}
here=$(cd "$(dirname "$0")/../../.." && pwd)
reqs="$here/tools/bench/peers/requirements.txt $here/bindings/python/requirements.txt"
stamp="$venv/.peers-ok"
sum=$(cat $reqs | sha256sum | cut -d' ' -f1)
if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$sum" ]; then
  echo "bench-peers: $venv is up to date"
  exit 0
fi
if [ ! -x "$venv/bin/python" ]; then
  echo "bench-peers: creating $venv"
  "$py" -m venv "$venv"
fi
start=$(date +%s)
"$venv/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip wheel setuptools
for r in $reqs; do
  echo "bench-peers: installing $r (PySPH builds from source the first time: minutes)"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$r"
done
echo "$sum" > "$stamp"
echo "bench-peers: peers installed in $(( $(date +%s) - start )) s"

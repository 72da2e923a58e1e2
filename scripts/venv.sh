#!/usr/bin/env bash
# Create (or reuse) the project's Python virtual environment .venv with the pinned
# packages of requirements.txt: fmpy, libcosimpy, fmu-manipulation-toolbox, numpy, matplotlib,
# pytest and cmake (the CMake of the C harness comes from PyPI, so a fresh
# machine needs nothing but python3).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="$root/.venv"
stamp="$venv/.requirements.sha"
want="$(sha256sum "$root/requirements.txt" | cut -d' ' -f1)"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/requirements.txt"
  echo "$want" > "$stamp"
fi

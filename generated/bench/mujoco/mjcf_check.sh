#!/usr/bin/env bash
# Cross-checks a model's MJCF export against MuJoCo from PyPI (not in CI; the first run installs
# `mujoco`).
#
#   bash generated/bench/mujoco/mjcf_check.sh models/NAME.json [--states N] [--tol T]
#
# Installs MuJoCo's Python bindings into a virtualenv under $MUJOCO_VENV (default
# /tmp/mujoco-venv) once, builds `aerobat` (release), and runs mjcf_check.py: M and C v + G of
# `aerobat export --format mjcf` in MuJoCo against `aerobat dynamics --model-file`.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
if [ $# -lt 1 ]; then
  sed -n '5p' "$0" >&2
  exit 2
fi
model="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
shift
venv="${MUJOCO_VENV:-/tmp/mujoco-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import mujoco' 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet mujoco
fi
cd "$root"
cargo build --release -p aerobat-cli --bin aerobat >&2
"$venv/bin/python" "$here/mjcf_check.py" "$model" --aerobat "$root/target/release/aerobat" "$@"

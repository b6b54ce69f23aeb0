#!/usr/bin/env bash
# Cross-checks any URDF against Pinocchio from PyPI (not in CI; the first run installs `pin`).
#
#   bash generated/bench/pinocchio/urdf_check.sh FILE.urdf fixed|floating [--states N] [--tol T]
#
# 1. Installs Pinocchio's Python bindings (`pin`) into a virtualenv under $PIN_VENV (default
#    /tmp/pin-venv), once.
# 2. Builds `aerobat` (release), loads the URDF in Pinocchio (JointModelFreeFlyer for a
#    floating base), imports it with `aerobat import`, evaluates M, C v and G at random states
#    on both sides (ours: `aerobat dynamics --model-file`, the numeric reference), converting
#    Pinocchio's free-flyer velocity [Rᵀṗ, ω] to ours [ω_B, ṗ_B, θ̇], and prints the largest
#    relative differences (urdf_check.py). Exits non-zero above the tolerance (default 1e-12).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
if [ $# -lt 2 ]; then
  sed -n '4p' "$0" >&2
  exit 2
fi
urdf="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
base="$2"
shift 2
venv="${PIN_VENV:-/tmp/pin-venv}"
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import pinocchio' 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet pin
fi
cd "$root"
cargo build --release -p aerobat-cli --bin aerobat >&2
"$venv/bin/python" "$here/urdf_check.py" "$urdf" --base "$base" --aerobat "$root/target/release/aerobat" "$@"

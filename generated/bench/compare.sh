#!/usr/bin/env bash
# The generated dynamics of this checkout against those of another revision, in one process
# (not in CI; about 2 minutes, most of it compiling both generators' output).
#
#   bash generated/bench/compare.sh [REV]      (default: main)
#
# Exports REV's tree (`git archive`) under $COMPARE_WORK (default /tmp/aerobat-compare),
# renames its packages' version so that Cargo accepts both copies in one build, and builds a
# throw-away crate (generated/bench/compare/main.rs) depending on both `generated` crates,
# with models/aerobat.json and models/urdf_quadruped.json only (AEROBAT_MODELS_DIR). It then
# times the fused mass_coriolis_gravity and momentum_observer_vector of both, and mass_matrix and
# coriolis_matrix alone, in alternating
# batches of 64 calls over the same random states (64 hot, then 4,096 cold), and prints the
# medians and the median of the per-round ratios. The crate lives outside the workspace, so
# the workspace's .cargo/config.toml does not apply: set RUSTFLAGS (for example
# `RUSTFLAGS="-C target-cpu=x86-64-v3"`) to time another target.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
rev="${1:-main}"
work="${COMPARE_WORK:-/tmp/aerobat-compare}"
rm -rf "$work/base" "$work/models"
mkdir -p "$work/base" "$work/models" "$work/crate/src"
git -C "$root" archive "$rev" | tar -x -C "$work/base"
# tar keeps the commit's times: an older revision than the last one compared would look
# unchanged to Cargo, which would keep the previous base's build.
find "$work/base" -type f -exec touch {} +
# Same package names and versions would collide in one lockfile.
sed -i '0,/^version = "0.1.0"/s//version = "0.0.0-base"/' "$work/base/Cargo.toml"
cp "$root/models/aerobat.json" "$root/models/urdf_quadruped.json" "$work/models/"
cat >"$work/crate/Cargo.toml" <<TOML
[package]
name = "compare"
version = "0.0.0"
edition = "2024"
publish = false

[workspace]

[dependencies]
generated = { path = "$root/generated" }
gen_base = { package = "generated", path = "$work/base/generated" }

[profile.release]
debug = false

[profile.release.package.codegen]
opt-level = 3

# As in the workspace (Cargo.toml), which builds \`generated\` incrementally: that splits it
# into more codegen units, and the machine code differs from a plain release build's.
[profile.release.package.generated]
incremental = true
TOML
cp "$root/generated/bench/compare/main.rs" "$work/crate/src/main.rs"
cd "$work/crate"
AEROBAT_MODELS_DIR="$work/models" cargo build --release >&2
echo "this checkout (new) against $rev (base):"
./target/release/compare

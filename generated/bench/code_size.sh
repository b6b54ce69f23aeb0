#!/usr/bin/env bash
# Machine-code bytes per generated function, from the symbol sizes of the release binary.
#
#   bash generated/bench/code_size.sh [MODEL]      (default: aerobat)
#
# Builds `target/release/aerobat` (what the observer runs) and lists every symbol of
# `generated::MODEL::` with its size in bytes (`nm -S --size-sort -C`). A function inlined into
# every caller has no symbol of its own and is not listed.
set -euo pipefail
cd "$(dirname "$0")/../.."
model="${1:-aerobat}"
cargo build --release -p observer --bin aerobat >&2
bin=target/release/aerobat
printf '%-40s %8s\n' "function (generated::$model)" "bytes"
nm -S --size-sort -C "$bin" |
  awk -v pre="generated::${model}::" '
    { name = $4; for (i = 5; i <= NF; i++) name = name " " $i }
    index(name, pre) == 1 {
      sub(pre, "", name); sub(/::h[0-9a-f]+$/, "", name)
      printf "%-40s %8d\n", name, strtonum("0x" $2)
    }'

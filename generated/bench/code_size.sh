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
cargo build --release -p aerobat-cli --bin aerobat >&2
bin=target/release/aerobat
nm -S --size-sort -C "$bin" | python3 -c '
import re, sys
model = sys.argv[1]
seen = {}
for line in sys.stdin:
    parts = line.split(None, 3)
    if len(parts) < 4:
        continue
    name = parts[3].strip()
    # Free functions, and trait methods of the model type that carry their own body.
    m = re.fullmatch(r"generated::%s::(\w+)" % model, name) or re.fullmatch(
        r"<generated::%s::Model as generated::Dynamics<\d+_usize>>::(\w+)" % model, name)
    if m:
        seen[m.group(1)] = max(seen.get(m.group(1), 0), int(parts[1], 16))
print("%-32s %8s" % ("function (generated::" + model + ")", "bytes"))
for k, v in sorted(seen.items(), key=lambda kv: kv[1]):
    print("%-32s %8d" % (k, v))
' "$model"

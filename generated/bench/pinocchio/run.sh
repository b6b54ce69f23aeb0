#!/usr/bin/env bash
# Side-by-side benchmark against Pinocchio (not in CI; about 4 minutes, most of it compiling).
#
#   bash generated/bench/pinocchio/run.sh [MODEL]      (default: aerobat)
#
# 1. Installs Pinocchio's C++ library and headers from PyPI (`libpinocchio`, `cmeel-eigen`)
#    into a virtualenv under $PINOCCHIO_VENV (default /tmp/pinocchio-venv), once.
# 2. Writes the model's Pinocchio construction from models/MODEL.json (model_to_cpp.py), builds
#    bench.cpp with -O3 -march=native, and checks that Pinocchio's joint-space mass matrix
#    equals ours at one state (`aerobat dynamics`), so both sides time the identical model.
# 3. Runs `aerobat bench --cold` (4,096 varying states) and the Pinocchio bench (4,096 states)
#    one after the other and prints our medians, theirs and the ratios.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/../../.."
model="${1:-aerobat}"
venv="${PINOCCHIO_VENV:-/tmp/pinocchio-venv}"
work="${PINOCCHIO_WORK:-/tmp/pinocchio-bench}"
mkdir -p "$work"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet libpinocchio cmeel-eigen
fi
S="$("$venv/bin/python" -c 'import cmeel, os; print(os.path.join(cmeel.__path__[0], "..", "cmeel.prefix"))' 2>/dev/null ||
  echo "$venv/lib/python3*/site-packages/cmeel.prefix")"
S="$(cd $S && pwd)"
python3 "$here/model_to_cpp.py" "$root/models/$model.json" >"$work/model.hpp"
if [ ! -x "$work/bench" ] || [ "$here/bench.cpp" -nt "$work/bench" ] || ! cmp -s "$work/model.hpp" "$work/model.hpp.built"; then
  echo "compiling the Pinocchio bench (about 3 minutes)..." >&2
  g++ -w -std=c++17 -O3 -march=native -DNDEBUG -DBOOST_MPL_LIMIT_LIST_SIZE=30 \
    -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS \
    -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -I"$work" -I"$S/include" -I"$S/include/eigen3" \
    "$here/bench.cpp" -o "$work/bench" -L"$S/lib" -lpinocchio_default -Wl,-rpath,"$S/lib"
  cp "$work/model.hpp" "$work/model.hpp.built"
fi
cd "$root"
cargo build --release -p aerobat-cli --bin aerobat >&2
aerobat=target/release/aerobat
# Same model on both sides: M_θθ at one state.
"$work/bench" --check >"$work/check.json"
python3 - "$work/check.json" "$aerobat" "$model" <<'PY'
import json, subprocess, sys
c = json.load(open(sys.argv[1]))
state = {k: c[k] for k in c if k != "Mjj"}
out = subprocess.run([sys.argv[2], "dynamics", "--model", sys.argv[3]], input=json.dumps(state) + "\n",
                     capture_output=True, text=True, check=True).stdout
m = json.loads(out.splitlines()[0])["M"]
nv = len(m)
nj = len(c["theta"])
ours = [m[nv - nj + a][nv - nj + b] for a in range(nj) for b in range(nj)]
scale = max(abs(x) for x in c["Mjj"])
err = max(abs(x - y) for x, y in zip(ours, c["Mjj"])) / scale
print(f"same model: max |M_θθ(ours) − M_θθ(Pinocchio)| / max |M_θθ| = {err:.1e}", file=sys.stderr)
if err > 1e-12:
    sys.exit("the two models differ")
PY
ours="$("$aerobat" bench --model "$model" --cold --json)"
theirs="$("$work/bench")"
python3 - "$ours" "$theirs" <<'PY'
import json, sys
ours = {t["name"]: t["median_ns"] for t in json.loads(sys.argv[1])["results"]}
pin = json.loads(sys.argv[2])
rows = [
    ("M+C+G: fused mass_coriolis_gravity vs crba + computeCoriolisMatrix + computeGeneralizedGravity",
     ours.get("mcg"), pin["pinocchio_mcg_ns"]),
    ("M+C+G: three separate calls vs the same three", ours.get("mcg_separate"), pin["pinocchio_mcg_ns"]),
    ("momentum_observer_vector (fused) vs M v, Cᵀv − g via computeCoriolisMatrix",
     ours.get("momentum_observer_vector"), pin["pinocchio_observer_ns"]),
]
print("| comparison (4,096 varying states, median ns per call) | ours | Pinocchio | ratio |")
print("|---|---|---|---|")
for what, a, b in rows:
    if a:
        print(f"| {what} | {a:.0f} | {b:.0f} | {b / a:.1f}x |")
PY

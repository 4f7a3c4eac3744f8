#!/bin/bash
# The small minimal solvers of resect against PoseLib's C++, natively, on the same problems.
#
# Usage: bench/native/run.sh [ROUNDS]   (from anywhere; ROUNDS alternating rounds, 5 by default)
#
# Writes the problems (crates/resect-core/examples/minimal_timing.rs: 100,000 P3P triples and 100,000 upright
# problems, gravity along +y), builds that example and bench/native/poselib_minimal.cc (g++ -O3, linked against
# the shared object of PoseLib's Python wheel and the libpython it needs), then alternates the two binaries,
# one round of every solver each, and prints per solver the median ns per call, the range over the rounds and
# the mean number of solutions, with the CPU's vector features. Times are wall time (steady clock) in
# both: the medians over alternating rounds absorb the preemptions of a shared machine.
# PYTHON picks the interpreter that has poselib (default: python3); the build goes to target/native-bench.
# Skips (exit 0, with the reason) when g++ or poselib is missing.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
rounds=${1:-5}
python=${PYTHON:-python3}
work=$root/target/native-bench
mkdir -p "$work"

command -v g++ >/dev/null || { echo "skipped: g++ not found"; exit 0; }
poselib_dir=$("$python" -c "import poselib, os; print(os.path.dirname(poselib.__file__))" 2>/dev/null) ||
    { echo "skipped: $python cannot import poselib (set PYTHON)"; exit 0; }
poselib_so=$(ls "$poselib_dir"/_core*.so | head -1)
pylib=$("$python" -c "import sysconfig; print(sysconfig.get_config_var('LIBDIR'))")
pyver=$("$python" -c "import sysconfig; print(sysconfig.get_config_var('LDVERSION'))")

echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo "features: $(for f in avx2 avx512f fma; do grep -qw $f /proc/cpuinfo && echo -n "$f " || echo -n "no-$f "; done)"
echo "poselib: $poselib_so"

g++ -O3 -std=c++17 -o "$work/poselib_minimal" "$here/poselib_minimal.cc" "$poselib_so" \
    -L"$pylib" -lpython"$pyver" -Wl,-rpath,"$poselib_dir":"$pylib"
(cd "$root" && CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$root/target} cargo build -q --release -p resect-core \
    --example minimal_timing)
resect=${CARGO_TARGET_DIR:-$root/target}/release/examples/minimal_timing
"$resect" write "$work"

: >"$work/rounds.txt"
for _ in $(seq "$rounds"); do
    "$resect" time "$work" 1 >>"$work/rounds.txt"
    "$work/poselib_minimal" "$work" 1 >>"$work/rounds.txt"
done
# Lines "LIBRARY SOLVER NS ns SOLUTIONS solutions": median [min-max] per library and solver.
sort -k2,2 -k1,1 -k3,3n "$work/rounds.txt" | awk '
    function flush() { if (n) printf "%-8s %-13s median %7.1f ns [%.1f-%.1f] %s solutions\n", lib, sol, \
        (n % 2 ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2), v[1], v[n], s; n = 0 }
    { if ($1 != lib || $2 != sol) { flush(); lib = $1; sol = $2 } v[++n] = $3; s = $5 }
    END { flush() }'

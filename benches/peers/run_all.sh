#!/usr/bin/env bash
# Side-by-side benchmarks of faceflow against peer libraries, measured in ONE run:
#   iso-surface (scikit-image, VTK), decimation (VTK vtkDecimatePro, fast-simplification),
#   FEM Lamé cylinder (scikit-fem), and `faceflow bench-surgery` (the surgery pipeline cold, the
#   what-if re-run, the solver paths); peers.md ends with issue #17's goals from this run.
# Writes OUT/peers.json (ratios against the baselines of this same run) and OUT/peers.md;
# intermediate files go to OUT/peers/.
#
# usage: benches/peers/run_all.sh [OUT]   (default out/bench; run from anywhere)
# Rust side: cargo dev profile (faceflow-nodes opt-level 2, faer/nalgebra 3); honours
# CARGO_TARGET_DIR. Needs ../shared/data (the CT head and fran_cut face) beside the repository.
set -uo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/bench}
WORK="$OUT/peers"
mkdir -p "$WORK"
PY=${PYTHON:-python3}
# numpy/scipy run slower with these set (see the project notes); unset them for Python only.
pyrun() { env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "$PY" "$@"; }
FAILED=()
step() { # step NAME CMD...: run, keep going on failure, remember it
    local name=$1
    shift
    echo "== $name" >&2
    if ! "$@"; then
        echo "!! step '$name' failed" >&2
        FAILED+=("$name")
    fi
}

# 1. Peers: install each package on its own so one failure does not hide the others.
STATUS="$WORK/install_status.json"
echo "{" >"$STATUS"
first=1
for pkg in numpy scipy nibabel scikit-image vtk fast-simplification scikit-fem; do
    if pyrun -m pip install -q "$pkg" >"$WORK/pip_$pkg.log" 2>&1; then
        ver=$(pyrun -c "from importlib.metadata import version; print(version('$pkg'))" 2>/dev/null || echo "?")
        val="\"ok $ver\""
    else
        val="\"failed (see peers/pip_$pkg.log)\""
        FAILED+=("pip install $pkg")
    fi
    [ $first = 1 ] || echo "," >>"$STATUS"
    first=0
    printf '  "%s": %s' "$pkg" "$val" >>"$STATUS"
done
echo "" >>"$STATUS"
echo "}" >>"$STATUS"
cat "$STATUS" >&2

# 2. Build our side once (dev profile), then run each benchmark.
step "cargo build examples" cargo build -q -p faceflow-nodes --examples
ex() { cargo run -q -p faceflow-nodes --example "$@"; }
step "iso: faceflow" ex bench_iso "$WORK" >/dev/null
step "iso: peers" pyrun benches/peers/iso_peers.py "$WORK" >/dev/null
step "decimate: faceflow" ex bench_decimate "$WORK" prepare >/dev/null
step "decimate: peers" pyrun benches/peers/decimate_peers.py "$WORK" >/dev/null
step "decimate: distances (one routine for all)" ex bench_decimate "$WORK" measure >/dev/null
step "fem: faceflow" ex bench_fem "$WORK" 3 >/dev/null
step "fem: scikit-fem" pyrun benches/peers/fem_peers.py "$WORK" >/dev/null
# The surgery pipeline's stages, the what-if re-run and the solver paths (issue #17's table).
step "cargo build faceflow" cargo build -q -p faceflow
step "surgery: faceflow bench-surgery" cargo run -q -p faceflow -- bench-surgery --out "$WORK/bench-surgery.json" >/dev/null

# 3. Merge.
step "merge" pyrun benches/peers/merge.py "$WORK" "$STATUS"
for f in peers.json peers.md; do
    [ -f "$WORK/$f" ] && mv "$WORK/$f" "$OUT/$f"
done
echo "wrote $OUT/peers.json and $OUT/peers.md" >&2
if [ ${#FAILED[@]} -gt 0 ]; then
    printf 'failed steps: %s\n' "${FAILED[*]}" >&2
    exit 1
fi

#!/bin/bash
# Cold and warm `nanoctl reproduce --quick`, side by side (docs/architecture.md, "Cold and warm runs").
# usage: benchmarks/cold_warm.sh SRC TAG [reproduce options...]
#   SRC: the src/ folder of the tree to time (PYTHONPATH); TAG: a name for its private, emptied cache.
# Runs with an empty private numba cache (cold), then twice more with that cache (warm), one BLAS thread,
# and prints the wall time of each run. Time the trees to compare alternately on an otherwise idle machine.
set -u
SRC=$1; TAG=$2; shift 2
PY=${PYTHON:-python}
rm -rf "/tmp/cw_$TAG" "/tmp/cwo_$TAG"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 NANOCTL_NUMBA_CACHE_DIR="/tmp/cw_$TAG" PYTHONPATH="$SRC"
cd /tmp || exit 1
for run in cold warm warm; do
  S=$(date +%s.%N)
  "$PY" -m nanoctl reproduce --quick --quiet --out "/tmp/cwo_$TAG" "$@" > "/tmp/cw_${TAG}_$run.log" 2>&1
  rc=$?
  E=$(date +%s.%N)
  echo "$TAG $run $(echo "$E - $S" | bc) s (exit $rc)"
done

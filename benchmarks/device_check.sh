#!/usr/bin/env bash
# Device check of the experimental CUDA backend, for one NVIDIA GPU machine without network.
#
# That machine has python with numba, numba-cuda, numpy, scipy, xarray, h5py and matplotlib,
# but not pydantic, pint, h5netcdf, dask or typer (nor pytest). Fill ./wheels beforehand, on a
# machine with network and the same Python version and platform (wheels/ is git-ignored):
#
#   pip download -d wheels --only-binary=:all: pydantic pint h5netcdf "dask[distributed]" \
#       typer rich pytest hypothesis
#   # other Python on the GPU machine: add --python-version 3.12 --platform manylinux2014_x86_64
#
# (~29 MB for CPython 3.11 x86_64). Then, from the repository root on the GPU machine:
#
#   OUT=/some/dir bash benchmarks/device_check.sh
#
# It installs what is missing from ./wheels (no index), runs tests/cuda on the real GPU
# (NUMBA_ENABLE_CUDASIM=0), then benchmarks/gpu_throughput.py --json (one 31,276-grain system,
# batches of 8, 32 and 80, the CPU engine on 1 thread on the same machine). Every stage has a
# time limit so the whole check ends within 8 minutes; results and logs go to $OUT:
#   $OUT/device_check.log      everything, with timings
#   $OUT/nvidia-smi.txt        the card
#   $OUT/tests_cuda.txt        pytest output (junit in tests_cuda.xml)
#   $OUT/gpu_throughput.json   the figures (written after every stage, so a timeout keeps some)
set -uo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-$PWD/device-check-out}"
mkdir -p "$OUT"
LOG="$OUT/device_check.log"
exec > >(tee -a "$LOG") 2>&1
PY="${PYTHON:-python3}"
start=$(date +%s)
stamp() { echo "[$(( $(date +%s) - start )) s] $*"; }

stamp "device check of graindrag's cuda backend in $PWD"
nvidia-smi > "$OUT/nvidia-smi.txt" 2>&1 || echo "nvidia-smi failed" >> "$OUT/nvidia-smi.txt"
head -n 15 "$OUT/nvidia-smi.txt"
"$PY" -c "import sys, numba, numpy; print(sys.version); print('numba', numba.__version__, \
'numpy', numpy.__version__)"

# 1. the missing Python packages, from ./wheels only
missing=()
for mod in pydantic pint h5netcdf dask typer rich pytest hypothesis; do
  "$PY" -c "import $mod" 2>/dev/null || missing+=("$mod")
done
if [ "${#missing[@]}" -gt 0 ]; then
  stamp "installing from ./wheels: ${missing[*]}"
  if [ ! -d wheels ]; then
    stamp "ERROR: ./wheels is missing (see the pip download command at the top of this script)"
  fi
  pkgs=("${missing[@]/#dask/dask[distributed]}")
  timeout 60 "$PY" -m pip install --no-index --find-links wheels "${pkgs[@]}" \
    > "$OUT/pip.txt" 2>&1 || stamp "could not install ${pkgs[*]} (see pip.txt)"
fi
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}"
# DEVICE_CHECK_SIMULATOR=1 and small BENCH_ARGS: a dry run of this script without a GPU
export NUMBA_ENABLE_CUDASIM="${DEVICE_CHECK_SIMULATOR:-0}"
export NUMBA_NUM_THREADS=1
[ "$NUMBA_ENABLE_CUDASIM" = 1 ] || "$PY" -c "from numba import cuda; cuda.detect()" \
  || stamp "WARNING: numba.cuda sees no GPU"

# 2. the CUDA tests on the GPU (kernels compile on first use: about a minute)
stamp "tests/cuda on the GPU"
timeout 210 "$PY" -m pytest -q -p no:cacheprovider tests/cuda --junitxml="$OUT/tests_cuda.xml" \
  > "$OUT/tests_cuda.txt" 2>&1
rc_tests=$?
tail -n 25 "$OUT/tests_cuda.txt"
stamp "tests/cuda exit status $rc_tests"

# 3. throughput: one paper-size system, batches of 8, 32, 80, and the CPU engine on 1 thread
stamp "benchmarks/gpu_throughput.py"
# shellcheck disable=SC2086
timeout 170 "$PY" benchmarks/gpu_throughput.py --json --out "$OUT/gpu_throughput.json" ${BENCH_ARGS:-} \
  > "$OUT/gpu_throughput.stdout" 2> "$OUT/gpu_throughput.stderr"
rc_bench=$?
cat "$OUT/gpu_throughput.stderr" | tail -n 30
stamp "gpu_throughput exit status $rc_bench"
echo "{\"tests_rc\": $rc_tests, \"bench_rc\": $rc_bench, \"seconds\": $(( $(date +%s) - start ))}" \
  > "$OUT/device_check_status.json"
stamp "done"
[ "$rc_tests" -eq 0 ] && [ "$rc_bench" -eq 0 ]

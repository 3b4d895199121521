#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, -DMANITRACK_FUZZ=ON, clang++, ASan + UBSan) in their own
# build directory and runs each for a bounded time on its committed seed corpus (fuzz/corpus/)
# plus the project's own inputs (share/configs, a synthetic model). Fails on the first crash,
# sanitizer report, leak or input slower than the timeout; the reproducer is then in
# $MANITRACK_FUZZ_DIR/artifacts/<target>/.
#
#   bash scripts/fuzz.sh              # 30 s per target (CI)
#   MANITRACK_FUZZ_SECONDS=3600 bash scripts/fuzz.sh bvh model    # longer, some targets
#   MANITRACK_FUZZ_RUNS=10000000 bash scripts/fuzz.sh bvh         # a number of executions instead
#   MANITRACK_FUZZ_RUNS=10000000 MANITRACK_FUZZ_TIMEOUT=10 bash scripts/fuzz.sh config   # on a busy host
#   MANITRACK_FUZZ_MAX_LEN=16384 bash scripts/fuzz.sh sensor_csv   # shorter inputs, more executions
#   MANITRACK_FUZZ_FORK=2 MANITRACK_FUZZ_RUNS=10000000 bash scripts/fuzz.sh config   # two worker processes
#
# Environment: MANITRACK_FUZZ_BUILD_DIR (default build-fuzz), MANITRACK_FUZZ_DIR (working
# corpora and artifacts, default $MANITRACK_FUZZ_BUILD_DIR/run), MANITRACK_FUZZ_SECONDS,
# MANITRACK_FUZZ_RUNS, MANITRACK_FUZZ_TIMEOUT (seconds after which an input is a hang, default 1,
# model 5; a larger one on a busy host, where starvation alone can exceed 1 s: every input slower
# than 1 s is still written to the artifacts as slow-unit-* to be re-timed alone),
# MANITRACK_FUZZ_MAX_LEN (largest input in bytes, default 65536, model 262144; libFuzzer grows
# its length limit towards it, and executions slow down as inputs grow), MANITRACK_FUZZ_FORK
# (libFuzzer's -fork=N: N worker processes share one corpus; -runs counts all of them; the run
# still stops at the first crash, leak or hang),
# MANITRACK_JOBS (build parallelism, default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build=${MANITRACK_FUZZ_BUILD_DIR:-$root/build-fuzz}
work=${MANITRACK_FUZZ_DIR:-$build/run}
seconds=${MANITRACK_FUZZ_SECONDS:-30}
runs=${MANITRACK_FUZZ_RUNS:-}
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(bvh sensor_csv manifest config model)

cxx=$(command -v clang++-14 || command -v clang++ || true)
if [ -z "$cxx" ]; then
  echo "scripts/fuzz.sh: clang++ not found (Debian/Ubuntu: apt-get install clang-14)" >&2
  exit 1
fi
mkdir -p "$build"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" \
  -DMANITRACK_FUZZ=ON -DMANITRACK_BUILD_TESTS=OFF -DMANITRACK_BUILD_BENCH=OFF > "$build/configure.log" 2>&1 ||
  { cat "$build/configure.log" >&2; exit 1; }
fuzz_targets=()
for t in "${targets[@]}"; do fuzz_targets+=("fuzz_$t"); done
cmake --build "$build" -j "${MANITRACK_JOBS:-2}" --target "${fuzz_targets[@]}" fuzz_model_seed

# Leak checking stays on; a sanitizer report ends the run with a non-zero status.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
for t in "${targets[@]}"; do
  corpus="$work/corpus/$t"
  artifacts="$work/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  seeds=("$root/fuzz/corpus/$t")
  case "$t" in
    config) seeds+=("$root/share/configs") ;;
    model)
      mkdir -p "$work/seeds/model"
      [ -e "$work/seeds/model/sensor_fit.mtm" ] || "$build/fuzz/fuzz_model_seed" "$work/seeds/model"
      seeds+=("$work/seeds/model") ;;
  esac
  limit=(-max_total_time="$seconds")
  [ -n "$runs" ] && limit=(-runs="$runs")
  echo "== fuzz_$t (${runs:-$seconds s}${runs:+ runs})"
  # -timeout=1: an input taking more than a second is a failure (a hang); -rss_limit_mb bounds
  # memory per input; -max_len 64 kB keeps inputs small (the model seeds are larger: 256 kB).
  # The model target loads a whole estimator (every plugin's state, kd-trees) from a valid
  # input, about 0.5 s under ASan on a shared machine: its hang limit is 5 s.
  max_len=65536
  timeout=1
  if [ "$t" = model ]; then max_len=262144; timeout=5; fi
  timeout=${MANITRACK_FUZZ_TIMEOUT:-$timeout}
  max_len=${MANITRACK_FUZZ_MAX_LEN:-$max_len}
  fork=()
  [ -n "${MANITRACK_FUZZ_FORK:-}" ] && fork=(-fork="$MANITRACK_FUZZ_FORK")
  if ! "$build/fuzz/fuzz_$t" "${limit[@]}" "${fork[@]}" -timeout=$timeout -rss_limit_mb=2048 -max_len=$max_len \
      -report_slow_units=1 -artifact_prefix="$artifacts/" -print_final_stats=1 "$corpus" "${seeds[@]}" 2> "$work/$t.log"; then
    echo "fuzz_$t FAILED: see $work/$t.log and $artifacts/" >&2
    tail -40 "$work/$t.log" >&2
    status=1
  fi
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$work/$t.log" | sed "s/^/  /" || true
done
exit $status

#!/usr/bin/env bash
# Builds the fuzz targets (clang, libFuzzer, ASan + UBSan) into build-fuzz/,
# writes their seeds and runs each one:
#   scripts/fuzz.sh --runs N       N inputs per target from a fixed seed, the
#                                  same inputs on every machine (CI: 20,000)
#   scripts/fuzz.sh --seconds S    S seconds per target (a long run)
# Crashes and the inputs that caused them land in build-fuzz/findings/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."
budget=(-runs=20000 -seed=1)
case "${1:-}" in
  --runs) budget=(-runs="$2" -seed=1) ;;
  --seconds) budget=(-max_total_time="$2") ;;
  "") ;;
  *) echo "usage: scripts/fuzz.sh [--runs N | --seconds S]" >&2; exit 2 ;;
esac
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DUMF_FUZZ=ON \
  -DUMF_BUILD_TESTS=OFF >/dev/null
cmake --build build-fuzz -j "${UMF_JOBS:-$(nproc)}"
seeds=build-fuzz/seeds
build-fuzz/bin/fuzz_seeds "$seeds" >/dev/null
status=0
export LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp:print_suppressions=0"
for target in tensor_file npy bvh scene_json rig_json; do
  corpus=build-fuzz/corpus/$target findings=build-fuzz/findings/$target
  mkdir -p "$corpus" "$findings"
  cp -n "$seeds/$target"/* "$corpus"/ 2>/dev/null || true
  log=build-fuzz/fuzz_$target.log
  if build-fuzz/bin/fuzz_$target "$corpus" -dict=tests/fuzz/dict/$target.dict "${budget[@]}" \
      -max_len=65536 -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$findings/" -print_final_stats=1 \
      >"$log" 2>&1; then
    echo "[fuzz] $target: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$') runs, no finding"
  else
    echo "[fuzz] $target: FINDING, see $log and $findings/"
    tail -30 "$log"
    status=1
  fi
done
exit $status

#!/usr/bin/env bash
# bench/fuzz.sh SECONDS: every fuzz target of tests/fuzz (libFuzzer, ASan + UBSan) for SECONDS
# each, from its seed corpus, in the fuzz preset's build (configured and built here if need
# be). Output: one JSON line per target on stdout (executions, rate, corpus growth, peak
# memory, findings: files libFuzzer wrote for a crash, leak, timeout or out-of-memory, kept
# under build/fuzz/bench-fuzz/<target>/); progress on stderr. Exit status 1 if any target
# found anything. Issue 14's target: 1,000,000 executions or more each, no finding.
set -euo pipefail

usage() { echo "usage: bench/fuzz.sh SECONDS   (each target runs SECONDS seconds)" >&2; }
if [[ $# -ne 1 || ${1:-} == -h || ${1:-} == --help ]]; then
  usage
  [[ ${1:-} == -h || ${1:-} == --help ]] && exit 0
  exit 2
fi
seconds=$1
if ! [[ $seconds =~ ^[1-9][0-9]*$ ]]; then
  echo "bench/fuzz.sh: SECONDS must be a positive whole number, got '$seconds'" >&2
  exit 2
fi

repo_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo_root"
[[ -f build/fuzz/CMakeCache.txt ]] || cmake --preset fuzz >&2
cmake --build --preset fuzz >&2
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$repo_root/tests/lsan.supp:print_suppressions=0}

found=0
for source in tests/fuzz/fuzz_*.cpp; do
  target=$(basename "$source" .cpp)
  work=build/fuzz/bench-fuzz/$target
  rm -rf "$work"
  mkdir -p "$work"
  echo "bench/fuzz.sh: $target for $seconds s" >&2
  status=0
  tests/fuzz/run_fuzz.sh "build/fuzz/tests/fuzz/$target" "$seconds" "tests/fuzz/corpus/$target" "$work" > "$work.log" 2>&1 || status=$?
  python3 - "$target" "$seconds" "$status" "$work" "tests/fuzz/corpus/$target" <<'PY' || found=1
import glob, json, os, re, sys
target, seconds, status, work, seeds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
log = open(work + ".log", errors="replace").read()
stats = dict(re.findall(r"^stat::(\w+):\s+(\d+)", log, re.M))
findings = sorted(os.path.basename(p) for p in glob.glob(os.path.join(work, "*"))
                  if re.match(r"(crash|leak|timeout|oom|slow-unit)-", os.path.basename(p)))
runs = int(stats.get("number_of_executed_units", 0))
record = {
    "bench": "fuzz", "target": target, "seconds": seconds, "executions": runs,
    "executions_per_s": int(stats.get("average_exec_per_sec", 0)),
    "seeds": len(os.listdir(seeds)), "corpus_added": int(stats.get("new_units_added", 0)),
    "peak_rss_mb": int(stats.get("peak_rss_mb", 0)), "exit_status": status, "findings": findings,
    "targets": {"executions_ge_1000000": runs >= 1000000, "no_finding": status == 0 and not findings},
}
print(json.dumps(record), flush=True)
sys.exit(0 if status == 0 and not findings else 1)
PY
done
exit "$found"

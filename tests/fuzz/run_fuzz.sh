#!/usr/bin/env bash
# run_fuzz.sh TARGET SECONDS SEEDS WORK: one fuzz target for SECONDS, starting from the seed
# corpus SEEDS (left as it is) and WORK/corpus (new inputs it finds), crashes in WORK/. Exit
# status: libFuzzer's (0: nothing found). Its last lines are the final statistics.
set -euo pipefail
target=$1 seconds=$2 seeds=$3 work=$4
mkdir -p "$work/corpus"
# -rss_limit_mb: a leak or blow-up is a finding, not a swap storm; -timeout: one input hanging.
# FUZZ_SEED (ctest sets it): the same inputs in the same order every run, so that a short run
# that passed here passes on the next machine too (a faster one goes further down the same path).
exec "$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 ${FUZZ_SEED:+-seed="$FUZZ_SEED"} \
  -artifact_prefix="$work/" "$work/corpus" "$seeds"

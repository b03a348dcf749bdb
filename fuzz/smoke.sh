#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-2.0-or-later
# A short fuzzing run for the test suite: the seeds first, then new inputs for a few seconds.
# New inputs go to a scratch folder (the repository's corpus stays as committed); a crash, leak,
# timeout or sanitizer report fails the test and leaves the input in $TMPDIR for a regression test.
#   fuzz/smoke.sh <fuzzer> <seed-corpus-dir> <seconds>
set -euo pipefail
fuzzer=$1 seeds=$2 secs=${3:-8}
# The suppressed third-party leaks are matched by function name: those libraries have no frame
# pointers, so their stacks need the slow unwinder.
case $(basename "$fuzzer") in
  fuzz_vtu_mesh|fuzz_itk_image) export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}fast_unwind_on_malloc=0" ;;
esac
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$(dirname "$0")/lsan.supp:print_suppressions=0}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$fuzzer" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="${TMPDIR:-/tmp}/$(basename "$fuzzer")-" "$work" "$seeds" 2>&1 | tail -n 25
exit "${PIPESTATUS[0]}"

# SPDX-License-Identifier: GPL-2.0-or-later
# What scripts/gpu/run.sh and package-run.sh share; sourced after they set LOGNAME_ (their log's
# file name under $OUT), START and DEADLINE.
log() { echo "[$(( $(date +%s) - START ))s] $*" | tee -a "$OUT/$LOGNAME_"; }
left() { echo $(( DEADLINE - ($(date +%s) - START) )); }
# tmo CMD: CMD bounded by the time left (and by $CAP seconds where set); 3 s parts of the integrated
# bench took 351 s on an H100 (2026-12-21): 1 s parts (114 s) and a cap per tree keep all three.
tmo() { local l c=${CAP:-100000}; l=$(left); [ "$l" -gt 5 ] || { log "no time left for: $*"; return 124; }; [ "$c" -lt "$l" ] && l=$c; timeout "$l" "$@"; }
# At most 8 files come back from a device run: everything in one archive, the log beside it.
pack() { ( cd "$OUT" && ls | grep -vx "results-.*\.tgz\|$LOGNAME_" > /tmp/packlist.$$ ; [ -s /tmp/packlist.$$ ] && tar -czf "results-$(basename "$0" .sh)-$(date +%H%M%S).tgz" -T /tmp/packlist.$$ && xargs rm -f < /tmp/packlist.$$ ); rm -f /tmp/packlist.$$; }

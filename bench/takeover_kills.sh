#!/usr/bin/env bash
# Takeover, measured: the e2e takeover (tests/e2e/run_takeover.sh: a server
# killed mid-take, its capture node moved to a standby that carries the take
# on from the stream, each sample once) run N times; prints each takeover
# time, their median and maximum, and the runs that failed (a sample lost or
# twice fails the run).
# Usage: takeover_kills.sh BUILD_DIR MOCAP_DIR [N=20] [LEASE=3, the server's default]
set -euo pipefail
build=$1 mocap=$2 n=${3:-20} lease=${4:-3}
here=$(cd "$(dirname "$0")" && pwd)
times=() failed=0
for i in $(seq "$n"); do
  if out=$(NATS_LEASE=$lease "$here"/../tests/e2e/run_takeover.sh "$build" "$mocap" 2>&1); then
    t=$(sed -n 's/^takeover: .* \([0-9.]*\) s after the kill$/\1/p' <<< "$out")
    times+=("$t")
    echo "kill $i: $t s"
  else
    failed=$((failed + 1))
    echo "kill $i: FAILED"
    tail -5 <<< "$out"
  fi
done
printf '%s\n' "${times[@]}" | sort -n | awk -v lease="$lease" -v failed="$failed" '
  { t[NR] = $1 }
  END {
    if (NR == 0) { print "no takeover succeeded"; exit 1 }
    printf "lease %s s: %d takeovers, p50 %.2f s, max %.2f s; %d runs failed\n",
           lease, NR, t[int((NR + 1) / 2)], t[NR], failed
    exit failed > 0
  }'

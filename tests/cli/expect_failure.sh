#!/bin/sh
# expect_failure.sh PATTERN COMMAND...: passes when COMMAND exits non-zero and
# its output contains PATTERN (a fixed string).
pattern=$1
shift
out=$("$@" 2>&1)
rc=$?
if [ "$rc" -eq 0 ]; then
  echo "expected failure, got exit 0: $out"
  exit 1
fi
case "$out" in
  *"$pattern"*) exit 0 ;;
esac
echo "exit $rc, but output lacks '$pattern': $out"
exit 1

#!/usr/bin/env bash
# Bad SisFall input, as a user meets it: posewatch-falls reports each bad
# file as skipped with FILE:LINE and evaluates the rest; posewatch-capture
# refuses a bad trial before it sends anything.
# Usage: sisfall_cli.sh BUILD_DIR SISFALL_DIR
set -euo pipefail
build=$(cd "$1" && pwd) sisfall=$(cd "$2" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
fail() { echo "FAIL: $*"; exit 1; }

mkdir trials
good=" -9,-257, -25,  84, 247,  27,-120,-987,  63;"
head -c 20000 "$sisfall"/SA01/D01_SA01_R01.txt > trials/D01_SA01_R01.txt  # cut mid-line
printf '%s\r\n%s\r\n1,2,3,4,5,6,7,8;\r\n' "$good" "$good" > trials/D02_SA01_R01.txt
printf '%s\r\n1,2,3,four,5,6,7,8,9;\r\n' "$good" > trials/D03_SA01_R01.txt
: > trials/D04_SA01_R01.txt
cp "$sisfall"/SA01/F01_SA01_R01.txt trials/
cp "$sisfall"/SA02/D07_SA02_R01.txt trials/

"$build"/server/posewatch-falls --sisfall trials --json out.json > out.txt || fail "posewatch-falls failed"
lines=$(wc -l < trials/D01_SA01_R01.txt)
for expect in "D01_SA01_R01.txt:$((lines + 1)): a sample line ends in ';' (is the file truncated?)" \
              "D02_SA01_R01.txt:3: expected 9 values, found 8" \
              "D03_SA01_R01.txt:2: value 4 ('four') is not an integer" \
              "D04_SA01_R01.txt:1: no samples" \
              "4 files skipped"; do
  grep -qF "$expect" out.txt || { cat out.txt; fail "no '$expect'"; }
done
grep -q "F01_SA01_R01.txt .* yes" out.txt || { cat out.txt; fail "the good fall was not evaluated"; }
grep -q '"skipped": "' out.json || fail "the JSON lacks the skipped files"
grep -q '"sensitivity": 1' out.json || fail "the JSON lacks the sensitivity"
grep -q '"posture": "sitting"' out.json || fail "the JSON lacks D07's sitting"

out=$(POSEWATCH_TOKEN=0000000000000000.$(printf '0%.0s' $(seq 64)) "$build"/capture_node/posewatch-capture \
  --session ward-3 --insecure-loopback --source sisfall:trials/D02_SA01_R01.txt --spool spool 2>&1) \
  && fail "posewatch-capture took a bad trial"
grep -qF "D02_SA01_R01.txt:3: expected 9 values, found 8" <<< "$out" || fail "capture said: $out"
[ ! -e spool ] || [ -z "$(ls -A spool)" ] || fail "samples of a bad trial were spooled"
echo "bad files reported, the rest evaluated"

#!/usr/bin/env bash
# Byte-identity of the default case: `gtab simulate` without a case file must write the
# timeseries.csv whose SHA-256 is recorded below (x86_64 Linux, this crate's FFT and libm).
# A change that alters it on purpose records the new hash here, with the reason in CHANGELOG.md.
# Usage: bash .ci/byte_identity.sh [PATH_TO_GTAB]   (default: target/debug/gtab)
set -euo pipefail
cd "$(dirname "$0")/.."
gtab=${1:-target/debug/gtab}
expected=cba2ff498e382faebac225fcac5f564976a554ee05c648ef3411587a064e16ba
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$gtab" simulate --out "$out/run" --json >/dev/null
got=$(sha256sum "$out/run/timeseries.csv" | cut -d' ' -f1)
if [ "$got" != "$expected" ]; then
  echo "default case: timeseries.csv has SHA-256 $got, expected $expected" >&2
  exit 1
fi
echo "default case: timeseries.csv byte-identical ($got)"

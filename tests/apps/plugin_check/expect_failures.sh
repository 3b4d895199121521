#!/usr/bin/env bash
# expect_failures.sh CHECKER LIBRARY CHECK...: the checker must exit with status 1 and report
# exactly the named checks as FAIL (every other check pass, warn or skip). Proves that
# manitrack-plugin-check finds the defects it claims to find.
set -uo pipefail
checker=$1 library=$2
shift 2
out=$("$checker" "$library" 2>&1)
rc=$?
echo "$out"
[ "$rc" -eq 1 ] || { echo "expect_failures: exit status $rc, expected 1" >&2; exit 1; }
failed=$(echo "$out" | sed -n 's/^  FAIL  \([a-z_]*\) .*/\1/p' | sort | tr '\n' ' ')
wanted=$(printf '%s\n' "$@" | sort | tr '\n' ' ')
[ "$failed" = "$wanted" ] || { echo "expect_failures: failed checks '$failed', expected '$wanted'" >&2; exit 1; }
echo "expect_failures: exactly these checks failed: $failed"

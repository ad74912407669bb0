# SPDX-License-Identifier: MIT
# Shared by the command-line test scripts (sourced): a scratch folder removed on exit, pass/fail
# counting, and the summary that sets the exit status.
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0; passes=0
ok() { echo "ok   $1"; passes=$((passes+1)); }
bad() { echo "FAIL $1"; fails=$((fails+1)); }
finish() { echo "$passes passed, $fails failed"; [ "$fails" -eq 0 ]; }

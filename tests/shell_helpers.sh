# SPDX-License-Identifier: BSD-3-Clause
# The checks the shell tests share; source it after setting tmp (a scratch folder). Counts in pass / fail.
pass=0 fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }
check() {  # check NAME CONDITION...: passes when the condition (a command) succeeds
  local name=$1
  shift
  if "$@"; then ok; else bad "$name"; fi
}
run() {  # run NAME CMD... (must exit 0; output in $tmp/log)
  local name=$1
  shift
  "$@" >"$tmp/log" 2>&1 || { bad "$name: exit $?"; sed 's/^/    /' "$tmp/log" | head -20; }
}
expect_error() {  # expect_error NAME TEXT CMD... (must exit 2 and say TEXT)
  local name=$1 text=$2
  shift 2
  "$@" >"$tmp/log" 2>&1
  local rc=$?
  if [ "$rc" -eq 2 ] && grep -qi -- "$text" "$tmp/log"; then ok; else
    bad "$name: exit $rc, expected 2 and '$text'"
    sed 's/^/    /' "$tmp/log" | head -20
  fi
}

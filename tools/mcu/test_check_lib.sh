#!/usr/bin/env bash
# Test of the MCU checks (tools/mcu/check_lib.py and the compile flags): a check that
# cannot fail proves nothing, so each case plants one violation in a copy of the real
# MCU library and asserts that the check rejects it, naming the culprit; the real
# library must pass. Run by `make mcu-test`.
#
# Usage: [MCU_OBJ="a.o b.o"] tools/mcu/test_check_lib.sh WORKDIR LIB OBJDIR BASE_BUDGET
#                                    PLUGIN_BUDGET PYTHON NM SIZE CC CFLAGS...
set -u
work=$1 lib=$2 objdir=$3 base=$4 plugin=$5 py=$6 nm=$7 size=$8 cc=$9
shift 9
cflags=("$@")
here=$(cd "$(dirname "$0")" && pwd)
check=("$py" "$here/check_lib.py" --nm "$nm" --size "$size")
rm -rf "$work" && mkdir -p "$work"
pass=0; fail=0
ok() { pass=$((pass+1)); echo "ok   $1"; }
bad() { fail=$((fail+1)); echo "FAIL $1"; sed 's/^/       /' "$work/out"; }

# expect_check NAME WANT(0|1) MUST_MENTION ARGS...: run the check on ARGS
expect_check() {
  local name=$1 want=$2 mention=$3; shift 3
  "${check[@]}" "$@" >"$work/out" 2>&1
  local rc=$?
  if [ "$want" -eq 0 ]; then
    if [ "$rc" -eq 0 ]; then ok "$name"; else bad "$name: the check rejected it (status $rc)"; fi
  elif [ "$rc" -eq 0 ]; then bad "$name: the check accepted it"
  elif ! grep -q "CHECK FAILED.*$mention" "$work/out"; then bad "$name: rejected without naming $mention"
  else ok "$name"; fi
}

# plant NAME SOURCE: a copy of the library with one more member compiled from SOURCE
plant() {
  printf '%s\n' "$2" >"$work/$1.c"
  if ! "$cc" "${cflags[@]}" -c "$work/$1.c" -o "$work/$1.o" 2>"$work/out"; then
    bad "$1: the planted object did not compile"; return 1
  fi
  cp "$lib" "$work/$1.a" && ${nm%nm}ar rcs "$work/$1.a" "$work/$1.o"
}

# the library's objects (the Makefile passes them in MCU_OBJ; default: all under OBJDIR)
read -r -a objs <<<"${MCU_OBJ:-}"
sizes=(--objdir "$objdir" --budget-base "$base" --budget-plugin "$plugin" "${objs[@]}")
expect_check "the real library passes" 0 "" --lib "$lib" "${sizes[@]}"

plant malloc '#include <stdlib.h>
void *ps_planted_alloc(unsigned n) { return malloc(n); }' &&
  expect_check "a planted malloc call is rejected" 1 "malloc" --lib "$work/malloc.a"

plant dmul 'double ps_planted_dmul(double a, double b) { return a * b; }' &&
  expect_check "a planted double multiply is rejected" 1 "__aeabi_dmul" --lib "$work/dmul.a"

plant tofloat 'float ps_planted_ratio(float a, double b) { return a / (float)b; }' &&
  expect_check "a planted double-to-float conversion is rejected" 1 "__aeabi_d2f" --lib "$work/tofloat.a"

plant printf '#include <stdio.h>
void ps_planted_print(int n) { printf("%d\n", n); }' &&
  expect_check "a planted printf is rejected" 1 "printf" --lib "$work/printf.a"

plant abort '#include <stdlib.h>
void ps_planted_abort(int bad) { if (bad) abort(); }' &&
  expect_check "a planted abort is rejected" 1 "abort" --lib "$work/abort.a"

plant missing 'extern const int ps_planted_class;
int ps_planted_use(void) { return ps_planted_class; }' &&
  expect_check "a reference to a plugin compiled out is rejected" 1 "ps_planted_class" --lib "$work/missing.a"

expect_check "a total .text over the budget is rejected" 1 "over the budget" \
  --lib "$lib" "${sizes[@]}" --budget-total 1000
expect_check "core .text over its budget is rejected" 1 "over the budget" \
  --lib "$lib" --objdir "$objdir" --budget-base 1000 --budget-plugin "$plugin" "${objs[@]}"
if ls "$objdir"/systems/*.o >/dev/null 2>&1; then
  expect_check "a plugin's .text over its budget is rejected" 1 "over the per-plugin budget" \
    --lib "$lib" --objdir "$objdir" --budget-base "$base" --budget-plugin 100 "${objs[@]}"
fi

# the goal check (make mcu-goal): over the goal fails, naming it; --goal-warn only warns;
# a goal that is met passes
expect_check "a goal configuration over the goal is rejected" 1 "over the goal" \
  --lib "$lib" "${sizes[@]}" --goal 1000 --goal-plugins "" --goal-check
expect_check "with --goal-warn a goal not met is only a warning" 0 "" \
  --lib "$lib" "${sizes[@]}" --goal 1000 --goal-plugins "" --goal-check --goal-warn
expect_check "a goal configuration under the goal passes" 0 "" \
  --lib "$lib" "${sizes[@]}" --goal 100000000 --goal-plugins "" --goal-check

plant sqrt '#include <math.h>
float ps_planted_root(float x) { return (float)sqrt(x); }' &&
  expect_check "a planted double sqrt (libm) is rejected" 1 "sqrt" --lib "$work/sqrt.a"

# the compiler layer: in the MCU flags an implicit float -> double promotion is an error
printf 'float ps_planted_scale(float x, double k) { return (float)(x * k); }\n' >"$work/promote.c"
if "$cc" "${cflags[@]}" -c "$work/promote.c" -o "$work/promote.o" >"$work/out" 2>&1; then
  bad "an implicit double promotion compiles"
elif grep -q "double-promotion" "$work/out"; then ok "an implicit double promotion does not compile"
else bad "an implicit double promotion failed to compile for another reason"; fi

echo "check_lib tests: $pass passed, $fail failed"
[ "$fail" -eq 0 ]

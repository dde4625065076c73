#!/usr/bin/env bash
# make install-test: installs libparticle into a scratch prefix and checks it as a user
# of the installed library would meet it:
#   1. the shared library's dynamic symbols are exactly the public API (nm -D): nothing
#      outside the names of include/particle/*.h, no ps__* internal, and every function
#      the headers declare is there; its SONAME is the one the Makefile promises
#   2. tests/install/consumer.c built with `pkg-config --cflags --libs libparticle`,
#      linked dynamically and statically, runs and meets its closed form
#   3. the same program built by CMake through find_package(libparticle), both ways
#   4. the README's "From C" program, compiled with the other ps_real than the library
#      (-DPS_FLOAT against a double library, or without it against a float one), gets
#      PS_ERR_ABI from ps_world_create and exits 1: no crash (and compiled right, exits 0)
# Usage: tests/install/run.sh OUTDIR MAKE CC "MAKE ARGS"
set -euo pipefail
mkdir -p "$1"; out=$(cd "$1" && pwd); make=$2; cc=$3; args=$4
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
rm -rf "$out"; mkdir -p "$out"
prefix=$out/prefix
# shellcheck disable=SC2086
$make -C "$root" install PREFIX="$prefix" $args >"$out/install.log" 2>&1 || { cat "$out/install.log"; exit 1; }
lib=$prefix/lib
fails=0
ok() { echo "install-test: ok: $*"; }
bad() { echo "install-test: FAILED: $*"; fails=$((fails + 1)); }

# 1. exported symbols
nm -D --defined-only "$lib/libparticle.so" | awk 'NF == 3 { print $3 }' | sort -u > "$out/exported"
grep -ohw 'ps_[a-z0-9_]*' "$prefix"/include/particle/*.h | sort -u > "$out/header_names"
# functions the headers declare (a line that starts with a type: the first ps_ name
# before "(" that is not a function pointer), less the static inline ones
grep -hE '^[a-z]' "$prefix"/include/particle/*.h | grep -v '^typedef' \
    | grep -oE '\bps_[a-z0-9_]+ *\(([^*]|$)' | grep -oE '^ps_[a-z0-9_]+' | sort -u > "$out/declared"
grep -ohE 'static inline [^(]*\bps_[a-z0-9_]+ *\(' "$prefix"/include/particle/*.h \
    | grep -oE 'ps_[a-z0-9_]+ *\($' | grep -oE '^ps_[a-z0-9_]+' | sort -u > "$out/inline"
comm -23 "$out/declared" "$out/inline" > "$out/declared_fns"
extra=$(comm -23 "$out/exported" "$out/header_names" | tr '\n' ' ')
internal=$(grep '^ps__' "$out/exported" | tr '\n' ' ' || true)
missing=$(comm -23 "$out/declared_fns" "$out/exported" | tr '\n' ' ')
[ -z "$extra" ] && ok "no exported symbol outside the public headers' names ($(wc -l < "$out/exported") exported)" \
    || bad "exported but not public: $extra"
[ -z "$internal" ] && ok "no ps__* internal exported" || bad "internals exported: $internal"
[ -z "$missing" ] && ok "every function the headers declare is exported" || bad "declared, not exported: $missing"
soname=$(readelf -d "$lib/libparticle.so" | sed -n 's/.*SONAME.*\[\(.*\)\]/\1/p')
[ -n "$soname" ] && [ -e "$lib/$soname" ] && ok "SONAME $soname" || bad "no SONAME link (SONAME '$soname')"

# 2. pkg-config
export PKG_CONFIG_PATH=$lib/pkgconfig
pc_cflags=$(pkg-config --cflags libparticle)
pc_static=$(pkg-config --static --libs-only-L --libs-only-l libparticle | sed 's/-lparticle\b//')
run() { # NAME BINARY: runs it, shows its output
  local name=$1 bin=$2
  if "$bin" > "$out/$name.log" 2>&1; then ok "$name: $(tail -1 "$out/$name.log")"; else bad "$name: $(cat "$out/$name.log")"; fi
}
needs() { readelf -d "$1" | grep -q "NEEDED.*\[$2\]"; }
# shellcheck disable=SC2086
$cc -std=c99 -Wall -Wextra -Wpedantic -Werror "$here/consumer.c" -o "$out/pc_shared" \
    $(pkg-config --cflags --libs libparticle) -lm -Wl,-rpath,"$lib"
needs "$out/pc_shared" "$soname" || bad "pc_shared does not need $soname"
run pc_shared "$out/pc_shared"
# shellcheck disable=SC2086
$cc -std=c99 -Wall -Wextra -Wpedantic -Werror "$here/consumer.c" -o "$out/pc_static" \
    $pc_cflags "$lib/libparticle.a" $pc_static
needs "$out/pc_static" "$soname" && bad "pc_static needs $soname"
run pc_static "$out/pc_static"

# 3. CMake
if cmake -S "$here" -B "$out/cmake" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_C_COMPILER="$cc" \
      -DCMAKE_BUILD_RPATH="$lib" > "$out/cmake.log" 2>&1 && cmake --build "$out/cmake" >> "$out/cmake.log" 2>&1; then
  needs "$out/cmake/consumer_shared" "$soname" || bad "cmake consumer_shared does not need $soname"
  needs "$out/cmake/consumer_static" "$soname" && bad "cmake consumer_static needs $soname"
  run cmake_shared "$out/cmake/consumer_shared"
  run cmake_static "$out/cmake/consumer_static"
else
  bad "cmake: $(cat "$out/cmake.log")"
fi

# 4. the README snippet against the library's precision and against the other one
sed -n '/^## From C/,/^```$/p' "$root/README.md" | sed -n '/^```c$/,/^```$/p' | sed '1d;$d' > "$out/readme.c"
grep -q 'ps_world_create' "$out/readme.c" || bad "no program in README's From C section"
other=-DPS_FLOAT; case "$pc_cflags" in *-DPS_FLOAT*) other=-UPS_FLOAT ;; esac
for link in shared static; do
  if [ $link = shared ]; then l="-L$lib -lparticle -Wl,-rpath,$lib"; else l="$lib/libparticle.a $pc_static"; fi
  # shellcheck disable=SC2086
  $cc -std=c99 -Wall -Wextra -Wpedantic -Werror "$out/readme.c" -o "$out/readme_$link" $pc_cflags $l -lm
  run "readme_$link" "$out/readme_$link"
  # shellcheck disable=SC2086
  $cc -std=c99 -Wall -Wextra -Wpedantic -Werror "$out/readme.c" -o "$out/readme_abi_$link" \
      $pc_cflags $other $l -lm
  set +e; "$out/readme_abi_$link" > "$out/readme_abi_$link.log" 2>&1; rc=$?; set -e
  if [ $rc = 1 ] && grep -q PS_ERR_ABI "$out/readme_abi_$link.log"; then
    ok "README program with $other against the installed library ($link): $(tail -1 "$out/readme_abi_$link.log")"
  else
    bad "README program with $other ($link): exit $rc: $(cat "$out/readme_abi_$link.log")"
  fi
done
[ $fails = 0 ] && echo "install-test: all checks passed" || { echo "install-test: $fails checks FAILED"; exit 1; }

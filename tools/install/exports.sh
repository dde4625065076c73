#!/bin/sh
# Writes the linker version script of libparticle.so: the global symbols that the
# objects define AND the public headers name (include/particle/*.h, plugin.h included
# when it is there), every other symbol local. So the ps__* internals and anything a
# source file forgot to make static stay out of the shared library's dynamic table.
# Usage: tools/install/exports.sh OUT.map NM HEADER... -- OBJECT...
set -eu
out=$1; nm=$2; shift 2
hdrs=""
while [ "$1" != "--" ]; do hdrs="$hdrs $1"; shift; done
shift
tmp=$out.tmp
# shellcheck disable=SC2086
grep -ohw 'ps_[a-z0-9_]*' $hdrs | grep -v '^ps__' | sort -u > "$tmp.names"
"$nm" -g --defined-only "$@" | awk 'NF == 3 { print $3 }' | sort -u > "$tmp.defined"
comm -12 "$tmp.names" "$tmp.defined" > "$tmp.syms"
if [ ! -s "$tmp.syms" ]; then echo "exports.sh: no public symbol found" >&2; exit 1; fi
{ echo "{"; echo "  global:"; sed 's/.*/    &;/' "$tmp.syms"; echo "  local: *;"; echo "};"; } > "$tmp"
rm -f "$tmp.names" "$tmp.defined" "$tmp.syms"
mv "$tmp" "$out"

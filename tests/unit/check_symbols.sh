#!/bin/sh
# check_symbols.sh LIBRARY TABLE INCLUDE_DIR: the symbol rules of the
# engine (symbols.txt).  Lists every violation; exit 1 if any.
set -eu
lib=$1 table=$2 inc=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
grep -ohw 'sp_[a-z0-9_]*' "$inc"/spflow/*.h | sort -u > "$tmp/public"
nm -A -g --defined-only "$lib" | awk 'NF >= 3 { n = split($1, a, ":"); print a[n - 1], $NF }' \
  > "$tmp/syms"
awk -v T="$table" -v P="$tmp/public" '
  BEGIN {
    while ((getline l < T) > 0) {
      if (l ~ /^#/ || l ~ /^[ \t]*$/) continue
      n = split(l, f, /[ \t]+/)
      known[f[1]] = 1
      pre[f[1]] = ""
      for (i = 2; i <= n; i++) pre[f[1]] = pre[f[1]] " " f[i]
    }
    while ((getline l < P) > 0) pub[l] = 1
  }
  {
    obj = $1; sym = $2
    if (sym ~ /^sp__/) {
      if (!(obj in known)) { print obj ": " sym ": the file has no entry in symbols.txt"; bad = 1; next }
      n = split(pre[obj], p, " "); ok = 0
      for (i = 1; i <= n; i++) {
        if (p[i] == "*") ok = 1
        else if (p[i] ~ /_$/) { if (index(sym, "sp__" p[i]) == 1) ok = 1 }
        else if (sym == "sp__" p[i]) ok = 1
      }
      if (!ok) { print obj ": " sym ": not named after its module (" pre[obj] " )"; bad = 1 }
    } else if (sym ~ /^sp_/) {
      if (!(sym in pub)) { print obj ": " sym ": public but not declared in include/spflow/"; bad = 1 }
    } else { print obj ": " sym ": exported without the sp_ prefix"; bad = 1 }
  }
  END {
    if (bad) exit 1
    print "symbols: every exported symbol follows the rules"
  }' "$tmp/syms"

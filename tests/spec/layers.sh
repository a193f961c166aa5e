#!/usr/bin/env bash
# The layers of engine/spec depend one way (engine/spec/table.h lists them):
# a file may include the spec headers of its own layer and those below,
# base.h, public and system headers -- nothing else.  (Simulation headers
# are out of reach anyway: engine/spec's include path does not hold them.)
set -euo pipefail
src="${1:?usage: layers.sh SOURCE_DIR}/engine"
layer_of() { # header or source -> layer number
  case "$1" in
  spec.h) echo 0 ;;
  table.h | field.c | table.c) echo 1 ;;
  ctx.h | ctx.c) echo 2 ;;
  ops.h | params.c) echo 3 ;;
  derived.h | derived.c) echo 4 ;;
  rules.h | rules.c) echo 5 ;;
  check.h | check.c) echo 6 ;;
  scan.h | scan.c) echo 7 ;;
  parse.c | json.c) echo 8 ;;
  *) echo "" ;;
  esac
}
bad=0
for f in "$src"/spec/*.[ch]; do
  name=$(basename "$f")
  own=$(layer_of "$name")
  if [ -z "$own" ]; then
    echo "engine/spec/$name: not in the layer list (tests/spec/layers.sh, table.h)"
    bad=1
    continue
  fi
  while read -r inc; do
    case "$inc" in
    base.h | spflow/*) continue ;;
    esac
    l=$(layer_of "$inc")
    if [ -z "$l" ]; then
      echo "engine/spec/$name includes \"$inc\", which is not a spec or base header"
      bad=1
    elif [ "$l" -gt "$own" ] || { [ "${name##*.}" = h ] && [ "$l" -ge "$own" ] && [ "$inc" != "$name" ]; }; then
      echo "engine/spec/$name (layer $own) includes $inc (layer $l): upward dependency"
      bad=1
    fi
  done < <(sed -n 's/^#include "\(.*\)"/\1/p' "$f")
done
for f in "$src"/base/*.[ch]; do
  # comm.h is base's own (the communicator, engine/base/comm.c)
  if sed -n 's/^#include "\(.*\)"/\1/p' "$f" | grep -qv '^base.h$\|^comm.h$\|^spflow/'; then
    echo "engine/base/$(basename "$f") includes an engine header other than base.h or comm.h"
    bad=1
  fi
done
[ $bad = 0 ] && echo "engine/spec and engine/base: includes follow the layers"
exit $bad

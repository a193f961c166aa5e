#!/usr/bin/env bash
# redocly lint of server/openapi.json (@redocly/cli pinned in tests/api/lint/,
# installed by `npm ci` into BUILD/openapi-lint on first use).  The document's
# $ref to the job schema (/api/v1/schema/job, served by the daemon) is pointed
# at `spflow schema`'s output for the lint.  Errors fail; warnings are printed.
#   tests/api/lint.sh SPFLOW BUILD_DIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
spflow="$1"
work="$2/openapi-lint"
mkdir -p "$work"
if ! cmp -s "$here/lint/package-lock.json" "$work/package-lock.json" || [ ! -d "$work/node_modules/@redocly/cli" ]; then
  cp "$here/lint/package.json" "$here/lint/package-lock.json" "$work/"
  (cd "$work" && npm ci --no-audit --no-fund --loglevel=error)
fi
mkdir -p "$work/doc/schema"
"$spflow" schema > "$work/doc/schema/job.json"
sed 's#"/api/v1/schema/job"#"schema/job.json"#' "$root/server/openapi.json" > "$work/doc/openapi.json"
cd "$work"
./node_modules/.bin/redocly lint doc/openapi.json --format=stylish

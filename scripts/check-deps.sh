#!/usr/bin/env bash
# Checks the crate dependency rules written in ARCHITECTURE.md (the table between the
# "dependency-rules" markers) against what `cargo tree` reports: every workspace crate may
# depend (normally, for builds or for tests) only on the workspace crates its row allows.
# Then the rooms inside dexlfd-imitation, by the same rule (scripts/check-rooms.py).
set -euo pipefail
cd "$(dirname "$0")/.."

rules=$(sed -n '/<!-- dependency-rules:start -->/,/<!-- dependency-rules:end -->/p' ARCHITECTURE.md \
  | grep '^| `' | sed 's/`//g')
[ -n "$rules" ] || { echo "check-deps: no dependency-rules table in ARCHITECTURE.md"; exit 1; }

status=0
while IFS='|' read -r _ crate allowed _; do
  crate=$(echo "$crate" | xargs)
  allowed=$(echo "$allowed" | tr ',' '\n' | xargs -n1 | grep -v '^—$' | sort -u || true)
  if ! tree=$(cargo tree -q -p "$crate" -e normal,build,dev --depth 1 --prefix none 2>&1); then
    echo "check-deps: cargo tree failed for $crate:"; echo "$tree"; exit 1
  fi
  actual=$(awk '{print $1}' <<<"$tree" | grep '^dexlfd' | grep -vx "$crate" | sort -u || true)
  for dep in $actual; do
    if ! grep -qx "$dep" <<<"$allowed"; then
      echo "check-deps: $crate depends on $dep, which ARCHITECTURE.md does not allow"
      status=1
    fi
  done
done <<<"$rules"
[ $status -eq 0 ] && echo "check-deps: crate dependencies follow ARCHITECTURE.md"
python3 scripts/check-rooms.py || status=1
exit $status

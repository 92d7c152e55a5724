#!/usr/bin/env bash
# Issue 32: a build right after a build compiles nothing (build.rs watches only files that
# exist, so a clone without .git/packed-refs is not rebuilt every time). Truth: cargo's own
# report of what it compiles.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked 2>/dev/null
second=$(cargo build --release --locked 2>&1)
if grep -q "Compiling" <<<"$second"; then
    echo "tests/rebuild.sh: the second build compiled again:" >&2
    echo "$second" >&2
    exit 1
fi
echo "tests/rebuild.sh: the second build compiled nothing"

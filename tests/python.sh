#!/usr/bin/env bash
# The Python package (issue 28) in a fresh virtual environment: `pip install ./python` (maturin
# from PyPI as the build backend, building the PyO3 extension against this checkout), SALib
# 1.6.0, pandas and pytest from PyPI, then python/tests (against SALib and the command line).
# Run from the repository root (CI: .ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=$(mktemp -d)
trap 'rm -rf "$VENV"' EXIT
python3 -m venv "$VENV"
"$VENV/bin/pip" install --quiet --disable-pip-version-check ./python "SALib==1.6.0" pandas pytest
cargo build --release --quiet --bin flexsa
FLEXSA_BIN="$PWD/target/release/flexsa" "$VENV/bin/python" -m pytest -q -p no:cacheprovider python/tests

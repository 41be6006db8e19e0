#!/usr/bin/env bash
# Create .venv (reusing system site packages where present) and install smarig into it.
# Usage: bash scripts/setup-env.sh [extra]   (extra: "test" for the test dependencies)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv --system-site-packages .venv
fi
spec="."
[ "${1:-}" = "test" ] && spec=".[test]"
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e "$spec"

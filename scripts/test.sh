#!/usr/bin/env bash
# Install everything the tests need (Python packages in .venv; as root via apt-get,
# when missing, the AVR toolchain and simavr) and run the whole test suite.
# Extra arguments go to pytest, e.g.  bash scripts/test.sh -m "not slow and not firmware"
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -f scripts/install-avr.sh ]; then
  bash scripts/install-avr.sh
fi
bash scripts/setup-env.sh test
# Two worker processes (one per core), whole files per worker so that a file's shared
# simulated runs are made once; SMARIG_TEST_JOBS=0 runs in this process alone.
exec .venv/bin/python -m pytest -n "${SMARIG_TEST_JOBS:-2}" --dist loadfile "$@"

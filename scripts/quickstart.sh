#!/usr/bin/env bash
# Quick start: install smarig and run the binary heating experiment on the simulated rig.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-env.sh
.venv/bin/smarig run binary --port sim:// --recipe configs/binary.yaml --out runs/quickstart-binary "$@"
if .venv/bin/smarig analyze --help >/dev/null 2>&1; then
  .venv/bin/smarig analyze runs/quickstart-binary
fi
echo "results are in runs/quickstart-binary/ (frames.csv, run.yaml, summary.json)"

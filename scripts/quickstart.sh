#!/usr/bin/env bash
# Quick start: install smarig and run the binary heating experiment on the simulated rig.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-env.sh
out="runs/quickstart-$(date -u +%Y%m%dT%H%M%SZ)-binary"
# the recipe's 90 s: the cooling tail is flat for 5 s after martensite finish (~59 s),
# so `smarig analyze` can place point f; `run` prints the headline figures itself
.venv/bin/smarig run binary --port sim:// --recipe configs/binary.yaml --out "$out" "$@"
if .venv/bin/smarig analyze --help >/dev/null 2>&1; then
  .venv/bin/smarig analyze "$out"
fi
echo "results are in $out/ (frames.csv, events.csv, run.yaml, summary.json)"

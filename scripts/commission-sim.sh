#!/usr/bin/env bash
# Regenerate configs/rigs/sim-sma.yaml, the rig fragment of the simulated SMA1 and SMA2
# (sim://, ambient 24 °C), by commissioning them exactly as a lab commissions its rig:
#   bash scripts/commission-sim.sh            (from the repository root)
# Its runs go to runs/commission-sim-sma/ (reused on a second call: pass --fresh to redo).
# Re-run it after the simulated wires are recalibrated (src/smarig/plant/params.py).
set -euo pipefail
cd "$(dirname "$0")/.."
SMARIG="${SMARIG:-.venv/bin/smarig}"
exec "$SMARIG" commission --port 'sim://' --recipe configs/prfc.yaml \
    --out configs/rigs/sim-sma.yaml --work runs/commission-sim-sma "$@"

"""Reader fuzz under the pty board: 10^6 frames mixed with garbage from a separate
process, read through pyserial and the Link. Prints exceptions (expected 0), frames
decoded, bad lines and the traced memory at half-way and at the end (flat).

    .venv/bin/python benchmarks/fuzz_pty.py [N]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "safety"))

from fuzzboard_run import fuzz_over_pty  # noqa: E402

if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    print(json.dumps(fuzz_over_pty(n, seed=1), indent=2))

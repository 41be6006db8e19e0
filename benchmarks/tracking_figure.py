"""docs/img/tracking.png: the tracker, the displacement PI and PRDFC on the same references.

    .venv/bin/python benchmarks/tracking_figure.py /tmp/tracking-floors docs/img/tracking.png

Reads the runs benchmarks/tracking_floors.py leaves in its --out directory
(``<reference>-tracking``, ``<reference>-pi`` and ``<reference>-prdfc``) and draws, per
reference, the reference, the measured displacements and their errors.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from smarig.record import read_run  # noqa: E402


def main() -> int:
    src, dst = Path(sys.argv[1]), Path(sys.argv[2])
    refs = [r for r in ("sine", "staircase", "triangle") if (src / f"{r}-tracking").exists()]
    fig, axes = plt.subplots(2, len(refs), figsize=(5.2 * len(refs), 6.4), squeeze=False,
                             sharex="col", gridspec_kw={"height_ratios": [2.2, 1]})
    for j, name in enumerate(refs):
        ax, ex = axes[0, j], axes[1, j]
        for tag, label, col in (("pi", "displacement PI (shipped gains)", "tab:orange"),
                                ("prdfc", "PRDFC (its shipped recipe's controller)", "tab:green"),
                                ("tracking", "model-based tracking (fitted model)", "tab:blue")):
            if not (src / f"{name}-{tag}").exists():
                continue
            run = read_run(src / f"{name}-{tag}")
            t, y, r = run.t, run.col("disp_mm"), np.nan_to_num(run.col("ref_mm"))
            if tag == "pi":
                ax.plot(t, r, color="k", lw=1.0, ls="--", label="reference")
            ls = ":" if tag == "prdfc" else "-"  # over the PI's line where they coincide
            ax.plot(t, y, color=col, lw=1.4 if tag == "prdfc" else 1.0, ls=ls, label=label)
            on = r > 0
            ex.plot(t[on], (y - r)[on], color=col, lw=0.8, ls=ls)
        ax.set_title(f"{name} on sim:// (SMA1)")
        ax.set_ylabel("displacement, mm")
        ex.set_ylabel("error, mm")
        ex.set_xlabel("time, s")
        ex.axhline(0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
        ex.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    dst.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(dst, dpi=110)
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

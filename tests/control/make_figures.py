"""Figures of docs/prfc.md and docs/prdfc.md from simulated runs (not a test).

    PYTHONPATH=src python tests/control/make_figures.py RUNS_DIR docs/img

RUNS_DIR holds the run directories named as in docs/prfc.md (prfc,
prdfc_step, displacement_step, ...); the tuning figure is computed here with
the in-process rig (true temperature and contraction).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from prfc_runs import long_holds  # noqa: E402

from smarig.record import read_run  # noqa: E402


def col(r, name):
    return np.asarray(r.col(name), dtype=float)


def prfc_figure(run_dir: Path, out: Path) -> None:
    r = read_run(run_dir)
    t = r.t
    fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for w, c in zip(r.wires, ("C0", "C1"), strict=True):
        ax[0].plot(t, col(r, f"{w}_r_ohm"), c, lw=0.7, label=f"{w} R (filtered)")
        ax[0].plot(t, col(r, f"{w}_r_ref_ohm"), c, ls="--", lw=1.2, label=f"{w} reference")
        ax[1].plot(t, col(r, f"{w}_duty_cmd"), c, lw=0.7, label=w)
    ax[0].set_ylabel("resistance, ohm")
    ax[0].legend(ncol=2, fontsize=8)
    ax[1].set_ylabel("duty, PWM counts")
    ax[1].set_yscale("symlog", linthresh=30)
    ax[1].legend(fontsize=8)
    d = col(r, "disp_mm")
    ax[2].plot(t, d, "k", lw=0.8, label="total displacement")
    held = np.zeros(len(t))
    for w in r.wires:
        st = np.asarray(r.col(f"{w}_state"))
        held += st == "holding"
    usable = np.where(held > 0, d, np.nan)
    ax[2].plot(t, usable, "C2", lw=1.5, label="while a wire is held (usable stroke above it)")
    ax[2].set_ylabel("displacement, mm")
    ax[2].set_xlabel("device time, s")
    ax[2].legend(fontsize=8)
    for e in r.events:
        if e["kind"] == "release":
            for a in ax:
                a.axvline(float(e["t_s"]), color="0.8", lw=0.5, zorder=0)
    fig.suptitle("PRFC on sim://, SMA1 + SMA2 (grey lines: releases)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def tuning_figure(override: list[str], out: Path) -> None:
    variants = {
        "tuned (configs/prfc.yaml)": [],
        "P only, Kp = 500": ["controller.hold.kp=500", "controller.hold.ki=0",
                             "controller.hold.ceiling_factor=0", "controller.hold.max_duty=255"],
        "Ki = 20000, no ceiling": ["controller.hold.ki=20000", "controller.hold.ceiling_factor=0",
                                   "controller.hold.max_duty=255"],
    }
    fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for (name, ov), c in zip(variants.items(), ("C0", "C3", "C1"), strict=True):
        tr, _ = long_holds([*override, *ov], cycles=1)
        a = tr.arrays()
        t = a["t"]
        ax[0].plot(t, a["contraction"][:, 0], c, label=name)
        ax[1].plot(t, a["temp"][:, 0], c)
        ax[2].plot(t, a["duty"][:, 0], c, lw=0.7)
    ax[0].set_ylabel("SMA1 contraction, mm (truth)")
    ax[0].legend(fontsize=8)
    ax[1].set_ylabel("SMA1 temperature, °C (truth)")
    ax[2].set_ylabel("SMA1 duty, counts")
    ax[2].set_xlabel("time, s (SMA1 heats at 2 s, is held 75 s, then released)")
    ax[0].set_xlim(0, 140)
    fig.suptitle("Resistance hold tuning on the in-process rig")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def prdfc_figure(runs: Path, kind: str, out: Path) -> None:
    p = read_run(runs / f"prdfc_{kind}")
    d = read_run(runs / f"displacement_{kind}")
    fig, ax = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    ax[0].plot(p.t, col(p, "ref_mm"), "k--", lw=1, label="reference")
    ax[0].plot(p.t, col(p, "disp_mm"), "C0", label="PRDFC")
    ax[0].plot(d.t, col(d, "disp_mm"), "C3", label="displacement PI (same duty)")
    ax[0].set_ylabel("displacement, mm")
    ax[0].legend(fontsize=8)
    for w, c in zip(p.wires, ("C0", "C2"), strict=True):
        ax[1].plot(p.t, col(p, f"{w}_duty_cmd"), c, lw=0.7, label=f"PRDFC {w}")
    ax[1].plot(d.t, col(d, f"{d.wires[0]}_duty_cmd"), "C3", lw=0.7, label="displacement PI (both)")
    ax[1].set_ylabel("duty, counts")
    ax[1].legend(fontsize=8)
    for w, c in zip(p.wires, ("C0", "C2"), strict=True):
        ax[2].plot(p.t, col(p, f"{w}_r_ohm"), c, lw=0.7, label=f"PRDFC {w} R")
        ax[2].plot(p.t, col(p, f"{w}_r_ref_ohm"), c, ls="--", lw=1.2)
    ax[2].set_ylabel("resistance, ohm")
    ax[2].set_xlabel("device time, s")
    ax[2].legend(fontsize=8)
    fig.suptitle(f"PRDFC against displacement PI, {kind} reference, sim://")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(runs: str, img: str, *override: str) -> None:
    runs_p, img_p = Path(runs), Path(img)
    img_p.mkdir(parents=True, exist_ok=True)
    prfc_figure(runs_p / "prfc", img_p / "prfc_run.png")
    tuning_figure(list(override), img_p / "prfc_hold_tuning.png")
    for kind in ("step", "ramp", "square"):
        prdfc_figure(runs_p, kind, img_p / f"prdfc_{kind}.png")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(f"usage: PYTHONPATH=src python {sys.argv[0]} RUNS_DIR IMG_DIR [KEY=VALUE ...]\n"
                 "RUNS_DIR holds the runs named as in docs/prfc.md (prfc, prdfc_step, ...)")
    main(*sys.argv[1:])

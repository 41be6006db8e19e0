"""Write a fitted wire as a preset file the simulated rig reads, with the fit's provenance.

The file is what :func:`smarig.plant.load_preset_file` reads: ``base: <preset>``
and every WireParams field (so the file does not depend on later changes to
the base preset's numbers). The provenance (smarig version, date, runs used,
residuals, each free parameter's value, standard error and status, warnings)
is a YAML mapping written as a comment block at the top, which the loader
ignores; :func:`read_provenance` parses it back.

Use it on the simulated rig as ``sim://?wires=file:WIRE.yaml`` or, in Python,
``Rig([load_preset_file(path)], rig_preset(base))``.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from smarig import __version__
from smarig.fit.core import FitResult
from smarig.fit.data import FitError
from smarig.plant import PRESETS, wire_to_dict

MARK = "# provenance:"


def _num(v: float) -> float | str:
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf") if not math.isnan(v) else "nan"


def provenance(
    result: FitResult, base_name: str | None, command: list[str] | None = None
) -> dict[str, Any]:
    """The provenance mapping of a fit (what :func:`write_preset` puts in the comment block)."""
    return {
        "smarig_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": command or [],
        "base": base_name,
        "runs": [
            {
                "path": r.source,
                "frames": r.n_frames,
                "rms_disp_mm": round(r.rms_disp_mm, 6),
                "rms_r_ohm": round(r.rms_r_ohm, 7) if math.isfinite(r.rms_r_ohm) else None,
                "noise_disp_mm": round(r.sigma_disp_mm, 6),
                "noise_r_ohm": round(r.sigma_r_ohm, 7),
                "disp_offset_mm": round(r.offset_mm, 6),
            }
            for r in result.runs
        ],
        "reduced_chi2": round(result.reduced_chi2, 4),
        "free": {
            e.name: {
                "value": e.value,
                "sigma": _num(e.sigma),
                "base": e.base,
                "status": "fixed (undetermined)"
                if e.fixed
                else ("at bound" if e.at_bound else ("ok" if e.determined else "undetermined")),
            }
            for e in result.estimates
        },
        "correlated": [[a, b, round(r, 4)] for a, b, r in result.correlations],
        "warnings": list(result.warnings),
        "elapsed_s": round(result.elapsed_s, 2),
    }


def write_preset(
    result: FitResult,
    path: str | Path,
    *,
    base_name: str | None = None,
    name: str | None = None,
    command: list[str] | None = None,
) -> Path:
    """Write ``result.wire`` to ``path`` (YAML) with the provenance comment block.

    Parameters
    ----------
    result : FitResult
    path : str or Path
    base_name : str, optional
        Preset the fit started from (written as ``base:`` when it is a known preset).
    name : str, optional
        Wire name in the file (default: the file's stem).
    command : list of str, optional
        Command line, for the provenance.
    """
    path = Path(path)
    wire = replace(result.wire, name=name or path.stem)
    prov = provenance(result, base_name, command)
    head = yaml.safe_dump({"provenance": prov}, sort_keys=False, allow_unicode=True, width=100)
    lines = ["# smarig fitted wire preset (smarig fit); load with smarig.plant.load_preset_file"]
    lines += ["# " + ln if ln else "#" for ln in head.rstrip("\n").split("\n")]
    body: dict[str, Any] = {}
    if base_name in PRESETS:
        body["base"] = base_name
    body.update(wire_to_dict(wire))
    text = "\n".join(lines) + "\n" + yaml.safe_dump(body, sort_keys=False, allow_unicode=True)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise FitError(f"{path}: cannot write the fitted preset: {exc}") from exc
    return path


def read_provenance(path: str | Path) -> dict[str, Any]:
    """Parse the provenance comment block of a fitted preset file (empty dict if none)."""
    text = Path(path).read_text(encoding="utf-8")
    block: list[str] = []
    inside = False
    for ln in text.splitlines():
        if ln.startswith(MARK):
            inside = True
        if inside:
            if not ln.startswith("#"):
                break
            block.append(ln[2:] if ln.startswith("# ") else ln[1:])
    if not block:
        return {}
    data = yaml.safe_load("\n".join(block)) or {}
    return dict(data.get("provenance") or {})

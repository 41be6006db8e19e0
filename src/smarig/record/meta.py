"""run.yaml read back as a typed record: the fields that analysis, reports, fits and the
run listing read (:meth:`smarig.record.RunWriter.write_meta` writes them)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from smarig.errors import AnalysisError


def _dict(v: object) -> dict[str, Any]:
    return dict(v) if isinstance(v, Mapping) else {}


def _opt_str(v: object) -> str | None:
    return None if v is None else str(v)


@dataclass(frozen=True)
class RunMeta:
    """What run.yaml says about a run.

    Attributes
    ----------
    mode : str or None
        Controller mode of the run (None when run.yaml has none).
    port : str or None
        Serial port or URL the run used.
    start_time : str or None
        Start of the run, UTC (ISO 8601).
    smarig_version : str or None
        Version of smarig that recorded the run.
    recipe_file : str or None
        The recipe file the run was started from.
    settle_s : float or None
        Idle time before the run, s (simulated ports), when run.yaml records it.
    hello : dict
        The device's hello reply (empty when none was recorded).
    recipe : dict
        The recipe as run, after includes and overrides (empty when none was recorded).
    raw : dict
        The whole of run.yaml.
    """

    mode: str | None = None
    port: str | None = None
    start_time: str | None = None
    smarig_version: str | None = None
    recipe_file: str | None = None
    settle_s: float | None = None
    hello: dict[str, Any] = field(default_factory=dict)
    recipe: dict[str, Any] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_dict(cls, meta: Mapping[str, Any] | None, where: str = "run.yaml") -> RunMeta:
        """The record of a loaded run.yaml mapping (anything else reads as an empty one).

        Raises
        ------
        AnalysisError
            ``settle_s`` is present but not a number.
        """
        m = _dict(meta)
        settle = m.get("settle_s")
        try:
            settle_s = None if settle is None else float(settle)
        except (TypeError, ValueError):
            raise AnalysisError(f"{where}: settle_s: expected a number, got {settle!r}") from None
        return cls(
            mode=_opt_str(m.get("mode")),
            port=_opt_str(m.get("port")),
            start_time=_opt_str(m.get("start_time")),
            smarig_version=_opt_str(m.get("smarig_version")),
            recipe_file=_opt_str(m.get("recipe_file")),
            settle_s=settle_s,
            hello=_dict(m.get("hello")),
            recipe=_dict(m.get("recipe")),
            raw=m,
        )

    @classmethod
    def read(cls, path: str | Path) -> RunMeta:
        """run.yaml of the run directory ``path`` (or that file itself); empty if missing.

        Raises
        ------
        AnalysisError
            The file is not YAML, or a field has the wrong type.
        """
        p = Path(path)
        if p.is_dir():
            p = p / "run.yaml"
        if not p.exists():
            return cls()
        try:
            data = yaml.safe_load(p.read_text(encoding="utf-8"))
        except yaml.YAMLError as exc:
            raise AnalysisError(f"{p}: not YAML: {exc}") from None
        except UnicodeDecodeError as exc:
            raise AnalysisError(f"{p}: damaged: not UTF-8 text at byte {exc.start}") from None
        return cls.from_dict(data, str(p))

    @property
    def rig(self) -> dict[str, Any]:
        """The recipe's ``rig`` section (empty when none)."""
        return _dict(self.recipe.get("rig"))

    @property
    def controller(self) -> dict[str, Any]:
        """The recipe's ``controller`` section (empty when none)."""
        return _dict(self.recipe.get("controller"))

    @property
    def filter(self) -> dict[str, Any]:
        """The recipe's ``filter`` section (empty when none)."""
        return _dict(self.recipe.get("filter"))

    @property
    def wires(self) -> list[dict[str, Any]]:
        """The recipe's ``rig.wires`` entries, in order."""
        return [w for w in self.rig.get("wires") or [] if isinstance(w, dict)]

    def wire(self, name: str | None) -> dict[str, Any]:
        """The recipe's entry of wire ``name`` (empty when the recipe has no such wire)."""
        for w in self.wires:
            if w.get("name") == name:
                return w
        return {}

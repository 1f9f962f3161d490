"""A session's time series, sampled for plots (the paper's Fig. 3 e–g) and reports."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

COLUMNS = ("t", "error_trans_m_s", "error_rot_rad_s", "confidence", "confidence_trans", "confidence_rot",
           "gain_trans", "gain_rot", "resample_rate", "force_n", "ee_x", "ee_y", "ee_z")


class Trace:
    """Rows of :data:`COLUMNS` plus posterior mass per object (one column per scene object)."""

    def __init__(self, objects: tuple[str, ...]) -> None:
        self.objects = tuple(objects)
        self._rows: list[tuple[float, ...]] = []
        self._mass: list[list[float]] = []

    def add(self, row: tuple[float, ...], mass: dict[str, float]) -> None:
        self._rows.append(row)
        self._mass.append([mass.get(name, 0.0) for name in self.objects])

    def __len__(self) -> int:
        return len(self._rows)

    def column(self, name: str) -> np.ndarray:
        """(T,) values of one column."""
        return np.array([row[COLUMNS.index(name)] for row in self._rows])

    @property
    def mass(self) -> np.ndarray:
        """(T, n_objects) posterior mass per object."""
        return np.array(self._mass).reshape(-1, len(self.objects))

    def save(self, path: str | Path) -> None:
        """Write as JSON: {"columns": [...], "objects": [...], "rows": [[...]], "mass": [[...]]}."""
        Path(path).write_text(json.dumps({"columns": COLUMNS, "objects": self.objects,
                                          "rows": [[round(v, 5) for v in row] for row in self._rows],
                                          "mass": [[round(v, 4) for v in m] for m in self._mass]}))

    @classmethod
    def load(cls, path: str | Path) -> "Trace":
        data = json.loads(Path(path).read_text())
        trace = cls(tuple(data["objects"]))
        trace._rows = [tuple(row) for row in data["rows"]]
        trace._mass = data["mass"]
        return trace

"""Laboratory friction data: a velocity-step run read from a tab-separated text file.

A file has a header row and one row per sample, columns (named as in the
bundled files of ``granfric/fitting/data/``, matched by their start, case
insensitive): ``Time(s)``, ``Displ(microns)`` (the load point), ``Friction``
(shear over normal stress) and optionally the normal stress in MPa.  Two real
runs are bundled (MIT licence, see ``granfric/fitting/data/README.md``):
``sepiolite`` and ``basalt``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from granfric.model.errors import GranfricError

__all__ = ["BUNDLED", "CITATION", "DataError", "VelocityStep", "bundled_path", "load_velocity_step"]

#: bundled name -> file in granfric/fitting/data/
BUNDLED = {
    "sepiolite": "velstep3_TR2_exp013_sepiolite.txt",
    "basalt": "velstep4_BRAVA_expb819_basalt.txt",
}
#: the source of the bundled files (from granfric/fitting/data/README.md)
CITATION = ("Giacomel, P., Faulkner, D. R., Lambert, V., and Allen, M. J., 2024, \"steadystate: A MATLAB-based "
            "routine for determining steady-state friction conditions in the framework of rate-and-state friction "
            "analysis\", Geosphere, doi:10.1130/GES02739.1; data from the repository pgiacomel/steadystate (branch "
            "Demo-velocity-stepping-tests), MIT licence, copyright 2024 Piercarlo Giacomel")
#: expected start of each column's header (lower case); the fourth column is optional
COLUMNS = ("time", "displ", "friction")
#: fewest samples a run may have
MIN_ROWS = 10


class DataError(GranfricError, ValueError):
    """A data file cannot be used: the message names the file, the line and the problem."""


@dataclass(frozen=True, eq=False)
class VelocityStep:
    """One laboratory run.

    Attributes
    ----------
    name : str
        The bundled name, or the file name.
    path : str
        The file read.
    t : ndarray
        Time since the first sample (s).
    t_start : float
        The file's time of the first sample (s).
    displacement : ndarray
        Load-point displacement since the first sample (um).
    friction : ndarray
        Friction coefficient mu (shear over normal stress, dimensionless).
    normal_stress : ndarray or None
        Normal stress (MPa), when the file has the column.
    source : str
        Where the data come from (the citation of a bundled file; else the path).
    """

    name: str
    path: str
    t: np.ndarray
    t_start: float
    displacement: np.ndarray
    friction: np.ndarray
    normal_stress: np.ndarray | None
    source: str

    def __len__(self) -> int:
        return int(self.t.size)


def bundled_path(name: str) -> Path:
    """The path of the bundled file ``name`` (``sepiolite`` or ``basalt``)."""
    return Path(str(resources.files("granfric.fitting") / "data" / BUNDLED[name]))


def _check_header(where: str, line: str) -> int:
    """The number of columns read (3 or 4), or :class:`DataError` naming the header's problem."""
    names = [c.strip() for c in line.rstrip("\r\n").split("\t")]
    if len(names) < 3 or len(names) > 4 or any(not n.lower().startswith(c) for n, c in zip(names, COLUMNS)):
        raise DataError(f"{where} line 1: columns {names!r}; need tab-separated Time(s), Displ(microns), "
                        "Friction and optionally the normal stress (MPa)")
    return len(names)


def _parse_rows(where: str, lines: list[str], ncol: int) -> np.ndarray:
    """The numbers of the data rows (line numbers from 2), refusing a short, non-numeric or non-finite row."""
    out = np.empty((len(lines), ncol))
    n = 0
    for i, line in enumerate(lines, start=2):
        if not line.strip():
            continue
        cells = line.rstrip("\r\n").split("\t")
        if len(cells) != ncol:
            raise DataError(f"{where} line {i}: {len(cells)} columns, the header has {ncol}")
        try:
            row = [float(c) for c in cells]
        except ValueError:
            raise DataError(f"{where} line {i}: not a number in {line.strip()!r}") from None
        if not all(math.isfinite(x) for x in row):
            raise DataError(f"{where} line {i}: a value is not finite (NaN or inf) in {line.strip()!r}")
        out[n] = row
        n += 1
    return out[:n]


def _check_time(where: str, t: np.ndarray, line_of: np.ndarray) -> None:
    if t.size < MIN_ROWS:
        raise DataError(f"{where}: {t.size} data rows, need at least {MIN_ROWS}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(f"{where} line {int(line_of[i])}: time {float(t[i])!r} s does not increase "
                        f"(the row before has {float(t[i - 1])!r} s)")


def load_velocity_step(name_or_path: str | Path) -> VelocityStep:
    """Read a velocity-step run: a bundled name (``sepiolite``, ``basalt``) or a tab-separated file.

    Raises
    ------
    DataError
        A missing file, misnamed or missing columns, a row that is short, not numeric or not finite,
        fewer than :data:`MIN_ROWS` rows, or a time that does not increase (names the file and the line).
    """
    key = str(name_or_path)
    path = bundled_path(key) if key in BUNDLED else Path(key)
    where = f"data file {str(path)!r}"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        names = ", ".join(BUNDLED)
        raise DataError(f"{where}: cannot read it ({type(exc).__name__}); bundled runs: {names}") from None
    if not lines:
        raise DataError(f"{where} line 1: the file is empty")
    ncol = _check_header(where, lines[0])
    rows = _parse_rows(where, lines[1:], ncol)
    line_of = np.array([i for i, ln in enumerate(lines[1:], start=2) if ln.strip()])
    _check_time(where, rows[:, 0], line_of)
    source = CITATION if key in BUNDLED else str(path)
    return VelocityStep(name=key if key in BUNDLED else path.name, path=str(path), t=rows[:, 0] - rows[0, 0],
                        t_start=float(rows[0, 0]), displacement=rows[:, 1] - rows[0, 1], friction=rows[:, 2],
                        normal_stress=rows[:, 3] if ncol == 4 else None, source=source)

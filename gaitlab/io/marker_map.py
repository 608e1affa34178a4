"""Marker maps read from disk: the TOML file and its ``[static]`` calibration trial.

The parsing and the CAST calibration are pure (:func:`gaitlab.markersets.marker_map`,
:func:`gaitlab.markersets.static_calibration`); this module does the file I/O at the edge: it reads the TOML, reads
the static trial a ``[static]`` table names (:func:`gaitlab.io.read.read_trial`, relative to the map's folder) and
hands both to them.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from gaitlab import markersets
from gaitlab.errors import InputError
from gaitlab.io.read import read_trial
from gaitlab.markersets import MarkerSet


def read_marker_map(path: str | Path) -> MarkerSet:
    """Read a marker map (TOML): which labels play which anatomical role.

    Example::

        name = "my-lab"
        [sides]                  # what {s} stands for
        left = "L"
        right = "R"
        [roles]
        asis = "{s}ASIS"
        psis = "{s}PSIS"         # or: sacrum = "SACR"
        knee_lateral = "{s}LE"
        knee_medial = "{s}ME"    # optional; knee centre = midpoint of the two
        ankle_lateral = "{s}LM"
        ankle_medial = "{s}MM"
        heel = "{s}CA"
        toe = ["{s}FM1", "{s}FM5"]   # a list is averaged
        trunk = "C7"             # optional
        [hip]
        regression = "harrington"    # or "davis" with leg_length = {left = 0.9, right = 0.9} (m)
        [static]                 # optional: thigh / shank clusters carrying a static trial's landmarks (CAST)
        file = "static.c3d"      # relative to this file
        thigh = ["{s}TH1", "{s}TH2", "{s}TH3"]
        shank = ["{s}TB1", "{s}TB2", "{s}TB3"]

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    MarkerSet
        The set, with its static calibration when the map has a ``[static]`` table.

    Raises
    ------
    InputError
        Unreadable TOML, an unknown role, a required role missing, a bad regression or leg length, a bad
        ``[static]`` table or static trial (:func:`gaitlab.markersets.static_calibration`).
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(p, "marker map not found; expected a TOML file", field="--marker-map") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(p, f"not valid TOML ({exc}); expected a marker map", field="--marker-map") from None
    static = None
    if "static" in data:
        markersets.check_static_table(data["static"], p)
        f = Path(data["static"]["file"])
        static = read_trial(f if f.is_absolute() else p.parent / f).markers
    return markersets.marker_map(data, p, static)


def load_marker_map(marker_map: str | Path | MarkerSet | None) -> MarkerSet | None:
    """A stage's ``marker_map`` argument as a :class:`MarkerSet`: a TOML path is read (:func:`read_marker_map`), a
    set is returned as is, ``None`` stays ``None``.

    Parameters
    ----------
    marker_map : str, Path, MarkerSet or None
        The marker map (file or set).
    """
    if marker_map is None or isinstance(marker_map, MarkerSet):
        return marker_map
    return read_marker_map(marker_map)

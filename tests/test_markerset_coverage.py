"""gaitlab.markersets: of a role's alternatives the file names, the one seen on the most frames is used."""

from __future__ import annotations

import numpy as np

from gaitlab import markersets as ms

IOR = ["LASIS", "RASIS", "LPSIS", "RPSIS", "LLE", "LME", "LLM", "LMM", "LCA", "LIMH", "LVMH", "LIIT",
       "RLE", "RME", "RLM", "RMM", "RCA", "RIMH", "RVMH", "RIIT"]


def _markers(n: int = 20) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1)
    return {k: rng.normal(size=(n, 3)) for k in IOR}


def test_all_seen_keeps_the_first_alternative():
    """Every alternative seen on every frame: the first (IMH + VMH mean) wins, as detection by name gives."""
    m = _markers()
    out, det = ms.canonical_markers(m, "ior")
    assert det.used["right toe"] == ("RIMH", "RVMH")
    assert np.allclose(out["RTOE"], 0.5 * (m["RIMH"] + m["RVMH"]))


def test_alternative_seen_on_more_frames_wins():
    """Right IMH missing on 12 of 20 frames (motonms Walking1: IMH + VMH seen together on 41 of 288): VMH alone,
    seen on all 20, wins (on its tie with RIIT it is listed first); with VMH also missing on 5, RIIT (all 20)."""
    m = _markers()
    m["RIMH"][:12] = np.nan
    _, det = ms.canonical_markers(m, "ior")
    assert det.used["right toe"] == ("RVMH",)  # 20 frames, before RIIT (20) in the table
    m["RVMH"][:5] = np.nan
    out, det = ms.canonical_markers(m, "ior")
    assert det.used["right toe"] == ("RIIT",)  # 20 frames > VMH 15 > IMH + VMH 8
    assert np.array_equal(out["RTOE"], m["RIIT"])
    assert det.used["left toe"] == ("LIMH", "LVMH")  # the left leg is untouched
    assert "right toe = RIIT" in det.note()


def test_lateral_medial_pair_kept_on_a_tie():
    """The knee's lateral + medial pair and the lateral marker alone seen on the same frames: the pair."""
    m = _markers()
    m["RLE"][3:6] = np.nan
    m["RME"][3:6] = np.nan
    out, det = ms.canonical_markers(m, "ior")
    assert det.used["right knee"] == ("RLE", "RME") and "RKNE_2" in out

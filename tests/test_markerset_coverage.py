"""gaitlab.markersets: of a role's alternatives the file names, the richest seen on every usable frame is used
(else the one seen on most of them), and a role that does not get its first alternative says why."""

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


def test_medial_gap_one_side_reported_not_silent():
    """Review 2 #1, the reviewer's case (ior, 200 frames, RME unseen on 1 frame, RMM on 2, no gap fill): the pair
    no longer covers the frames every role is seen on, so the right side uses the lateral marker, and the
    detection says so, naming the medial marker and its unseen frames; the left side keeps its midpoints."""
    m = _markers(200)
    m["RME"][100] = np.nan
    m["RMM"][50:52] = np.nan
    out, det = ms.canonical_markers(m, "ior")
    assert det.used["right knee"] == ("RLE",) and det.used["right ankle"] == ("RLM",)
    assert det.used["left knee"] == ("LLE", "LME") and "LKNE_2" in out
    why = "\n".join(det.choices)
    assert "right knee = RLE, not RLE + RME: RME unseen on 1 of the frames 0-200" in why
    assert "right ankle = RLM, not RLM + RMM: RMM unseen on 2 of the frames 0-200" in why
    assert not any(c.startswith("left") for c in det.choices)


def test_medial_gap_closed_by_the_route_fill_keeps_the_midpoint():
    """The same gaps after the kinematics route's <= MAX_GAP_S fill: both sides keep lateral + medial."""
    from gaitlab.kinematics import MAX_GAP_S
    from gaitlab.signal import fill_gaps

    m = _markers(200)
    m["RME"][100] = np.nan
    m["RMM"][50:52] = np.nan
    filled = {k: fill_gaps(v, int(round(MAX_GAP_S * 100.0)), k)[0] for k, v in m.items()}
    out, det = ms.canonical_markers(filled, "ior")
    assert det.used["right knee"] == ("RLE", "RME") and det.used["right ankle"] == ("RLM", "RMM")
    assert "RKNE_2" in out and "RANK_2" in out and det.choices == ()


def test_medial_gap_outside_the_usable_frames_keeps_the_midpoint():
    """RME unseen on frames 0-30 where the left ASIS is unseen too (no frame there is analysed): the right knee
    keeps RLE + RME (before review 2 #1: RLE alone for the whole trial, seen on 200 frames against 170)."""
    m = _markers(200)
    m["LASIS"][:30] = np.nan
    m["RME"][:25] = np.nan
    out, det = ms.canonical_markers(m, "ior")
    assert det.used["right knee"] == ("RLE", "RME")
    assert np.allclose(out["RKNE_2"], m["RME"], equal_nan=True)
    assert det.choices == ()


def test_medial_gap_inside_the_usable_frames_uses_lateral_for_the_whole_trial():
    """RMM unseen on frames 80-120 (longer than the fill): the right ankle is RLM on every frame (a centre that
    does not jump between constructions), and the choice names the gap's length."""
    m = _markers(200)
    m["RMM"][80:120] = np.nan
    out, det = ms.canonical_markers(m, "ior")
    assert det.used["right ankle"] == ("RLM",) and "RANK_2" not in out
    assert np.array_equal(out["RANK"], m["RLM"])
    assert det.choices == ("right ankle = RLM, not RLM + RMM: RMM unseen on 40 of the frames 0-200 where every "
                           "role is seen (after the gap fill); RLM is seen on all of them",)

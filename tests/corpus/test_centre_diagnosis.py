"""gaitlab.corpus.centre_diagnosis on the two corpus trials whose joint centres miss issue 13 §3's bar.

Reference data: the shared corpus (skipped when absent). The numbers asserted are the measurements quoted in
tests/corpus/known_misses.py and docs/corpus.md; tolerances are the text's rounding (0.1 mm, 0.1 deg).
"""

from __future__ import annotations

import re

from gaitlab import corpus
from gaitlab.stages import id as id_stage


def _diagnosis(shared, tmp_path, name: str, missed: list[str]) -> dict[str, str]:
    path = shared("corpus", name)
    res = id_stage.run(path, tmp_path / "id", figures=False, centres=True,  # centres need no mass
                       mass=corpus.ASSUMED_MASS_KG)
    return corpus.centre_diagnosis(path, tmp_path / "id", str(res.get("marker_set") or ""), missed)


def test_cgm24_ankle_centres_are_rotated_chord_centres(shared, tmp_path):
    """pyCGM2 CGM 2.4: the file's LTIO / RTIO are 43.0 mm from ANK, as the chord's, but at 99.0 / 103.4 deg from
    the knee centre (the chord: 90); the model's, rotated by the file's AnkleAbAdd, sit there too (within the
    text's 0.1 deg rounding)."""
    why = _diagnosis(shared, tmp_path, "pyc3dserver__pyCGM2_lower_limb_CGM24_Walking01.c3d",
                     ["left ankle", "right ankle"])
    for side, lab_angle in (("left", 99.0), ("right", 103.4)):
        angles = [float(a) for a in re.findall(r"marker (\d+\.\d)°", why[f"{side} ankle"])]
        dists = [float(d) for d in re.findall(r"is (\d+\.\d) mm \(SD", why[f"{side} ankle"])]
        assert angles[0] == lab_angle and abs(angles[1] - lab_angle) <= 0.1 + 1e-9 and dists == [43.0, 43.0]


def test_opensim_lab_hips_sit_below_harrington(shared, tmp_path):
    """OpenSim walking5: the lab's hip centres are fixed in the pelvis frame (vertical SD 0.0 mm) at -111 / -113
    mm up, the model's Harrington centres at -70 mm; the trial's SCoRE centre is 30 / 35 mm from the lab's."""
    why = _diagnosis(shared, tmp_path, "opensim__walking5.c3d", ["left hip", "right hip"])
    assert "lab's centre is at -45.2 / -110.8 / +99.1 (SD +2.9 / +0.0 / +1.9)" in why["left hip"]
    assert "lab's centre is at -39.4 / -112.6 / +88.9" in why["right hip"]
    assert "the model's at -54.8 / -70.3 / +72.7" in why["left hip"]
    for side, d in (("left", 30.2), ("right", 35.0)):
        assert f"{d} mm from the lab's" in why[f"{side} hip"]

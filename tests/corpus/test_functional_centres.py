"""The functional knee / ankle centres docs/corpus.md quotes as measured and not adopted (review 2 #14).

Reference data: the shared corpus (skipped when absent), opensim walking5 / test_walking (thigh / shank triads
TH1-3 / TB1-3, foot CAL / MT1 / MT2, the lab's KJC / AJC).  SARA (gaitlab.calibration.functional_centre, hinge on)
between thigh and shank (knee) and shank and foot (ankle), each cluster's reference configuration its first full
frame; distance to the lab's centre in the lab's x-z plane (the walking plane), median over the frames.  Measured
2026-12-17, quoted in docs/corpus.md: knee 12.4 / 21.1 and 11.8 / 23.5 mm, ankle 14.8 / 22.4 and 12.0 / 26.5 mm
(L / R, walking5 and test_walking).  Tolerance 0.1 mm (the quoted rounding).
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab import calibration as cal
from gaitlab.io.read import read_trial

MEASURED_MM = {  # (trial, side, joint) -> sagittal median distance to the lab's centre, mm
    ("opensim__walking5.c3d", "L", "knee"): 12.4, ("opensim__walking5.c3d", "R", "knee"): 21.1,
    ("opensim__walking5.c3d", "L", "ankle"): 14.8, ("opensim__walking5.c3d", "R", "ankle"): 22.4,
    ("opensim__test_walking.c3d", "L", "knee"): 11.8, ("opensim__test_walking.c3d", "R", "knee"): 23.5,
    ("opensim__test_walking.c3d", "L", "ankle"): 12.0, ("opensim__test_walking.c3d", "R", "ankle"): 26.5,
}
SEGMENTS = {"knee": (("TH1", "TH2", "TH3"), ("TB1", "TB2", "TB3"), "KJC"),
            "ankle": (("TB1", "TB2", "TB3"), ("CAL", "MT1", "MT2"), "AJC")}


@pytest.mark.parametrize("name", ["opensim__walking5.c3d", "opensim__test_walking.c3d"])
def test_sara_knee_and_ankle_distances_quoted_in_the_docs(shared, name):
    m = read_trial(shared("corpus", name)).markers
    for (trial, side, joint), want in MEASURED_MM.items():
        if trial != name:
            continue
        seg1, seg2, lab = SEGMENTS[joint]
        c1 = np.stack([m[side + x] for x in seg1], axis=1)
        c2 = np.stack([m[side + x] for x in seg2], axis=1)
        centre, _, _, _ = cal.functional_centre(cal.reference_configuration(c1), c1, cal.reference_configuration(c2),
                                                c2, hinge=True)
        d = np.linalg.norm((centre - m[side + lab])[:, [0, 2]], axis=1)
        assert float(np.nanmedian(d)) * 1e3 == pytest.approx(want, abs=0.1), (name, side, joint)

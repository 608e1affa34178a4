"""Corpus trials known to miss one of issue 13's bars, each with the reason measured in that trial.

Filled from the corpus run of 2026-12-17 00:35 UTC (out/corpus/results.json, each row's ``miss_reasons``, plus
the measurements quoted); the bars themselves are never loosened.  :func:`corpus_asserts.assert_bars` fails
when a trial misses a bar without being listed here and when a listed trial meets the bar again (so the list
follows the code).
"""

from __future__ import annotations

_REFUSED = ("no marker set is complete for a leg: phases (like id) refuses the trial, so no FF / MDF (the ankle "
            "angle needs an ankle centre)")

KNOWN: dict[str, dict[str, str]] = {
    # §3: joint-centre median <= 5 mm on every trial with the lab's virtual points (36 of 38 meet it)
    "centre": {
        "opensim__test_walking.c3d": "hips, as walking5 (the same subject and session: the lab's LHJC - RHJC "
                                     "distance is 188.19 mm in both): gaitlab's Harrington 2007 centre 42 / 44 mm "
                                     "(L / R median) above the lab's; knees and ankles within 5 mm",
        "opensim__walking5.c3d": "hips: the lab's LHJC / RHJC are fixed in the pelvis frame of the regressions (SD of "
                                 "the vertical 0.0 mm) at anterior / up / lateral -45 / -111 / +99 mm (L) and "
                                 "-39 / -113 / +89 mm (R): L / R asymmetric by 10 mm laterally, so placed by a "
                                 "subject calibration, not by a pelvic-width regression (Harrington 2007, gaitlab's "
                                 "by construction for a set with ASIS / PSIS and no documented model — the file "
                                 "names FULLBODY_2009, Nexus 1.8.2 — gives -55 / -70 / +73 mm, 42 / 45 mm above; "
                                 "Davis 1991 with Plug-in Gait's angles and the ASIS - medial malleolus leg length "
                                 "-47 / -97 / +56 mm, still 14 / 17 mm off); the trial's own functional centre "
                                 "(SCoRE on the thigh clusters) is 31 / 35 mm from the lab's too (corpus "
                                 "miss_reasons); knees and ankles within 5 mm",
    },
    # §4: 204 of 210 joint-sides within the bars (97 %); the trials with a side outside
    "moment": {
        "biomechzoo__HC055A34.c3d": "left / right hip: the ceiling misses the bar too (plate wrench about LFEP r "
                                    "0.91 RMS 0.30, about RFEP r 0.51 RMS 0.24 N·m/kg): the lab's hip moment is not "
                                    "the sagittal plate-wrench moment — a 90° turn: the pelvis heading (LASI - RASI) "
                                    "turns 25° / 39° during the left / right plate contact",
        "moissenet__walkNorm_NP1012a07.c3d": "right hip / knee / ankle: Plug-in Gait's RGroundReactionForce is on "
                                             "in 2 runs (22 frames at 0.96-1.10 s, 6-11 N/kg, while the right foot "
                                             "swings and the left stands on plate 3; then 86 frames on plate 0) "
                                             "where the plates give the right foot 1 contact; in mid-stance gaitlab "
                                             "is 0.03 / 0.05 / 0.11 N·m/kg (ankle / knee / hip) from PiG",
        "moissenet__walkNorm_NP1013a06.c3d": "left ankle RMS 0.14 N·m/kg: the ceiling misses too (plate wrench "
                                             "about LTIO RMS 0.22) and plate 2 is hit by both feet (right foot "
                                             "2.460-2.647 s during the left contact 1.960-2.673 s)",
    },
    # §5: a full stance for every foot with a clean plate stance (the MOtoNMS Walking1 / 3 / 5 feet pass
    # since the toe is the alternative seen on the most frames)
    "stance": {
        "kgc__DM_ngait_og1.c3d": _REFUSED + " (closest set 'nih-kgc': pelvis, thigh / shank clusters, patella and "
                                            "foot markers but no epicondyle or malleolus marker in any frame; the "
                                            "subject's static trial DM_staticfor1.c3d is in AnyBody/knee-grand-"
                                            "challenge-4th (TKA_AnyMoCap_MultiTrials/Subjects/gc6/Trials), not in the "
                                            "shared data; with it a marker map's [static] table rebuilds them, CAST)",
        "kgc__jw_ngait_og3.c3d": _REFUSED + " (closest set 'nih-kgc', as og1; no static trial of subject jw is listed "
                                            "in the stored index of that repository)",
        "ktk__BTS.c3d": _REFUSED + " (closest set 'bts': no lateral malleolus marker; labels l / r knee 1, LATT / "
                                   "RATT, SCL1-2 / SCR1-2, bar 1 / 2, heel, met; no published rule places the ankle "
                                   "centre from these alone)",
        "pyc3dserver__Walking_Hybrid_1_1.c3d": _REFUSED + " (closest set 'cluster-hybrid': thigh / shank clusters "
                                                          "L_THIGH_1-4 / L_SHANK_1-4 only, no knee or ankle landmark; "
                                                          "the static trials Standing_Hybrid_1.c3d / _2.c3d of c3d.org "
                                                          "sample 26 are not in the shared data)",
        "pyc3dserver__Walking_Hybrid_1_3.c3d": _REFUSED + " (as Walking_Hybrid_1_1)",
        "pyc3dserver__Walking_Hybrid_1_5.c3d": _REFUSED + " (as Walking_Hybrid_1_1)",
    },
    # §5: marker events: 235 of 235 plate events found within 60 ms, none false in stance (run of 02:22 UTC)
    "event": {
    },
}

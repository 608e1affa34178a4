"""The acceleration of gravity gaitlab computes with: one value for every module (inverse dynamics, body weight,
margins of stability, admittance control)."""

from __future__ import annotations

#: Acceleration of gravity, m/s² (along lab -Z).  9.81, not standard gravity 9.80665 (CGPM 1901): the reference
#: codes and papers gaitlab reproduces use 9.81 — leg2d.m (GaitAnalysisToolKit,
#: ``gaitanalysis/octave/2d_inverse_dynamics/leg2d.m``: ``g = 9.81; % acceleration of gravity``), against which
#: the sagittal inverse dynamics is checked, and the stability paper (seed 003, §II.E.2, under eq. 3: g = 9.81
#: m/s² in the extrapolated centre of mass).  The difference (0.035 %) is below every tolerance gaitlab checks.
GRAVITY = 9.81

__all__ = ["GRAVITY"]

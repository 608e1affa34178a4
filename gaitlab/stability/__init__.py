"""Gait stability (stability paper, seed 003, §II.E): state-space reconstruction, Lyapunov exponents,
margins of stability and statistics.

Modules
-------
embedding
    Delay embedding, AMI delay (first minimum), FNN dimension (Kennel 1992), exact neighbour search.
lyapunov
    Rosenstein divergence curve (identical to ``nolds.lyap_r``, cKDTree-based), λ_S / λ_L per window.
signals
    CoM from the four pelvis markers, velocities, heel strikes, whole-window time normalisation.
mos
    Extrapolated CoM and margins of stability per step (Hof 2005).
stats
    Wilcoxon rank-sum with rank-biserial effect size; stride-time DFA and sample entropy.
"""

from gaitlab.stability.embedding import ami_delay, delay_embed, fnn_dimension, nearest_neighbours
from gaitlab.stability.lyapunov import LyapunovResult, divergence_curve, fit_slope, lyapunov_windows
from gaitlab.stability.mos import margins_of_stability, xcom
from gaitlab.stability.stats import rank_sum, stride_variability

__all__ = [
    "LyapunovResult", "ami_delay", "delay_embed", "divergence_curve", "fit_slope", "fnn_dimension",
    "lyapunov_windows", "margins_of_stability", "nearest_neighbours", "rank_sum", "stride_variability", "xcom",
]

"""Maximum Lyapunov exponents by Rosenstein's method, fast and identical to ``nolds.lyap_r``.

Rosenstein, Collins & De Luca 1993 (Physica D 65, 117): embed the series, pair every
point with its nearest neighbour at a temporal separation larger than ``min_tsep``,
follow each pair for ``trajectory_len`` samples and average ``ln d_j(k)`` over the pairs;
the exponent is the slope of that divergence curve.

The divergence curve is the one ``nolds.lyap_r`` computes (nolds 0.6, ``measures.py``):

* embedding ``Y[i] = [x[i], x[i + lag], ...]`` (``m`` points);
* queries and candidate neighbours are the first ``ntraj = m - trajectory_len + 1``
  points (so that every pair can be followed ``trajectory_len - 1`` steps);
* neighbour of ``i``: ``argmin_j`` of the Euclidean distance over ``|i - j| > min_tsep``,
  ties to the smallest ``j``;
* ``curve[k] = mean(ln d(i + k, j_i + k))`` over the pairs with non-zero distance
  (``-inf`` when all are zero).

nolds builds the full ``m x m`` distance matrix (15 000 samples: 1.8 GB per copy); here the
neighbours come from :func:`gaitlab.stability.embedding.nearest_neighbours` (``cKDTree``,
exact, same tie rule) and the distances along the trajectories are computed with the same
floating-point expression, so the curve agrees with nolds to the last bit in practice
(the tests require ``<= 1e-9``).

Gait convention (stability paper, seed 003, §II.E.1): the series is time-normalised to
``S`` samples per stride (100), pairs are followed for 10 strides, and
``lambda_S`` / ``lambda_L`` are least-squares slopes over 0–1 and 4–10 strides in
``<ln d>`` per stride.  The 0–1 fit starts at ``k = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gaitlab.errors import InputError
from gaitlab.stability.embedding import delay_embed, nearest_neighbours

#: Stability paper (Karakasis, Salati, Artemiadis; seed 003) §II.E.1: samples per stride after time normalisation.
PAPER_SAMPLES_PER_STRIDE = 100
#: Same section: strides per analysed window.
PAPER_STRIDES = 150
#: Same section: overlapping windows per trial (150 strides out of 175).
PAPER_WINDOWS = 25
#: Same section: strides over which neighbour pairs are followed.
PAPER_FOLLOW_STRIDES = 10
#: Same section: short-term fit region, strides.
PAPER_FIT_SHORT = (0.0, 1.0)
#: Same section: long-term fit region, strides.
PAPER_FIT_LONG = (4.0, 10.0)


def min_length(dim: int, delay: int, min_tsep: int, trajectory_len: int) -> int:
    """Fewest samples for which every point has an admissible neighbour (as ``nolds.lyap_r_len``)."""
    return (dim - 1) * delay + 1 + trajectory_len - 1 + 2 * min_tsep + 1


def divergence_curve_embedded(orbit: np.ndarray, min_tsep: int, trajectory_len: int,
                              workers: int = 1) -> np.ndarray:
    """Rosenstein mean log-divergence of an already embedded orbit.

    Parameters
    ----------
    orbit
        (m, dim) embedded points, any unit (distances inherit it).
    min_tsep
        Temporal exclusion in samples.
    trajectory_len
        Number of steps ``k = 0 .. trajectory_len - 1`` to follow each pair.

    Returns
    -------
    (trajectory_len,) ``<ln d(k)>`` (ln of the orbit's unit); ``-inf`` where every distance is 0.
    """
    orbit = np.ascontiguousarray(orbit, dtype=float)
    m = orbit.shape[0]
    ntraj = m - trajectory_len + 1
    if ntraj < 2 * min_tsep + 2:
        raise InputError(None, f"{m} embedded points give {ntraj} trajectories; Rosenstein needs at least "
                         f"{2 * min_tsep + 2} for min_tsep {min_tsep} and trajectory_len {trajectory_len} "
                         "(series too short)", field="series")
    nb = nearest_neighbours(orbit, min_tsep, n_query=ntraj, n_candidates=ntraj, workers=workers)
    i0 = np.arange(ntraj)
    curve = np.empty(trajectory_len)
    for k in range(trajectory_len):
        d = np.sqrt(np.sum((orbit[nb + k] - orbit[i0 + k]) ** 2, axis=1))
        nz = d[d != 0]
        curve[k] = np.mean(np.log(nz)) if nz.size else -np.inf
    return curve


def divergence_curve(x: np.ndarray, dim: int, delay: int, min_tsep: int, trajectory_len: int,
                     workers: int = 1) -> np.ndarray:
    """Rosenstein divergence curve of a 1-D series (the curve of ``nolds.lyap_r``).

    Parameters
    ----------
    x
        (n,) finite series, any unit.
    dim, delay
        Embedding dimension and delay (samples).
    min_tsep
        Temporal exclusion in samples (use at least the mean period).
    trajectory_len
        Steps followed, samples (the curve has this many points, ``k = 0 ..``).

    Returns
    -------
    (trajectory_len,) ``<ln d(k)>``.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or not np.all(np.isfinite(x)):
        raise InputError(None, "expected a finite 1-D series", field="series")
    need = min_length(dim, delay, min_tsep, trajectory_len)
    if x.shape[0] < need:
        raise InputError(None, f"series of {x.shape[0]} samples is too short for dim {dim}, delay {delay}, "
                         f"min_tsep {min_tsep}, trajectory_len {trajectory_len}; expected at least {need}",
                         field="series")
    orbit = delay_embed(x, dim, delay)
    ntraj = orbit.shape[0] - trajectory_len + 1
    nb = nearest_neighbours(orbit, min_tsep, n_query=ntraj, n_candidates=ntraj, workers=workers)
    return _follow_pairs(x, nb, dim, delay, trajectory_len)


def _follow_pairs(x: np.ndarray, nb: np.ndarray, dim: int, delay: int, trajectory_len: int,
                  block_elems: int = 400_000) -> np.ndarray:
    """``<ln d(k)>`` of the pairs ``(i, nb[i])`` using the delay structure of the embedding.

    ``d(i, k)**2 = sum_c e_i(k + c delay)**2`` with ``e_i(s) = x[nb_i + s] - x[i + s]``, so each
    pair needs one difference series of ``trajectory_len + (dim - 1) delay`` samples instead of
    ``dim`` gathers per step.  The squares are accumulated coordinate by coordinate in the order
    of ``numpy.sum`` over a row (sequential for ``dim < 8``), so the distances are bit-identical
    to nolds' ``sqrt(sum((a - b)**2, axis=1))`` for ``dim < 8`` and within a few ulp otherwise;
    the mean over pairs is a blockwise sum (differs from ``numpy.mean`` by rounding only).
    """
    ntraj = nb.shape[0]
    span = trajectory_len + (dim - 1) * delay
    s = np.arange(span)
    log_sum = np.zeros(trajectory_len)
    count = np.zeros(trajectory_len, dtype=np.int64)
    block = max(1, block_elems // span)
    for start in range(0, ntraj, block):
        i = np.arange(start, min(ntraj, start + block))
        e = x[nb[i][:, None] + s[None, :]] - x[i[:, None] + s[None, :]]
        sq = e * e
        d2 = sq[:, :trajectory_len].copy()
        for c in range(1, dim):
            d2 += sq[:, c * delay: c * delay + trajectory_len]
        d = np.sqrt(d2)
        nz = d != 0
        with np.errstate(divide="ignore"):
            log_sum += np.sum(np.where(nz, np.log(np.where(nz, d, 1.0)), 0.0), axis=0)
        count += nz.sum(axis=0)
    out = np.full(trajectory_len, -np.inf)
    ok = count > 0
    out[ok] = log_sum[ok] / count[ok]
    return out


def fit_slope(curve: np.ndarray, k0: float, k1: float) -> float:
    """Least-squares slope of ``curve[k]`` against ``k`` over ``k0 <= k <= k1`` (finite points only).

    ``k`` in samples; the slope is in ``<ln d>`` per sample.
    """
    k = np.arange(curve.shape[0], dtype=float)
    sel = (k >= k0 - 1e-9) & (k <= k1 + 1e-9) & np.isfinite(curve)
    if sel.sum() < 2:
        raise InputError(None, f"fit region {k0}..{k1} samples holds {int(sel.sum())} finite points of a "
                         f"{curve.shape[0]}-point divergence curve; expected at least 2", field="fit")
    slope, _ = np.polyfit(k[sel], curve[sel], 1)
    return float(slope)


@dataclass
class LyapunovResult:
    """Exponents of one or several windows.

    Attributes
    ----------
    lambda_s, lambda_l
        Per window, ``<ln d>`` per stride.
    curves
        (n_windows, trajectory_len) divergence curves, ln of the series' unit.
    stride_samples
        Samples per stride (the time unit of the exponents).
    """

    lambda_s: np.ndarray
    lambda_l: np.ndarray
    curves: np.ndarray
    stride_samples: float
    dim: int
    delay: int
    min_tsep: int
    fit_short: tuple[float, float]
    fit_long: tuple[float, float]
    extra: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Mean and SD (ddof 1; 0 for one window) of both exponents."""
        def sd(a: np.ndarray) -> float:
            return float(np.std(a, ddof=1)) if a.size > 1 else 0.0

        return {
            "lambda_s": float(np.mean(self.lambda_s)), "lambda_s_sd": sd(self.lambda_s),
            "lambda_l": float(np.mean(self.lambda_l)), "lambda_l_sd": sd(self.lambda_l),
            "n_windows": int(self.lambda_s.size), "dim": self.dim, "delay": self.delay,
            "min_tsep": self.min_tsep, "stride_samples": self.stride_samples,
        }


def lyapunov_windows(windows: list[np.ndarray] | np.ndarray, stride_samples: float, dim: int, delay: int,
                     follow: float = PAPER_FOLLOW_STRIDES, fit_short: tuple[float, float] = PAPER_FIT_SHORT,
                     fit_long: tuple[float, float] = PAPER_FIT_LONG, min_tsep: int | None = None,
                     workers: int = 1) -> LyapunovResult:
    """Short- and long-term exponents of each window.

    Parameters
    ----------
    windows
        Sequence of (n,) series, each time-normalised to ``stride_samples`` samples per stride
        (any unit).
    stride_samples
        Samples per stride ``S``; the exponents are per stride (slope per sample × S).
    dim, delay
        Embedding used for every window.
    follow
        Strides followed; ``trajectory_len = round(follow * S) + 1`` so the curve ends at ``follow`` strides.
    fit_short, fit_long
        Fit regions in strides, inclusive (paper: 0–1 and 4–10).
    min_tsep
        Temporal exclusion, samples; default ``ceil(S)`` (one stride = the mean period).
    """
    S = float(stride_samples)
    if S <= 0:
        raise InputError(None, f"stride_samples {stride_samples}; expected > 0", field="stride_samples")
    for name, (a, b) in (("fit_short", fit_short), ("fit_long", fit_long)):
        if not 0 <= a < b <= follow:
            raise InputError(None, f"fit region {a}:{b} strides must satisfy 0 <= start < end <= follow ({follow})",
                             field=name)
    tsep = int(np.ceil(S)) if min_tsep is None else int(min_tsep)
    traj = int(round(follow * S)) + 1
    curves, ls, ll = [], [], []
    for w in windows:
        c = divergence_curve(np.asarray(w, dtype=float), dim, delay, tsep, traj, workers)
        curves.append(c)
        ls.append(fit_slope(c, fit_short[0] * S, fit_short[1] * S) * S)
        ll.append(fit_slope(c, fit_long[0] * S, fit_long[1] * S) * S)
    if not curves:
        raise InputError(None, "no windows to analyse", field="windows")
    return LyapunovResult(np.array(ls), np.array(ll), np.vstack(curves), S, int(dim), int(delay), tsep,
                          tuple(fit_short), tuple(fit_long))

"""Wilcoxon rank-sum with effect size, and stride-time variability (nolds DFA / sample entropy)."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest
from scipy import stats as sps

from gaitlab.errors import InputError
from gaitlab.stability.stats import PAPER_ALPHA, rank_sum, stride_variability


def test_fully_separated_small_samples_exact():
    """Known answer: all of a below all of b (n = 5 each): U = 0, W = 15, exact two-sided p = 2 / C(10, 5),
    rank-biserial r = -1."""
    a = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    b = a + 10
    r = rank_sum(a, b)
    assert r["u"] == 0 and r["w"] == 15
    assert r["p"] == pytest.approx(2 / comb(10, 5), rel=1e-12)
    assert r["r_rb"] == -1.0
    assert r["significant"] and r["alpha"] == PAPER_ALPHA == 0.01
    assert rank_sum(b, a)["r_rb"] == 1.0


def test_rank_sum_equals_sum_of_ranks():
    """W is the sum of a's ranks in the pooled sample (scipy.stats.rankdata, ties averaged)."""
    rng = np.random.default_rng(0)
    a = np.round(rng.normal(0, 1, 30), 1)
    b = np.round(rng.normal(0.3, 1, 40), 1)
    r = rank_sum(a, b)
    assert r["w"] == pytest.approx(sps.rankdata(np.concatenate([a, b]))[:30].sum(), rel=1e-12)
    assert r["u"] == pytest.approx(r["w"] - 30 * 31 / 2)


def test_large_sample_normal_approximation():
    """Tie-free normal approximation with continuity correction, computed here from the definition:
    z = (|U - n_a n_b / 2| - 0.5) / sqrt(n_a n_b (n_a + n_b + 1) / 12), p = 2 (1 - Phi(z)); rel. 1e-9.
    Also within 2 % of scipy.stats.ranksums (no continuity correction)."""
    rng = np.random.default_rng(1)
    a = rng.normal(0, 1, 60)
    b = rng.normal(0.5, 1, 50)
    r = rank_sum(a, b)
    mu = 60 * 50 / 2
    sd = np.sqrt(60 * 50 * (60 + 50 + 1) / 12)
    z = (abs(r["u"] - mu) - 0.5) / sd
    assert r["p"] == pytest.approx(2 * sps.norm.sf(z), rel=1e-9)
    assert r["p"] == pytest.approx(sps.ranksums(a, b).pvalue, rel=0.02)
    assert "normal" in r["method"]


def test_identical_conditions_no_effect():
    """Same values in both conditions: U = n_a n_b / 2, r_rb = 0, p = 1, not significant."""
    a = np.array([0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8])
    r = rank_sum(a, a.copy())
    assert r["r_rb"] == 0.0 and r["p"] == pytest.approx(1.0) and not r["significant"]


def test_alpha_controls_significance():
    rng = np.random.default_rng(2)
    a = rng.normal(0, 1, 25)
    b = rng.normal(0.8, 1, 25)
    p = rank_sum(a, b)["p"]
    assert rank_sum(a, b, alpha=min(0.99, p * 1.01))["significant"]
    assert not rank_sum(a, b, alpha=p * 0.99)["significant"]


def test_bad_input():
    with pytest.raises(InputError, match="finite"):
        rank_sum(np.array([1.0, np.nan]), np.array([1.0, 2.0]))
    with pytest.raises(InputError, match="alpha"):
        rank_sum(np.array([1.0]), np.array([2.0]), alpha=1.5)


def test_stride_variability_matches_nolds_and_white_noise():
    """With >= 100 strides: DFA alpha and sample entropy equal nolds on the stride intervals (reference), and
    white-noise intervals give alpha ~ 0.5 (known answer for uncorrelated noise; tolerance 0.15, 600 strides)."""
    import nolds

    rng = np.random.default_rng(3)
    st = 1.1 + 0.02 * rng.standard_normal(600)
    hs = np.concatenate([[0.0], np.cumsum(st)])
    v = stride_variability(hs)
    intervals = np.diff(hs)
    assert v["n_strides"] == 600
    assert v["mean_s"] == pytest.approx(np.mean(st), rel=1e-12)
    assert v["cv"] == pytest.approx(np.std(intervals, ddof=1) / np.mean(intervals), rel=1e-12)
    assert v["dfa_alpha"] == pytest.approx(nolds.dfa(intervals), rel=1e-12)
    assert v["sample_entropy"] == pytest.approx(
        nolds.sampen(intervals, emb_dim=2, tolerance=0.2 * np.std(intervals, ddof=1)), rel=1e-12)
    assert abs(v["dfa_alpha"] - 0.5) < 0.15


def test_stride_variability_short_and_bad():
    v = stride_variability(np.arange(51) * 1.1)
    assert v["n_strides"] == 50 and v["dfa_alpha"] is None and v["sample_entropy"] is None
    with pytest.raises(InputError, match="increasing"):
        stride_variability(np.array([0.0, 1.0, 1.0, 2.0]))


def test_exact_with_ties_enumeration():
    """Ties + small sample: exact conditional p. One value below 179 tied ones: p = 1/180 (the only assignment as
    extreme is the observed one); the normal approximation would give ~1e-40."""
    r = rank_sum(np.full(179, 0.135), np.array([0.08]))
    assert r["p"] == pytest.approx(1 / 180, rel=1e-12) and "permutation" in r["method"]
    assert r["r_rb"] == 1.0


def test_exact_with_ties_matches_bruteforce():
    """Small tied samples: p equals a brute-force enumeration of all C(11, 5) labellings of the pooled mid-ranks."""
    from itertools import combinations

    a = np.array([1.0, 2.0, 2.0, 3.0, 3.0, 3.0])
    b = np.array([2.0, 3.0, 4.0, 4.0, 5.0])
    ranks = sps.rankdata(np.concatenate([a, b]))
    w_obs = ranks[:6].sum()
    ws = np.array([ranks[list(c)].sum() for c in combinations(range(11), 6)])
    p_ref = np.mean(np.abs(ws - 36.0) >= abs(w_obs - 36.0) - 1e-9)
    r = rank_sum(a, b)
    assert r["p"] == pytest.approx(p_ref, rel=1e-12)
    assert r["w"] == pytest.approx(w_obs)


def test_compare_stage_outputs(tmp_path):
    """compare(): per-window λ and per-step MoS of two stability output folders -> rank-sum per measure."""
    import pandas as pd

    from gaitlab.stages.stability import compare

    rng = np.random.default_rng(5)
    for name, shift in (("a", 0.0), ("b", 0.3)):
        d = tmp_path / name
        d.mkdir()
        pd.DataFrame({"signal": "com-ml", "window": range(25), "first_stride": range(25),
                      "lambda_s": rng.normal(1.0 + shift, 0.05, 25),
                      "lambda_l": rng.normal(0.05, 0.01, 25)}).to_csv(d / "lyapunov_windows.csv", index=False)
    res = compare(tmp_path / "a", tmp_path / "b", tmp_path / "out")
    assert set(res["tests"]) == {"com-ml/lambda_s", "com-ml/lambda_l"}
    assert res["tests"]["com-ml/lambda_s"]["significant"] and res["tests"]["com-ml/lambda_s"]["r_rb"] < -0.9
    assert (tmp_path / "out" / "compare.csv").is_file()
    with pytest.raises(InputError, match="expected the output directory"):
        compare(tmp_path / "out", tmp_path / "b", tmp_path / "out2")

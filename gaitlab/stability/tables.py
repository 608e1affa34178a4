"""Rows of the stability stage's CSV tables (one dict per row; plain numbers, the units of their columns).

* :func:`window_rows` — ``lyapunov_windows.csv``: λ_S / λ_L (⟨ln d⟩ per stride) per window;
* :func:`embedding_rows` — ``embedding.csv``: AMI per lag and false nearest neighbours (%) per dimension;
* :func:`compare_conditions` — ``compare.csv`` and results.json ``tests``: Wilcoxon rank-sum per measure.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gaitlab.stability.stats import rank_sum


def window_rows(name: str, a: Any) -> list[dict[str, Any]]:
    """One row per window of one signal's analysis: first stride, λ_S, λ_L.

    Parameters
    ----------
    name
        The signal.
    a
        Its :func:`gaitlab.stability.analysis.analyse_signal` result.
    """
    return [{"signal": name, "window": w, "first_stride": first, "lambda_s": r.lambda_s, "lambda_l": r.lambda_l}
            for w, (first, r) in enumerate(zip(a.first_strides_, a.windows_, strict=True))]


def embedding_rows(name: str, a: Any) -> list[dict[str, Any]]:
    """AMI per lag (nats; bits for nonan) and false nearest neighbours (%) per dimension of one signal.

    Parameters
    ----------
    name
        The signal.
    a
        Its :func:`gaitlab.stability.analysis.analyse_signal` result (``ami_``, ``ami_unit_``, ``fnn_``).
    """
    rows = [{"signal": name, "quantity": f"ami_{a.ami_unit_}", "index": lag, "value": float(v)}
            for lag, v in enumerate(a.ami_)]
    return rows + [{"signal": name, "quantity": "fnn_percent", "index": d, "value": float(v * 100)}
                   for d, v in enumerate(a.fnn_, start=1)]


def compare_conditions(sa: dict[str, np.ndarray], sb: dict[str, np.ndarray], alpha: float
                       ) -> tuple[dict[str, Any], list[dict[str, Any]], list[str]]:
    """Wilcoxon rank-sum of every measure present in both conditions.

    Parameters
    ----------
    sa, sb
        Measure -> samples of condition a and b (:func:`gaitlab.io.stability_input.read_condition`).
    alpha
        Significance level.

    Returns
    -------
    (tests, rows, warnings)
        Measure -> :func:`gaitlab.stability.stats.rank_sum`; the same as table rows; measures not tested.
    """
    tests: dict[str, Any] = {}
    rows, warnings = [], []
    for name in sorted(set(sa) & set(sb)):
        if sa[name].size == 0 or sb[name].size == 0:
            warnings.append(f"{name}: no finite values in one condition; not tested")
            continue
        r = rank_sum(sa[name], sb[name], alpha)
        tests[name] = r
        rows.append({"measure": name, **r})
    for name in sorted(set(sa) ^ set(sb)):
        warnings.append(f"{name}: present in only one condition; not tested")
    return tests, rows, warnings


__all__ = ["compare_conditions", "embedding_rows", "window_rows"]

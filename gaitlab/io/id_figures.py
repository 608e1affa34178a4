"""Figures of the ``id`` stage: joint moments and powers per gait cycle, the prosthesis comparison."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.dynamics import CONTACT_THRESHOLD_N, JOINTS, IDResult, time_normalise_cycles
from gaitlab.io.atomic import save_figure


def id_figures(res: IDResult, events: list[Any], outdir: Path, pros: Any | None, pside: str | None,
             loads: dict[str, Any] | None = None) -> list[dict]:
    """Moment / power figures vs % cycle; ``loads`` (side -> FootLoad) drops cycles without ground contact."""
    import matplotlib  # heavy: imported when figures are drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = []
    colours = {"l": "tab:red", "r": "tab:blue"}
    pct = np.linspace(0, 100, 101)

    def cycles(side: str) -> list[float]:
        return sorted(e.time for e in events if e.side == side and e.label == "Foot Strike")

    def loaded(side: str) -> np.ndarray | None:
        """Per cycle: was this foot's whole stance on a plate (vertical GRF above the contact
        threshold from 5 % to 50 % of the cycle)?  Partly measured stances would bias the mean."""
        if not loads or side not in loads:
            return None
        fz = time_normalise_cycles(res.time, np.asarray(loads[side].force)[:, 1], cycles(side))
        return fz[:, 5:51].min(axis=1) > CONTACT_THRESHOLD_N if len(fz) else None

    for qty, unit, fname in (("moment", "N·m/kg", "moments.png"), ("power", "W/kg", "powers.png")):
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
        vs_cycle = False
        for ax, j in zip(axes, JOINTS, strict=True):
            for side in res.legs:
                k = f"{side[0]}_{j}"
                y = getattr(res, qty)[k] / res.body_mass
                cyc = time_normalise_cycles(res.time, y, cycles(side))
                on_plate = loaded(side)
                n_all = len(cyc)
                if on_plate is not None and on_plate.any():
                    cyc = cyc[on_plate]  # a cycle without ground contact would average zero stance kinetics in
                if len(cyc):
                    vs_cycle = True
                    m, sd = cyc.mean(axis=0), cyc.std(axis=0)
                    n_txt = f"n={len(cyc)}" if len(cyc) == n_all else f"n={len(cyc)} of {n_all} on a plate"
                    ax.plot(pct, m, color=colours[side[0]], ls="--" if side == "left" else "-",
                            label=f"{side} ({n_txt})")
                    ax.fill_between(pct, m - sd, m + sd, color=colours[side[0]], alpha=0.2)
                else:
                    ax.plot(res.time, y, color=colours[side[0]], label=side)
            ax.axhline(0, color="0.6", lw=0.8)
            ax.set_title(j)
            ax.set_xlabel("% gait cycle (heel strike to heel strike)" if vs_cycle else "time (s)")
        sign = "extensor / plantarflexor +" if qty == "moment" else "generation +"
        axes[0].set_ylabel(f"{qty} ({unit}), {sign}")
        axes[0].legend(fontsize=8)
        save_figure(fig, outdir / fname)
        plt.close(fig)
        figs.append({"file": fname, "caption": f"Joint {qty}s ({unit}) of the sagittal 7-link ID, mean ± SD over "
                                               "cycles between heel strikes (vs time when no cycle is complete)."})
    if pros is not None and pside is not None:
        s = pside[0]
        fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
        hs = cycles(pside)
        for r, qty, unit in ((0, "moment", "N·m"), (1, "power", "W")):
            for c, j in enumerate(("knee", "hip")):
                ax = axes[r, c]
                for lab, obj, col in (("intact", res, "0.3"), ("prosthesis", pros, "tab:orange")):
                    y = getattr(obj, qty)[f"{s}_{j}"]
                    cyc = time_normalise_cycles(obj.time, y, hs)
                    if len(cyc):
                        ax.plot(pct, cyc.mean(axis=0), color=col, label=lab)
                    else:
                        ax.plot(obj.time, y, color=col, label=lab)
                ax.set_title(f"{pside} {j} {qty}")
                ax.set_ylabel(f"{qty} ({unit})")
                ax.set_xlabel("% gait cycle" if len(hs) > 1 else "time (s)")
                ax.axhline(0, color="0.6", lw=0.8)
        axes[0, 0].legend(fontsize=8)
        save_figure(fig, outdir / "prosthesis.png")
        plt.close(fig)
        figs.append({"file": "prosthesis.png", "caption": f"{pside} knee and hip moment and power, intact vs "
                                                          "prosthesis inertial parameters (same kinematics and GRF)."})
    return figs


def centres_figure(path: Path, model: dict[str, np.ndarray], measured: dict[str, np.ndarray],
                   lab: dict[str, np.ndarray], contacts: list[dict], legs: tuple[str, ...]) -> dict:
    """The model's joint centres (and the measured and lab centres) drawn on one frame, sagittal plane.

    ``model``: :meth:`gaitlab.dynamics.Computation.model_centres`; ``measured``, ``lab``: ``"l_knee"`` ... (n, 2)
    m in the same frame; the frame drawn is the middle of the first plate contact (else of the record).
    """
    import matplotlib  # heavy: imported when figures are drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = model["pelvis"].shape[0]
    c = next((c for c in contacts if c.get("side") in legs), None)
    i = int((c["start"] + c["stop"]) // 2) if c else n // 2
    i = min(max(i, 0), n - 1)
    fig, ax = plt.subplots(figsize=(5, 6), constrained_layout=True)
    colours = {"l": "tab:red", "r": "tab:blue"}
    for side in legs:
        s = side[0]
        chain = np.array([model["pelvis"][i], model[f"{s}_hip"][i], model[f"{s}_knee"][i], model[f"{s}_ankle"][i]])
        ax.plot(chain[:, 0], chain[:, 1], "-o", color=colours[s], label=f"{side}: model (FK of q)")
        for j in ("hip", "knee", "ankle"):
            k = f"{s}_{j}"
            if k in measured:
                ax.plot(*measured[k][i], "s", mfc="none", color=colours[s], ms=9,
                        label="measured centre" if (side, j) == (legs[0], "hip") else None)
            if k in lab and np.all(np.isfinite(lab[k][i])):
                ax.plot(*lab[k][i], "x", color="k", ms=8, label="lab's virtual point" if k == f"{legs[0][0]}_knee"
                        else None)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, progression)")
    ax.set_ylabel("z (m, up)")
    ax.set_title(f"joint centres, frame {i}")
    ax.legend(fontsize=7)
    save_figure(fig, path)
    plt.close(fig)
    return {"file": path.name, "caption": "Joint centres on one frame (middle of the first plate contact), sagittal "
                                          "plane: the model's (forward kinematics of the fitted q), the measured "
                                          "ones it was fitted to, and the lab's virtual points where the file has "
                                          "them."}

"""Ingest stage: any supported recording -> a gaitlab trial directory + results.json.

Outputs in ``outdir``:

* the trial (``trial.json`` + ``markers.npz``, ``analogs.npz``, ``force_plates.npz``,
  ``model_outputs.npz``; :meth:`gaitlab.trial.Trial.save`);
* ``results.json``: the :meth:`~gaitlab.trial.Trial.summary` of the trial, reader notes,
  ``checks`` (empty: no published number applies to reading a file), ``consistency_checks``
  (sign and geometry of the force plates, same record layout; a failure is also a warning),
  ``warnings``, ``figures``, ``tables``;
* ``gaps.csv``: per marker, number of gaps and longest gap (frames, s);
* ``ingest_overview.png``, on request only (``figures=True``, ``gaitlab ingest --figures``, or
  :func:`render_figures` later on the trial directory): vertical force of every plate and marker coverage.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from gaitlab.errors import InputError

#: Markers with a gap longer than this (s) get a warning.
LONG_GAP_S = 0.1
#: Plausible subject ranges for --mass / --height and the file's values (kg, m).
MASS_RANGE_KG = (1.0, 500.0)
HEIGHT_RANGE_M = (0.3, 2.8)
#: A plate is loaded where the vertical force exceeds this (N); the COP threshold of the readers.
LOADED_FZ_N = 20.0
#: Smallest plausible peak of the summed vertical plate force in walking, in body weights: a full
#: foot contact loads the plate to about 1.0-1.2 body weights (Perry & Burnfield, *Gait Analysis*,
#: 2nd ed. 2010, ch. 20: vertical force peaks ≈ 110 % of body weight).  Below half, no foot landed
#: fully on a plate (or the plate scale / units are wrong).
MIN_PEAK_BODY_WEIGHTS = 0.5
G = 9.81


def _check_override(value: float | None, rng: tuple[float, float], name: str, unit: str) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(None, f"{value!r}; expected a number in {unit}", field=name) from None
    if not (math.isfinite(v) and rng[0] <= v <= rng[1]):
        raise InputError(None, f"{v:g} {unit}; expected {rng[0]:g}-{rng[1]:g} {unit}", field=name)
    return v


def plate_load_warnings(trial: Any) -> list[str]:
    """Warnings for force plates that carry no usable ground reaction (never or barely loaded).

    Every plate whose vertical force never exceeds :data:`LOADED_FZ_N` is named; when no plate
    is loaded, or the subject's mass is known and the peak of the summed vertical force is
    below :data:`MIN_PEAK_BODY_WEIGHTS` body weights, the ground reaction is unusable for
    kinetics.
    """
    import numpy as np

    if not trial.force_plates:
        return []
    out = []
    peaks = []
    for fp in trial.force_plates:
        fz = np.asarray(fp.force[:, 2], dtype=float)
        peak = float(np.nanmax(fz)) if np.isfinite(fz).any() else float("nan")
        peaks.append(peak)
        if not peak > LOADED_FZ_N:
            out.append(f"force plate {fp.name or '?'} never loaded: peak vertical force {peak:.3g} N "
                       f"<= {LOADED_FZ_N:g} N")
    if all(not p > LOADED_FZ_N for p in peaks):
        out.append("no force plate is ever loaded: no ground reaction, kinetics (joint moments) are not valid")
        return out
    mass = trial.subject.mass
    lengths = {fp.force.shape[0] for fp in trial.force_plates}
    if mass and len(lengths) == 1:
        total = np.nansum([fp.force[:, 2] for fp in trial.force_plates], axis=0)
        bw = float(np.max(total)) / (mass * G)
        if bw < MIN_PEAK_BODY_WEIGHTS:
            out.append(f"force plates carry at most {bw:.2f} body weights ({mass:g} kg); expected about 1 in "
                       f"walking (>= {MIN_PEAK_BODY_WEIGHTS:g}): no full foot contact, or wrong force units")
    return out


def event_warnings(trial: Any) -> list[str]:
    """Problems with the order of the file's Foot Strike / Foot Off events.

    See :func:`gaitlab.events.sequence_problems`.
    """
    from gaitlab import events as ev

    try:
        tab = ev.from_file_events(trial.events, trial.provenance.get("source"))
    except InputError as exc:
        return [f"events: {exc.message}"]
    return ev.sequence_problems(tab)


def plate_checks(trial: Any) -> list[dict[str, Any]]:
    """Consistency checks of each force plate (no published values exist for these).

    * vertical force on the body is positive under load (median Fz of samples with
      ``|Fz| > 50 N`` is > 0);
    * the loaded COP lies within the plate outline enlarged by 5 cm (a COP outside the
      plate means a wrong frame, unit or sign).
    """
    import numpy as np

    out = []
    for fp in trial.force_plates:
        fz = fp.force[:, 2]
        loaded = np.abs(fz) > 50.0
        if not loaded.any():
            continue
        med = float(np.median(fz[loaded]))
        out.append({"name": f"{fp.name} vertical force on body positive under load", "measured": med,
                    "published": None, "unit": "N", "tolerance": "> 0", "pass": med > 0,
                    "source": "sign convention (contracts.md: force applied to the body)"})
        cop = fp.cop[np.all(np.isfinite(fp.cop), axis=1)]
        if cop.size and np.all(np.isfinite(fp.corners)):
            lo = fp.corners[:, :2].min(axis=0) - 0.05
            hi = fp.corners[:, :2].max(axis=0) + 0.05
            inside = float(np.mean(np.all((cop[:, :2] >= lo) & (cop[:, :2] <= hi), axis=1)))
            out.append({"name": f"{fp.name} COP inside plate outline (+5 cm)", "measured": inside,
                        "published": None, "unit": "fraction of loaded samples", "tolerance": ">= 0.98",
                        "pass": inside >= 0.98, "source": "plate geometry (FORCE_PLATFORM:CORNERS)"})
    return out


def _overview_figure(trial: Any, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from gaitlab.io.atomic import save_figure

    names = list(trial.markers)
    cover = (np.array([np.all(np.isfinite(trial.markers[n]), axis=1) for n in names], dtype=bool)
             if names else np.zeros((0, trial.n_frames), dtype=bool))
    gappy = [i for i in range(len(names)) if not cover[i].all()]
    # a full coverage map of complete markers is one black block: show only the markers with gaps (at most 40)
    show = gappy[:40]
    fig, axes = plt.subplots(2, 1, figsize=(9, 4.4 + 0.14 * len(show)), sharex=True,
                             gridspec_kw={"height_ratios": [3, max(0.45, 0.12 * len(show))]})
    ax = axes[0]
    for fp in trial.force_plates:
        t = np.arange(fp.force.shape[0]) / fp.rate
        ax.plot(t, fp.force[:, 2], lw=1.2, label=fp.name)
    for e in trial.events:
        ax.axvline(e.time, color="0.5" if e.label != "Foot Strike" else "k", lw=0.8,
                   ls="--" if e.side == "left" else ":")
    ax.set_ylabel("vertical force on body (N)")
    src = Path(str(trial.provenance.get("source", ""))).name
    ax.set_title(f"{src}: force plates and gait events", fontsize=11)
    handles, _ = ax.get_legend_handles_labels()
    from matplotlib.lines import Line2D

    ev_handles = [Line2D([], [], color="k", ls="--", lw=0.8, label="left strike"),
                  Line2D([], [], color="k", ls=":", lw=0.8, label="right strike"),
                  Line2D([], [], color="0.5", ls="--", lw=0.8, label="left off"),
                  Line2D([], [], color="0.5", ls=":", lw=0.8, label="right off")] if trial.events else []
    if handles or ev_handles:
        ax.legend(handles=handles + ev_handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.005, 1.0),
                  borderaxespad=0.0)
    if not trial.force_plates:
        ax.text(0.5, 0.5, "no force plates in this file", transform=ax.transAxes, ha="center", va="center")
    ax.grid(alpha=0.3)
    ax2 = axes[1]
    duration = trial.n_frames / trial.point_rate
    if show:
        ax2.imshow(~cover[show], aspect="auto", interpolation="nearest", cmap="Reds", vmin=0, vmax=1.4,
                   extent=(0, duration, len(show) - 0.5, -0.5))
        ax2.set_yticks(range(len(show)))
        ax2.set_yticklabels([names[i] for i in show], fontsize=8)
        more = f"; {len(gappy) - len(show)} more not shown" if len(gappy) > len(show) else ""
        ax2.set_title(f"marker gaps (red): {len(gappy)} of {len(names)} markers have gaps{more}", fontsize=10)
    else:
        ax2.set_yticks([])
        ax2.text(0.5, 0.5, f"no gaps: all {len(names)} markers present in every frame" if names else
                 "no markers in this file", transform=ax2.transAxes, ha="center", va="center", fontsize=10)
        ax2.set_title("marker coverage", fontsize=10)
    ax2.set_xlim(0, duration)
    ax2.set_xlabel("time from first frame (s)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


#: The overview figure's entry in results.json ``figures``.
OVERVIEW_FIGURE = {"file": "ingest_overview.png",
                   "caption": "Vertical force on the body of each force plate (N) with the file's gait "
                              "events, and the markers with gaps over time."}


def render_figures(outdir: Path | str) -> list[dict[str, str]]:
    """Draw the overview figure of an ingested trial directory (written by :func:`run` with ``figures=False``)
    and list it in its results.json.

    Parameters
    ----------
    outdir
        A trial directory written by :func:`run` (holds ``trial.json`` and ``results.json``).

    Returns
    -------
    list of dict
        The ``figures`` entries of its results.json after the figure was added.
    """
    from gaitlab.io.atomic import read_json, write_json
    from gaitlab.trial import Trial

    outdir = Path(outdir)
    _overview_figure(Trial.load(outdir), outdir / OVERVIEW_FIGURE["file"])
    results = read_json(outdir / "results.json")
    if OVERVIEW_FIGURE not in results.get("figures", []):
        results["figures"] = [*results.get("figures", []), dict(OVERVIEW_FIGURE)]
        write_json(outdir / "results.json", results)
    return results["figures"]


def run(input: Path | str, outdir: Path | str, *, mass: float | None = None, height: float | None = None,  # noqa: A002
        format: str | None = None, fz_threshold: float = 20.0, figures: bool = False) -> dict[str, Any]:  # noqa: A002
    """Read ``input`` and write the trial directory and ``results.json`` into ``outdir``.

    Parameters
    ----------
    input
        A recording (any format :func:`gaitlab.io.read.read_trial` reads) or a trial directory.
    outdir
        Output directory (created).
    mass, height
        Subject mass (kg) and height (m); override the file's values (a warning says so
        when they differ by more than 1 %).
    format
        Force a reader (see :data:`gaitlab.io.read.READERS`).
    fz_threshold
        C3D only: COP masked where ``|Fz|`` < this (N).
    figures
        Draw ``ingest_overview.png`` (most of the stage's time on a typical file); default ``False``: no
        figure, :func:`render_figures` draws it on request.

    Returns
    -------
    dict
        The results written to ``results.json``.
    """
    import pandas as pd

    from gaitlab.io.atomic import write_csv, write_json
    from gaitlab.io.read import read_trial
    from gaitlab.trial import Trial

    src = Path(input)
    outdir = Path(outdir)
    m = _check_override(mass, MASS_RANGE_KG, "mass", "kg")
    h = _check_override(height, HEIGHT_RANGE_M, "height", "m")
    opts: dict[str, Any] = {}
    fmt = format
    if fz_threshold != 20.0:
        opts["fz_threshold"] = fz_threshold
    trial = read_trial(src, format=fmt, **opts)
    if not isinstance(trial, Trial):
        raise InputError(src, f"the {trial.__class__.__name__} this reader returns is not a trial recording; "
                         "expected markers / force plates (IMU exports are read by their own stages)")
    warnings: list[str] = []
    subj = trial.subject
    for key, val, old in (("mass", m, subj.mass), ("height", h, subj.height)):
        if val is not None and old is not None and abs(val - old) > 0.01 * old:
            warnings.append(f"subject {key} {val:g} given on the command line overrides {old:g} from the file")
    # every other field of the subject (measurements: the leg lengths and joint widths the hip / knee /
    # ankle centres need, name, prosthesis side) is kept as read
    subject = replace(subj, mass=m if m is not None else subj.mass, height=h if h is not None else subj.height)
    trial = trial.with_(subject=subject)
    warnings += [n for n in trial.provenance.get("notes", []) if "Bodymass" in n]
    if subject.mass is None:
        warnings.append("subject mass unknown (not in the file, no --mass); kinetics cannot be normalised")
    elif m is None and not MASS_RANGE_KG[0] <= subject.mass <= MASS_RANGE_KG[1]:
        warnings.append(f"subject mass {subject.mass:g} kg in the file; expected {MASS_RANGE_KG[0]:g}-"
                        f"{MASS_RANGE_KG[1]:g} kg (kinetics stages refuse it; pass --mass KG)")
    if not trial.events:
        warnings.append("no gait events in the file")
    warnings += event_warnings(trial)
    warnings += plate_load_warnings(trial)
    gaps = trial.gaps()
    long_gap = int(round(LONG_GAP_S * trial.point_rate))
    for name, g in gaps.items():
        if g["longest"] >= trial.n_frames:
            warnings.append(f"marker {name} is missing in every frame")
        elif g["longest"] > long_gap:
            warnings.append(f"marker {name}: longest gap {g['longest']} frames "
                            f"({g['longest'] / trial.point_rate:.2f} s) > {LONG_GAP_S} s")
    for note in trial.provenance.get("notes", []):
        if "no quiet unloaded period" in note:
            warnings.append(note)
    checks = plate_checks(trial)
    for c in checks:
        if not c["pass"]:
            warnings.append(f"check failed: {c['name']} (measured {c['measured']:.3g})")

    trial.save(outdir)
    rows = [{"marker": k, "gaps": v["count"], "longest_frames": v["longest"],
             "longest_s": v["longest"] / trial.point_rate} for k, v in gaps.items()]
    write_csv(outdir / "gaps.csv", pd.DataFrame(rows, columns=["marker", "gaps", "longest_frames", "longest_s"]))
    if figures:
        _overview_figure(trial, outdir / OVERVIEW_FIGURE["file"])
    results = trial.summary()
    results.update({
        "stage": "ingest",
        "input": str(src),
        "notes": trial.provenance.get("notes", []),
        "sha256": trial.provenance.get("sha256"),
        "checks": [],
        "consistency_checks": checks,
        "warnings": warnings,
        "figures": [dict(OVERVIEW_FIGURE)] if figures else [],
        "tables": [{"file": "gaps.csv", "caption": "Per marker: number of gaps and longest gap (frames, s)."}],
    })
    write_json(outdir / "results.json", results)
    return results

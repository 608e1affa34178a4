"""Stage ``phases``: gait events and CP / CD / PP / SW phases (files -> files).

``run(input, outdir, side=None, events_from="auto", imu=None, max_stride=3.0)`` reads

* a ``gaitlab id`` output directory (``joints.csv``: ``time`` s, ``{l,r}_ankle_angle`` rad
  dorsiflexion +, ``{l,r}_ankle_moment`` N·m internal plantarflexion +; ``events.csv``: ``time,
  side, label, source``; ``results.json`` with ``mass``), or
* a recording / trial directory (anything :func:`gaitlab.io.read.read_trial` reads) carrying
  Plug-in Gait ankle angles (and moments) as model outputs,

detects or reads HS / TO, finds FF and MDF on the ankle angle and writes

* ``events.csv`` — ``side, stride, event, time`` (event in HS FF MDF TO) of the accepted strides;
* ``phases.csv`` — one row per stride (:data:`gaitlab.phases.STRIDE_COLUMNS`), dropped strides
  with their reason;
* ``detected_events.csv`` — the HS / TO table used (``time, side, label, method``);
* ``events.png`` — events on ankle angle and moment against time;
* ``results.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from gaitlab.errors import InputError
from gaitlab.trial import WALKING_MASS_RANGE_KG, Event, Trial

SIDE_LETTER = {"left": "l", "right": "r"}
#: Plausible body mass, kg, for the mass option and the input's own mass.
MASS_RANGE_KG = WALKING_MASS_RANGE_KG
EVENTS_FROM = ("auto", "file", "forceplates", "markers", "imu")


@dataclass
class Kinetics:
    """Ankle signals of one input on one time base.

    Attributes
    ----------
    time : (n,) s from the first frame.
    angle : side -> (n,) rad, ankle dorsiflexion +.
    moment : side -> (n,) internal ankle moment, plantarflexion +, in ``moment_unit``.
    moment_unit : ``"N.m"`` or ``"N.m/kg"``.
    mass : kg or None.
    """

    time: np.ndarray
    angle: dict[str, np.ndarray]
    moment: dict[str, np.ndarray]
    moment_unit: str
    mass: float | None
    source: Path
    kind: str
    file_events: pd.DataFrame
    trial: Trial | None = None
    notes: list[str] = field(default_factory=list)

    def moment_nm(self, side: str) -> np.ndarray | None:
        """(n,) N·m, or None when the moment is per kg and the mass is unknown."""
        m = self.moment.get(side)
        if m is None:
            return None
        if self.moment_unit == "N.m":
            return m
        return m * self.mass if self.mass else None

    def moment_per_kg(self, side: str) -> np.ndarray | None:
        """(n,) N·m/kg, or None when the moment is absolute and the mass is unknown."""
        m = self.moment.get(side)
        if m is None:
            return None
        if self.moment_unit == "N.m/kg":
            return m
        return m / self.mass if self.mass else None


# ================================================================================ input
def _read_id_output(d: Path, mass: float | None) -> Kinetics:
    from gaitlab import events as ev

    jp = d / "joints.csv"
    try:
        df = pd.read_csv(jp)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise InputError(jp, f"unreadable CSV ({exc})") from None
    if "time" not in df.columns:
        raise InputError(jp, f"columns {list(df.columns)[:12]}; expected 'time'", field="time")
    t = df["time"].to_numpy(dtype=float)
    if t.size < 3 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError(jp, "time must be finite and strictly increasing with ≥ 3 rows", field="time")
    angle, moment = {}, {}
    for side, s in SIDE_LETTER.items():
        a, m = f"{s}_ankle_angle", f"{s}_ankle_moment"
        if a in df.columns:
            angle[side] = df[a].to_numpy(dtype=float)
            if m in df.columns:
                moment[side] = df[m].to_numpy(dtype=float)
    if not angle:
        raise InputError(jp, "no l_ankle_angle / r_ankle_angle columns; expected the gaitlab id joints table",
                         field="columns")
    rp = d / "results.json"
    file_mass = None
    if rp.is_file():
        try:
            file_mass = json.loads(rp.read_text(encoding="utf-8")).get("mass")
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise InputError(rp, f"invalid JSON ({exc})") from None
    events = ev.event_table()
    ep = d / "events.csv"
    if ep.is_file():
        try:
            e = pd.read_csv(ep)
        except (OSError, ValueError, pd.errors.ParserError) as exc:
            raise InputError(ep, f"unreadable CSV ({exc})") from None
        for c in ("time", "side", "label"):
            if c not in e.columns:
                raise InputError(ep, f"columns {list(e.columns)}; expected time, side, label", field=c)
        events = ev.from_file_events([Event(str(r.label), str(r.side), float(r.time)) for r in e.itertuples()], ep)
    return Kinetics(time=t, angle=angle, moment=moment, moment_unit="N.m",
                    mass=float(mass if mass is not None else file_mass) if (mass or file_mass) else None,
                    source=d, kind="id", file_events=events)


def _pig(trial: Trial, side: str, kind: str) -> tuple[np.ndarray, str] | None:
    s = "L" if side == "left" else "R"
    names = [f"{s}AnkleAngles", f"{s}AnkleAnglesV"] if kind == "angle" else [f"{s}AnkleMoment", f"{s}AnkleMomentV"]
    for n in names:
        if n in trial.model_outputs:
            return np.asarray(trial.model_outputs[n], dtype=float)[:, 0], trial.model_units.get(n, "")
    return None


def _read_trial_input(p: Path, mass: float | None) -> Kinetics:
    from gaitlab import events as ev
    from gaitlab.io.read import read_trial

    trial = read_trial(p)
    angle, moment, units = {}, {}, set()
    for side in ("left", "right"):
        a = _pig(trial, side, "angle")
        if a is None:
            continue
        if a[1] != "rad":
            raise InputError(p, f"ankle angle unit {a[1]!r}; expected rad", field="model_units")
        angle[side] = a[0]
        m = _pig(trial, side, "moment")
        if m is not None:
            if m[1] not in ("N.m/kg", "N.m"):
                raise InputError(p, f"ankle moment unit {m[1]!r}; expected N.m/kg or N.m", field="model_units")
            moment[side] = m[0]
            units.add(m[1])
    if not angle:
        raise InputError(p, "no ankle angles in the recording (Plug-in Gait LAnkleAngles / RAnkleAngles); "
                         "run `gaitlab id` and pass its output directory", field="model_outputs")
    if len(units) > 1:
        raise InputError(p, f"left and right ankle moments in different units {sorted(units)}", field="model_units")
    m_used = mass if mass is not None else trial.subject.mass
    return Kinetics(time=trial.time, angle=angle, moment=moment, moment_unit=units.pop() if units else "N.m/kg",
                    mass=float(m_used) if m_used else None, source=p, kind="trial",
                    file_events=ev.from_file_events(trial.events, p), trial=trial)


def load_input(input: Path, mass: float | None = None) -> Kinetics:
    """Read a ``gaitlab id`` output directory, a trial directory or a recording into :class:`Kinetics`."""
    p = Path(input)
    if not p.exists():
        raise InputError(p, "no such file or directory; expected a recording, a trial directory or a "
                         "gaitlab id output directory")
    if mass is not None and not (np.isfinite(mass) and MASS_RANGE_KG[0] <= mass <= MASS_RANGE_KG[1]):
        raise InputError(p, f"mass {mass} kg; expected {MASS_RANGE_KG[0]:g}-{MASS_RANGE_KG[1]:g} kg", field="mass")
    kin = _read_id_output(p, mass) if p.is_dir() and (p / "joints.csv").is_file() else _read_trial_input(p, mass)
    if mass is None and kin.mass is not None and not MASS_RANGE_KG[0] <= kin.mass <= MASS_RANGE_KG[1]:
        # the file's own mass normalises the moments: as implausible as a bad option
        raise InputError(p, f"body mass {kin.mass:g} kg in the input; expected {MASS_RANGE_KG[0]:g}-"
                         f"{MASS_RANGE_KG[1]:g} kg (pass mass=KG / --mass KG)", field="mass")
    return kin


def imu_file_events(path: Path) -> pd.DataFrame:
    """HS / TO from a gaitmap-layout foot-IMU CSV (``gyr_y`` of ``left_sensor`` / ``right_sensor``)."""
    from gaitlab import events as ev
    from gaitlab.io.tables import read_gaitmap_imu

    data = read_gaitmap_imu(path)
    tabs = []
    for name, df in data.items():
        side = "left" if name.startswith("left") else "right" if name.startswith("right") else None
        if side is None:
            raise InputError(path, f"sensor {name!r}; expected left_sensor / right_sensor", field="sensor")
        tabs.append(ev.imu_events(df["gyr_y"].to_numpy(dtype=float), float(df.attrs["rate"]), side))
    return ev.event_table(pd.concat(tabs).to_dict("records"))


def resolve_events(kin: Kinetics, events_from: str = "auto", imu: Path | None = None
                   ) -> tuple[pd.DataFrame, str, list[str], dict]:
    """HS / TO table for ``kin`` by ``events_from``; returns (table, method used, warnings, agreement)."""
    from gaitlab import events as ev

    if events_from not in EVENTS_FROM:
        raise InputError(kin.source, f"events_from {events_from!r}; expected one of {list(EVENTS_FROM)}",
                         field="events_from")
    warnings: list[str] = []
    agreement: dict = {}
    if events_from == "imu":
        if imu is None:
            raise InputError(kin.source, "events_from imu needs the synchronous foot-IMU recording (option imu / "
                             "--imu FILE)", field="imu")
        tab = imu_file_events(Path(imu))
        if len(kin.file_events):
            agreement = {"reference": "file", "imu": ev.agreement(kin.file_events, tab)}
        return tab, "imu", warnings, agreement
    if kin.trial is None:
        if events_from in ("forceplates", "markers"):
            raise InputError(kin.source, f"events_from {events_from} needs the recording; a gaitlab id output "
                             "directory only carries its events.csv", field="events_from")
        if not len(kin.file_events):
            raise InputError(kin.source / "events.csv", "no HS / TO events; expected the id stage's events.csv",
                             field="events")
        return kin.file_events, "file", warnings, agreement
    tab, method, warnings = ev.trial_events(kin.trial, events_from)
    agreement = ev.all_agreements(kin.trial)
    return tab, method, warnings, agreement


def select_sides(kin: Kinetics, side: str | None) -> list[str]:
    """Sides to analyse: ``side`` (left / right / both / None = every side with an ankle angle)."""
    if side in (None, "both", "all"):
        return [s for s in ("left", "right") if s in kin.angle]
    s = {"l": "left", "r": "right"}.get(str(side).lower(), str(side).lower())
    if s not in ("left", "right"):
        raise InputError(kin.source, f"side {side!r}; expected left, right or both", field="side")
    if s not in kin.angle:
        raise InputError(kin.source, f"no {s} ankle angle in the input; available: {sorted(kin.angle)}",
                         field="side")
    return [s]


# ================================================================================ figure
def events_figure(kin: Kinetics, sides: list[str], table: pd.DataFrame, path: Path) -> None:
    """Ankle angle (deg) and moment against time (s) with HS / FF / MDF / TO marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaitlab.io.atomic import save_figure

    has_m = any(s in kin.moment for s in sides)
    fig, axes = plt.subplots(2 if has_m else 1, 1, figsize=(9, 6 if has_m else 3.5), sharex=True, squeeze=False)
    colours = {"left": "tab:blue", "right": "tab:red"}
    marks = {"HS": "v", "FF": "o", "MDF": "^", "TO": "s"}
    ok = table[table["status"] == "ok"]
    for s in sides:
        t = kin.time
        series = [np.degrees(kin.angle[s])]
        if has_m and s in kin.moment:
            series.append(kin.moment[s])
        for ax, y in zip(axes[:, 0], series, strict=False):
            ax.plot(t, y, color=colours[s], lw=1.2, label=f"{s}" if ax is axes[0, 0] else None)
            for e, mk in marks.items():
                te = ok[ok["side"] == s][e].to_numpy(dtype=float)
                ax.plot(te, np.interp(te, t, y), mk, color=colours[s], ms=6, mfc="white")
    from matplotlib.lines import Line2D

    names = {"HS": "heel strike", "FF": "foot flat", "MDF": "max. dorsiflexion", "TO": "toe off"}
    handles = axes[0, 0].get_legend_handles_labels()[0] + [
        Line2D([], [], ls="none", marker=mk, color="k", mfc="white", ms=6, label=f"{e} {names[e]}")
        for e, mk in marks.items()]
    axes[0, 0].set_ylabel("ankle angle (deg)\ndorsiflexion +")
    if has_m:
        axes[1, 0].set_ylabel(f"ankle moment ({kin.moment_unit})\nplantarflexion +")
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].legend(handles=handles, ncol=len(handles), fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0),
                      frameon=False, handletextpad=0.3, columnspacing=1.0)
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    n_ok = {sd: int((ok["side"] == sd).sum()) for sd in sides}
    fig.suptitle("Ankle gait events on the accepted strides (" + ", ".join(f"{sd}: {n}" for sd, n in n_ok.items())
                 + ")", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


# ================================================================================ stage
def compute(input: Path, side: str | None = None, events_from: str = "auto", imu: Path | None = None,
            mass: float | None = None, max_stride: float = 3.0) -> tuple[Kinetics, list[str], pd.DataFrame,
                                                                         pd.DataFrame, str, list[str], dict]:
    """Read the input, resolve events and segment strides (shared with the stiffness stage)."""
    from gaitlab import phases as ph

    kin = load_input(Path(input), mass)
    sides = select_sides(kin, side)
    ev_tab, method, warnings, agreement = resolve_events(kin, events_from, imu)
    from gaitlab.events import sequence_problems

    warnings = warnings + sequence_problems(ev_tab)  # such strides are dropped below, with the reason
    table = ph.all_strides(ev_tab, kin.time, {s: kin.angle[s] for s in sides}, max_stride)
    for s in sides:
        n_ok = int(((table["side"] == s) & (table["status"] == "ok")).sum()) if len(table) else 0
        if n_ok == 0:
            warnings.append(f"{s}: no complete stride (HS, FF, MDF, TO, next HS) found")
        elif n_ok == 1:
            warnings.append(f"{s}: a single complete stride: no stride-to-stride SD (null in the summary)")
    return kin, sides, ev_tab, table, method, warnings, agreement


def agreement_checks(agreement: dict) -> list[dict]:
    """Checks: median |error| of each method vs the reference against the 20 ms target."""
    from gaitlab import events as ev

    checks = []
    ref = agreement.get("reference")
    for m, a in agreement.items():
        if m == "reference":
            continue
        for label in ("HS", "TO"):
            v = a[label]["median_abs_ms"]
            if v is None:
                continue
            checks.append({"name": f"events {m} vs {ref}: {label} median |error|", "measured": v,
                           "published": ev.MEDIAN_ERROR_TARGET_MS, "unit": "ms", "tolerance": "<= target",
                           "pass": bool(v <= ev.MEDIAN_ERROR_TARGET_MS),
                           "source": "issue 4 §1 target; O'Connor et al. 2007: FVA 16 ± 15 ms HS, 9 ± 15 ms TO"})
    return checks


def run(input: Path, outdir: Path, side: str | None = None, events_from: str = "auto", imu: Path | None = None,
        mass: float | None = None, max_stride: float = 3.0) -> dict:
    """Detect events and phases of ``input``; write events.csv, phases.csv, figures and results.json."""
    from gaitlab import phases as ph
    from gaitlab.io.atomic import write_csv, write_json

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    kin, sides, ev_tab, table, method, warnings, agreement = compute(input, side, events_from, imu, mass,
                                                                     max_stride)
    write_csv(outdir / "detected_events.csv", ev_tab)
    write_csv(outdir / "events.csv", ph.stride_events(table))
    write_csv(outdir / "phases.csv", table)
    events_figure(kin, sides, table, outdir / "events.png")
    results = {
        "input": str(input), "input_kind": kin.kind, "events_from": events_from, "events_method": method,
        "sides": ph.summary(table), "agreement": agreement,
        "checks": agreement_checks(agreement), "warnings": warnings + kin.notes,
        "figures": [{"file": "events.png", "caption": "Ankle angle and moment against time with HS, FF, MDF and "
                     f"TO of the accepted strides (events from {method})."}],
        "tables": [{"file": "events.csv", "caption": "HS, FF, MDF, TO per accepted stride (s)."},
                   {"file": "phases.csv", "caption": "Per stride: event times, CP/CD/PP/SW durations (s) and % "
                    "cycle; dropped strides with the reason."},
                   {"file": "detected_events.csv", "caption": f"HS / TO events used ({method})."}],
    }
    write_json(outdir / "results.json", results)
    return results

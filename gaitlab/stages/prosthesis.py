"""Stage: prosthesis models (AVSPA, SEA, admittance) simulated over a real gait.

``run(input, outdir, model="all"|"avspa"|"sea"|"admittance", mode=None)`` reads a gait (a
``gaitlab id`` output directory, or the leg2d reference when ``input`` is None), writes
``results.json``, CSV tables and PNG figures into ``outdir`` and returns the results dict.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitlab.errors import InputError

MODELS = ("avspa", "sea", "admittance")


def _check(name: str, measured: float, published: float, unit: str, tol: float, source: str,
           relative: bool = True) -> dict:
    ok = abs(measured - published) <= (tol * abs(published) if relative else tol)
    return {"name": name, "measured": measured, "published": published, "unit": unit,
            "tolerance": f"{tol * 100:g} %" if relative else f"{tol:g} {unit}", "pass": bool(ok), "source": source}


def _fig():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _avspa(rec, outdir: Path, modes: list[str]) -> tuple[dict, list, list, list]:
    from gaitlab.io.atomic import save_figure, write_csv
    from gaitlab.prosthesis import avspa

    plt = _fig()
    idf = avspa.identify_geometry()
    paper = avspa.identify_geometry(avspa.paper_model_targets())
    g = idf.geometry
    checks, figs, tables = [], [], []
    resid = {t.name: r for t, r in zip(idf.targets, idf.residual_pct, strict=True)}
    checks.append(_check("AVSPA eq.3 vs measured K_cp(35 mm) (only 14-35 mm point)", float(idf.model[1] * avspa.DEG),
                         avspa.K_RANGE_CP_NM_DEG[0], "N·m/deg", avspa.STIFFNESS_RMSE_14_35_PCT[0] / 100 * 2,
                         "AVSPA §IV.A, Fig. 8b (RMSE 7.7 % over 14-35 mm; tolerance 2x RMSE)"))
    checks.append(_check("AVSPA eq.3 vs measured K_cd(35 mm) (only 14-35 mm point)", float(idf.model[3] * avspa.DEG),
                         avspa.K_RANGE_CD_NM_DEG[0], "N·m/deg", avspa.STIFFNESS_RMSE_14_35_PCT[1] / 100 * 2,
                         "AVSPA §IV.A, Fig. 8b (RMSE 8.4 % over 14-35 mm; tolerance 2x RMSE)"))
    out = {"identified": {"a_m": g.a, "offset_m": g.offset, "rmse_pct": idf.rmse_pct, "residual_pct": resid,
                          "paper_model_fit": {"a_m": paper.geometry.a, "offset_m": paper.geometry.offset,
                                              "rmse_pct": paper.rmse_pct},
                          "model_error_at_0mm_pct": {"cp": float(idf.residual_pct[0]), "cd": float(idf.residual_pct[2]),
                                                     "published_cp": avspa.MODEL_ERROR_AT_0_PCT[0],
                                                     "published_cd": avspa.MODEL_ERROR_AT_0_PCT[1]},
                          "stiffness_range_Nm_rad": {s: [float(g.stiffness(avspa.ROLLER_TRAVEL_M, s)),
                                                         float(g.stiffness(0.0, s))] for s in ("cp", "cd")}},
           "modes": {}}
    cyc = rec.cycle(0)
    ev = cyc.strides[0].as_dict()
    fig_ta, axes = plt.subplots(1, len(modes), figsize=(4.2 * len(modes), 3.8), squeeze=False)
    fig_k, axk = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for j, mode in enumerate(modes):
        sim = avspa.simulate(cyc.time, cyc.angle, cyc.moment, ev, mode, g, mass=rec.mass)
        out["modes"][mode] = {k: v for k, v in sim.metrics.items()}
        out["modes"][mode]["torque_scale_per_Nm"] = sim.torque_scale
        write_csv(outdir / f"avspa_{mode}.csv", sim.frame())
        tables.append({"file": f"avspa_{mode}.csv",
                       "caption": f"AVSPA {mode}: angle/eq. angle (rad, dorsiflexion +), torque (N·m, "
                                  "plantarflexion +), stiffness (N·m/rad), roller (m) over one cycle"})
        ax = axes[0, j]
        ax.plot(np.degrees(sim.angle), sim.torque, label="AVSPA")
        ax.plot(np.degrees(sim.angle), sim.torque_desired, "--", color="grey", label="scaled gait")
        for name in ("HS", "FF", "HO", "TO"):
            i = min(int(round(sim.events[name] / (sim.time[1] - sim.time[0]))), sim.time.size - 1)
            ax.plot(np.degrees(sim.angle[i]), sim.torque[i], "o", ms=6)
            ax.annotate(name, (np.degrees(sim.angle[i]), sim.torque[i]), textcoords="offset points", xytext=(4, 4))
        ax.set_xlabel("ankle angle (deg, dorsiflexion +)")
        ax.set_ylabel("torque (N·m, plantarflexion +)")
        ax.set_title(mode)
        ax.legend(fontsize=8)
        axk[0].plot(sim.time, sim.stiffness, label=f"{mode}")
        axk[1].plot(sim.time, sim.roller * 1000, label=mode)
        axk[2].plot(sim.time, sim.torque, label=mode)
        if mode != "passive":
            checks.append(_check(f"AVSPA {mode} swing stiffening delay", sim.metrics["swing_delay_s"],
                                 avspa.SWING_STIFFENING_DELAY_S, "s", 1.0,
                                 "AVSPA §IV.E (HMI demo, different gait and command; tolerance 100 %)"))
            checks.append(_check(f"AVSPA {mode} stance stiffness RMSE", sim.metrics["stiffness_rmse_pct"],
                                 avspa.STANCE_STIFFNESS_RMSE_PCT, "%", 1.0,
                                 "AVSPA §IV.E (HMI demo: K linear in angle; here K = T/dtheta; tolerance 100 %)"))
    axk[0].plot(sim.time, sim.stiffness_desired, "k:", label="desired (clipped)")
    axk[0].set_ylabel("stiffness (N·m/rad)")
    axk[1].set_ylabel("roller travel (mm)")
    axk[2].set_ylabel("torque (N·m)")
    axk[2].set_xlabel("time from heel strike (s)")
    for a in axk:
        a.axvline(sim.events["TO"], color="grey", lw=0.8)
        a.legend(fontsize=8)
    fig_ta.tight_layout()
    fig_k.tight_layout()
    save_figure(fig_ta, outdir / "avspa_torque_angle.png")
    save_figure(fig_k, outdir / "avspa_stiffness_tracking.png")
    plt.close("all")
    figs += [{"file": "avspa_torque_angle.png", "caption": "AVSPA torque vs angle per mode, HS/FF/HO/TO marked"},
             {"file": "avspa_stiffness_tracking.png",
              "caption": "AVSPA stiffness vs desired, roller travel and torque over one cycle (TO = grey line)"}]
    warnings = []
    if out["modes"].get("semi-active", {}).get("tracked_fraction", 1.0) < 1.0:
        warnings.append("AVSPA: desired stiffness T/dtheta undefined for part of stance (|dtheta| < 1 deg or "
                        "torque and deflection of opposite sign); RMSE over the rest")
    return out, checks, figs, tables, warnings


def _sea(rec, outdir: Path) -> tuple[dict, list, list, list, list]:
    from scipy import signal

    from gaitlab.io.atomic import save_figure, write_csv
    from gaitlab.prosthesis import sea

    plt = _fig()
    s0, s1 = rec.strides[0].hs, rec.strides[-1].hs_next
    m = (rec.time >= s0) & (rec.time <= s1)
    dt = sea.demand_check(rec.time[m], rec.angle[m], rec.moment[m])
    plant = sea.published_plant()
    p = sea.poles(plant[1])
    pid = sea.closed_loop(sea.pid_tf(*sea.PID_GAINS))
    pd = sea.closed_loop(sea.pd_tf(*sea.PD_GAINS))
    bw = {"pid": sea.bandwidth_hz(pid), "pd": sea.bandwidth_hz(pd)}
    st_pid, st_pd = sea.step_info(pid, 0.3), sea.step_info(pd, 0.3)
    imp = sea.step_info(sea.rendered_impedance(), 0.2)
    sw = sea.step_info(sea.swing_position_loop(), 0.3)
    stance = np.zeros(rec.time.size, bool)
    for s in rec.strides:
        stance |= (rec.time >= s.hs) & (rec.time < s.to)
    params = sea.default_fsm_params(rec.moment, stance, rec.strides[0].hs_next - rec.strides[0].to)
    fsm = sea.simulate_fsm(rec.time[m], rec.angle[m], rec.moment[m], rec.heel_contact[m], rec.toe_contact[m], params)
    derived = sea.plant_from_components()
    out = {"plant_poles": [float(x) for x in p], "bandwidth_hz": bw,
           "overshoot_pct": {"pid": st_pid["overshoot_pct"], "pd": st_pd["overshoot_pct"]},
           "drivetrain": {"ratio": dt["ratio"], "rated_torque_Nm": dt["rated_torque_Nm"],
                          "rated_speed_rad_s": dt["rated_speed_rad_s"], "peak_torque_Nm": dt["peak_torque_Nm"],
                          "no_load_speed_rad_s": dt["no_load_speed_rad_s"], "meets_demand": dt["meets_demand"],
                          "pass": dt["pass"], "demand": dt["demand"], "envelope_margin_Nm": dt["envelope_margin_Nm"]},
           "plant_derived": {"num": derived[0], "den": derived[1], "poles": sea.poles(derived[1]),
                             "comparison": sea.plant_comparison()},
           "impedance_step": {k: imp[k] for k in ("final", "overshoot_pct", "rise_s", "settling_s")},
           "swing_p_step": {k: sw[k] for k in ("final", "overshoot_pct", "rise_s", "settling_s")},
           "fsm": {"params": {"tau_th_Nm": params.tau_th, "t_sw_s": params.t_sw, "k_cp": params.k_cp,
                              "k_cd": params.k_cd, "delta_tau_Nm": params.delta_tau},
                   **fsm.metrics, "timeline": [{"state": s, "t": t} for s, t in fsm.sequence()]}}
    src = "Robotica 2023"
    checks = [
        _check("SEA V.R.", dt["ratio"], sea.VR_PUBLISHED, "-", 0.0, f"{src} eq. 4"),
        _check("SEA rated joint torque", dt["rated_torque_Nm"], sea.T_RATED_JOINT_PUBLISHED, "N·m", 0.05,
               f"{src} eq. 5"),
        _check("SEA rated joint speed", dt["rated_speed_rad_s"], sea.OMEGA_RATED_JOINT_PUBLISHED, "rad/s", 0.07,
               f"{src} eq. 5"),
        _check("SEA peak joint torque", dt["peak_torque_Nm"], sea.T_PEAK_JOINT_PUBLISHED, "N·m", 0.01, f"{src} eq. 6"),
        _check("plant pole p1", float(p[0]), sea.PLANT_POLES_PUBLISHED[0], "rad/s", 0.005, f"{src} eq. 13"),
        _check("plant pole p2", float(p[1]), sea.PLANT_POLES_PUBLISHED[1], "rad/s", 0.005, f"{src} eq. 13"),
        _check("PID closed-loop bandwidth", bw["pid"], sea.BW_PID_HZ, "Hz", 0.05, f"{src} §5.1, Fig. 18"),
        _check("PD closed-loop bandwidth", bw["pd"], sea.BW_PD_HZ, "Hz", 0.05, f"{src} §5.1, Fig. 18"),
        _check("PID step overshoot", st_pid["overshoot_pct"], sea.OVERSHOOT_PID_PCT, "%", 5.0,
               f"{src} §5.1, Fig. 17 ('15 %' read from a figure)", relative=False),
    ]
    # figures: Bode, steps, FSM timeline
    w = np.logspace(0, 4, 600)
    fig, ax = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for name, tf in (("open loop G (eq. 12)", plant), ("closed loop PID", pid), ("closed loop PD", pd)):
        w_, mag, ph = signal.bode(signal.TransferFunction(*tf), w)
        ax[0].semilogx(w_ / (2 * np.pi), mag, label=name)
        ax[1].semilogx(w_ / (2 * np.pi), ph, label=name)
    ax[0].axhline(-3, color="grey", lw=0.7, ls=":")
    ax[0].set_ylabel("magnitude (dB)")
    ax[1].set_ylabel("phase (deg)")
    ax[1].set_xlabel("frequency (Hz)")
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, outdir / "sea_bode.png")
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    ax[0].plot(st_pid["time"], st_pid["response"], label="PID")
    ax[0].plot(st_pd["time"], st_pd["response"], label="PD")
    ax[0].set_title("torque loop step")
    ax[0].set_ylabel("spring torque / desired (-)")
    ax[1].plot(imp["time"], imp["response"])
    ax[1].set_title("impedance: torque per 1 rad step")
    ax[1].set_ylabel("torque (N·m)")
    ax[2].plot(sw["time"], sw["response"])
    ax[2].set_title("swing P position step")
    ax[2].set_ylabel("angle / target (-)")
    for a in ax:
        a.set_xlabel("time (s)")
    ax[0].legend()
    fig.tight_layout()
    save_figure(fig, outdir / "sea_steps.png")
    fig, ax = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ax[0].step(fsm.time, fsm.state, where="post")
    ax[0].set_yticks(range(len(sea.STATES)), sea.STATES)
    ax[0].set_ylabel("state")
    ax[1].plot(fsm.time, fsm.torque, label="spring torque")
    ax[1].plot(fsm.time, fsm.torque_desired, "--", label="desired")
    ax[1].plot(fsm.time, fsm.torque_reference, ":", label="gait moment")
    ax[1].set_ylabel("torque (N·m)")
    ax[1].legend(fontsize=8)
    ax[2].plot(fsm.time, np.degrees(fsm.angle), label="prosthesis")
    ax[2].plot(fsm.time, np.degrees(fsm.angle_reference), ":", label="gait")
    ax[2].set_ylabel("ankle angle (deg)")
    ax[2].set_xlabel("time (s)")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, outdir / "sea_fsm_timeline.png")
    plt.close("all")
    import pandas as pd

    k = slice(None, None, 10)
    write_csv(outdir / "sea_fsm.csv", pd.DataFrame({
        "time": fsm.time[k], "state": [sea.STATES[i] for i in fsm.state[k]], "angle": fsm.angle[k],
        "torque": fsm.torque[k], "torque_desired": fsm.torque_desired[k], "motor_torque": fsm.motor_torque[k]}))
    figs = [{"file": "sea_bode.png", "caption": "SEA Bode plots: open-loop plant eq. 12, PID and PD torque loops"},
            {"file": "sea_steps.png", "caption": "SEA step responses: torque loops, impedance, swing position"},
            {"file": "sea_fsm_timeline.png",
             "caption": "SEA finite-state machine over the strides: states, torque, angle"}]
    tables = [{"file": "sea_fsm.csv", "caption": "FSM simulation at 1 kHz: state, angle (rad), torques (N·m)"}]
    warnings = []
    if not dt["meets_demand"]:
        failed = [k for k, v in dt["pass"].items() if not v]
        warnings.append(f"SEA drivetrain does not meet this gait's demand: {', '.join(failed)}")
    return out, checks, figs, tables, warnings


def _admittance(rec, outdir: Path) -> tuple[dict, list, list, list, list]:
    import pandas as pd

    from gaitlab.io.atomic import save_figure, write_csv
    from gaitlab.prosthesis import admittance as ad
    from gaitlab.signal import resample

    plt = _fig()
    if not (rec.mass > 0):
        raise InputError(rec.source, "body mass unknown; expected 'mass' in results.json", field="mass")
    cycles = []
    for k in range(len(rec.strides)):
        c = rec.cycle(k)
        n = int(round(c.strides[0].duration * ad.SENSOR_RATE_HZ)) + 1
        tn = c.time[0] + np.arange(n) / ad.SENSOR_RATE_HZ
        cycles.append((resample(c.time, c.angle, tn), resample(c.time, c.moment, tn)))
    out = {"kd_Nm_deg": list(ad.KD_NM_DEG), "quasi_stiffness_Nm_deg": [], "quasi_stiffness_sd_Nm_deg": [],
           "per_cycle_Nm_deg": [], "n_cycles": len(cycles),
           "reference_quasi_stiffness_Nm_deg": [ad.midstance_quasi_stiffness(q, mm, ad.SENSOR_RATE_HZ) * ad.DEG
                                                for q, mm in cycles]}
    checks = []
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    rows = []
    for kd, (pub, _sd) in zip(ad.KD_NM_DEG, ad.QUASI_STIFFNESS_PUBLISHED, strict=True):
        run = ad.simulate(cycles, kd / ad.DEG, rec.mass)
        qs = np.array(run.quasi_stiffness) * ad.DEG
        out["quasi_stiffness_Nm_deg"].append(float(qs.mean()))
        out["quasi_stiffness_sd_Nm_deg"].append(float(qs.std(ddof=1)) if qs.size > 1 else 0.0)
        out["per_cycle_Nm_deg"].append(qs.tolist())
        checks.append(_check(f"admittance K_d={kd:g} quasi-stiffness vs K_d", float(qs.mean()), kd, "N·m/deg", 0.10,
                             "Karakasis et al. §III.A (tracking within 10 %)"))
        checks.append(_check(f"admittance K_d={kd:g} quasi-stiffness vs published", float(qs.mean()), pub, "N·m/deg",
                             0.10, "Karakasis et al. Table I"))
        n0 = cycles[0][0].size
        ax.plot(np.degrees(run.angle[:n0]), run.moment[:n0], label=f"K_d = {kd:g} N·m/deg")
        rows.append(pd.DataFrame({"kd_Nm_deg": kd, "time": run.time, "angle": run.angle, "angle_eq": run.angle_eq,
                                  "moment": run.moment}))
    ax.plot(np.degrees(cycles[0][0]), cycles[0][1], "k:", label="reference gait")
    ax.set_xlabel("ankle angle (deg, dorsiflexion +)")
    ax.set_ylabel("ankle moment (N·m, plantarflexion +)")
    ax.set_title("admittance control on 30 kN/m ground (first cycle)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, outdir / "admittance_moment_angle.png")
    plt.close("all")
    write_csv(outdir / "admittance.csv", pd.concat(rows, ignore_index=True))
    figs = [{"file": "admittance_moment_angle.png", "caption": "Admittance-controlled moment-angle loops per K_d"}]
    tables = [{"file": "admittance.csv", "caption": "Admittance runs: angle / eq. angle (rad), moment (N·m)"}]
    warnings = []
    if len(cycles) < 10:
        warnings.append(f"admittance: quasi-stiffness over {len(cycles)} cycles (paper: 175 steps)")
    return out, checks, figs, tables, warnings


def run(input: Path | str | None, outdir: Path | str, *, model: str = "all", mode: str | None = None,
        side: str = "r") -> dict:
    """Run the prosthesis models on a gait and write results.json, CSVs and figures into ``outdir``.

    Parameters
    ----------
    input : a ``gaitlab id`` output directory, the leg2d results CSV, or None (leg2d reference).
    outdir : output directory (created).
    model : "avspa", "sea", "admittance" or "all".
    mode : AVSPA mode ("passive", "semi-active", "active"); None runs all three.
    side : "l" or "r" for stage directories.
    """
    from gaitlab.io.atomic import write_json
    from gaitlab.prosthesis import avspa
    from gaitlab.prosthesis.gait_input import load_gait

    if model not in (*MODELS, "all"):
        raise InputError(None, f"model '{model}'; expected avspa, sea, admittance or all", field="model")
    if mode is not None and mode not in avspa.MODES:
        raise InputError(None, f"mode '{mode}'; expected passive, semi-active or active", field="mode")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rec = load_gait(input, side)
    if not rec.strides:
        raise InputError(rec.source, "no complete stride found; expected HS, TO and the next HS", field="events")
    res: dict = {"input": rec.source, "side": rec.side, "mass_kg": rec.mass, "n_strides": len(rec.strides),
                 "strides": [s.as_dict() for s in rec.strides], "checks": [], "warnings": list(rec.notes),
                 "figures": [], "tables": []}
    todo = MODELS if model == "all" else (model,)
    for name in todo:
        if name == "avspa":
            part, c, f, t, w = _avspa(rec, outdir, [mode] if mode else list(avspa.MODES))
        elif name == "sea":
            part, c, f, t, w = _sea(rec, outdir)
        else:
            part, c, f, t, w = _admittance(rec, outdir)
        res[name] = part
        res["checks"] += c
        res["figures"] += f
        res["tables"] += t
        res["warnings"] += w
    write_json(outdir / "results.json", res)
    return res

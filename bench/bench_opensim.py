"""Inverse dynamics against OpenSim (issue 3 §9): gaitlab's OpenSim route vs OpenSim's own solver, one run.

Data: opensim-models gait10dof18musc (dataset ``opensim``, files ``gait10dof18musc/...``):
``subject01.osim``, the IK coordinates ``subject01_walk_IK.mot`` (60 Hz, 151 frames), the ground
reactions applied as ``subject01_walk_grf.xml`` says (``subject01_walk_grf.mot``, 600 Hz), and from
``walk_Setup_ID.xml`` the time range (0–2.5 s: all 151 frames), the coordinate cutoff (6 Hz) and the
excluded forces (``Muscles``).  Times with ``time.perf_counter``, best of 3, one process, µs per
analysed frame.

OpenSim (the ``opensim`` 4.x Python package): ``InverseDynamicsSolver`` driven as
``InverseDynamicsTool::run`` (opensim-core 4.x) drives it — :class:`OpenSimSolverID`: the
ExternalLoads XML added to the model, the excluded forces disabled in the state, the coordinate
``Storage`` padded by ``n // 2``, ``lowpassIIR(cutoff)``, degrees -> radians, ``GCVSplineSet`` of
degree 5, the functions put in the state's q order, then per frame
``solve(state, functions, speed map, t)`` (q, u and u̇ from the splines, ExternalForce's GRF splines,
Simbody inverse dynamics).  Frames are solved at the ``.mot``'s own times, as gaitlab's; the tool
solves at the times of its resampled storage (≤ 1.5 µs off) — at those times this setup reproduces
the tool's ``.sto`` to 5e-9 N·m (checked once while writing this bench).  Output goes to a temporary
directory; logging is set to errors only and OpenSim's ``opensim.log`` file sink is removed (the
tool otherwise writes it into the working directory).

* ``opensim_id_us_per_frame`` — value: gaitlab's computation, :func:`gaitlab.opensim_id.coordinate_derivatives`
  (padding, Butterworth forward and back, quintic spline, derivatives) over the file, selection of
  the time range, :func:`gaitlab.opensim_id.generalized_forces` (knee-spline chain rule, forward
  kinematics, loads to joint frames, ``pinocchio.rnea`` per frame, projection).  Not timed: parsing
  the ``.osim``, building the Pinocchio model, reading the ``.mot``, degrees -> radians, reading the
  GRF and interpolating it at the frame times (``load_external_loads``).  Baseline: OpenSim's
  ``pad`` + ``lowpassIIR`` + degrees -> radians + ``GCVSplineSet`` + the per-frame solves.  Not
  timed: model parsing, ExternalLoads (GRF file and splines), ``initSystem``, reading and copying
  the ``Storage``.
* ``opensim_id_max_abs_diff`` — value: max |gaitlab − OpenSim (this run)| over the hip, knee and
  ankle generalized forces, both sides, N·m, gaitlab from its public entry point
  :func:`gaitlab.opensim_id.run_opensim_id`; baseline: the same against OpenSim's stored result
  ``subject01_walk_ID.sto`` (linearly interpolated at the frame times,
  :func:`gaitlab.opensim_id.compare_with_reference`).
* ``opensim_id_tool_us_per_frame`` — both routes from files to result: ``run_opensim_id`` (read
  ``.osim``, ``.mot``, ExternalLoads + GRF, build, compute; no reference) vs
  ``InverseDynamicsTool.run()`` (model from file, the same setup, writes its ``.sto`` into a temporary
  directory; its model summary on stdout is discarded).

When ``opensim`` is not importable or the dataset is absent every entry is ``None`` with the reason.
Run: ``.venv/bin/python -m bench.run bench_opensim`` (``GAITLAB_DATA`` set).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from bench.timing import best

REPEATS = 3
DATASET = "opensim"
FOLDER = "gait10dof18musc/"
FILES = {"osim": "subject01.osim", "mot": "subject01_walk_IK.mot", "grf": "subject01_walk_grf.mot",
         "xml": "subject01_walk_grf.xml", "setup": "walk_Setup_ID.xml", "sto": "subject01_walk_ID.sto"}
#: The OpenSim coordinates compared: hip, knee and ankle, both sides.
JOINT_COORDINATES = tuple(f"{c}_{s}" for s in "rl" for c in ("hip_flexion", "knee_angle", "ankle_angle"))
ENTRIES = {"opensim_id_us_per_frame": "us/frame", "opensim_id_max_abs_diff": "N·m",
           "opensim_id_tool_us_per_frame": "us/frame"}


def data_files() -> dict[str, Path]:
    """Paths of the gait10dof18musc files (``FILES`` keys).

    Raises
    ------
    gaitlab.errors.DatasetMissing
        ``GAITLAB_DATA`` unset or a file absent.
    """
    from gaitlab import datasets

    return {k: datasets.path(DATASET, FOLDER + v) for k, v in FILES.items()}


def import_opensim() -> Any:
    """The ``opensim`` module, logging errors only and without the ``opensim.log`` file sink.

    Raises
    ------
    ImportError
        ``opensim`` is not installed (``pip install .[bench]``).
    """
    import opensim

    opensim.Logger.setLevelString("error")
    opensim.Logger.removeFileSink()
    return opensim


@contextlib.contextmanager
def _stdout_discarded() -> Iterator[None]:
    """Send file descriptor 1 to /dev/null (OpenSim prints the model summary with C++ ``std::cout``)."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


class OpenSimSolverID:
    """OpenSim's inverse dynamics on a model, IK coordinates and ExternalLoads, as ``InverseDynamicsTool`` sets it up.

    Parameters
    ----------
    osim_path
        The ``.osim`` model.
    external_loads_xml
        ``ExternalLoads`` XML; its ``<datafile>`` is resolved by OpenSim relative to the XML.
    coordinates_mot
        IK coordinates (``.mot``; degrees when its header says so).
    excluded_forces
        Forces disabled in the state: ``"Muscles"``, ``"All"`` or force names (the setup's
        ``forces_to_exclude``).

    Attributes
    ----------
    coordinates : tuple of str
        Coordinate names, model coordinate-set order (the columns of :meth:`solve`).
    motion : tuple of str
        ``"_moment"`` (rotational) or ``"_force"`` per coordinate, OpenSim's result-column suffix.
    times : numpy.ndarray
        (n,) s, the ``.mot``'s times.
    """

    def __init__(self, osim_path: str | os.PathLike, external_loads_xml: str | os.PathLike,
                 coordinates_mot: str | os.PathLike, excluded_forces: tuple[str, ...] = ("Muscles",)) -> None:
        osim = import_opensim()
        self._osim = osim
        self.model = osim.Model(str(osim_path))
        self.model.addModelComponent(osim.ExternalLoads(str(external_loads_xml), True))
        self.state = self.model.initSystem()
        self._disable_forces(excluded_forces)
        cs = self.model.getCoordinateSet()
        coords = [cs.get(i) for i in range(cs.getSize())]
        self.coordinates = tuple(c.getName() for c in coords)
        self.motion = tuple("_moment" if c.getMotionType() == osim.Coordinate.Rotational else "_force" for c in coords)
        self._defaults = [c.getDefaultValue() for c in coords]
        self.q_index, self.u_index = self._state_indices(coords)
        nu = self.state.getNU()
        coord_of_u = {u: i for i, u in enumerate(self.u_index)}
        # for each u, the function (q slot) whose derivative it is (the tool's coordinatesToSpeedsIndexMap)
        speed_map = [self.q_index[coord_of_u[j]] for j in range(nu)]
        # identity map (no quaternions): the overload without it, as a StdVectorInt made here can clash with
        # another SWIG module's std::vector<int> type once that module (ezc3d) has made one in this process
        self._speed_map = None if speed_map == list(range(nu)) else osim.StdVectorInt(speed_map)
        self._coordinate_of_q = {q: i for i, q in enumerate(self.q_index)}
        self.solver = osim.InverseDynamicsSolver(self.model)
        self._storage = osim.Storage(str(coordinates_mot))
        column = osim.ArrayDouble()
        self._storage.getTimeColumn(column)
        self.times = np.array([column.get(i) for i in range(column.getSize())])

    def _disable_forces(self, excluded: tuple[str, ...]) -> None:
        forces = self.model.updForceSet()
        names = {forces.get(i).getName(): i for i in range(forces.getSize())}
        for name in excluded:
            if name.lower() == "muscles":
                muscles = self.model.updMuscles()
                for i in range(muscles.getSize()):
                    muscles.get(i).setAppliesForce(self.state, False)
            elif name.lower() == "all":
                for i in range(forces.getSize()):
                    forces.get(i).setAppliesForce(self.state, False)
            elif name in names:
                forces.get(names[name]).setAppliesForce(self.state, False)
            else:
                raise ValueError(f"excluded force {name!r} is not 'Muscles', 'All' or a force of the model")

    def _state_indices(self, coords: list[Any]) -> tuple[list[int], list[int]]:
        """Index in the state's Q and U of each coordinate, found by setting one coordinate at a time.

        The tool builds these maps from the system's state-variable index map
        (``createSystemYIndexMap``), which the Python package does not expose.  The Q order is the
        multibody-tree order (``hip_flexion_l`` before ``knee_angle_r`` in gait10dof18musc), not the
        coordinate-set order.
        """
        osim, s = self._osim, self.state
        nq, nu = s.getNQ(), s.getNU()
        q_index, u_index = [], []
        for c in coords:
            if c.getLocked(s):
                raise ValueError(f"coordinate {c.getName()} is locked; expected free coordinates")
            s.setQ(osim.Vector(nq, 0.0))
            s.setU(osim.Vector(nu, 0.0))
            clamped = c.getClamped(s)
            c.setClamped(s, False)
            c.setValue(s, 1.0, False)
            c.setSpeedValue(s, 1.0)
            c.setClamped(s, clamped)
            q, u = np.flatnonzero(s.getQ().to_numpy()), np.flatnonzero(s.getU().to_numpy())
            if q.size != 1 or u.size != 1:
                raise RuntimeError(f"coordinate {c.getName()}: expected one q and one u, found {q} / {u}")
            q_index.append(int(q[0]))
            u_index.append(int(u[0]))
        return q_index, u_index

    def fresh_storage(self) -> Any:
        """An in-memory copy of the coordinate ``Storage`` (``coordinate_functions`` modifies its argument)."""
        return self._osim.Storage(self._storage)

    def coordinate_functions(self, storage: Any, cutoff: float | None) -> Any:
        """The tool's coordinate processing: pad, low-pass, radians, quintic GCV splines in q order.

        Parameters
        ----------
        storage
            A coordinate ``Storage`` (from :meth:`fresh_storage`); padded and filtered in place.
        cutoff
            Low-pass cutoff, Hz, or ``None`` for no filtering.

        Returns
        -------
        opensim.FunctionSet
            One function per state q (a ``Constant`` of the default value for a coordinate absent
            from the file).
        """
        osim = self._osim
        if cutoff is not None:
            storage.pad(storage.getSize() // 2)
            storage.lowpassIIR(float(cutoff))
        if storage.isInDegrees():
            self.model.getSimbodyEngine().convertDegreesToRadians(storage)
        splines = osim.GCVSplineSet(5, storage)
        functions = osim.FunctionSet()
        for k in range(self.state.getNQ()):
            i = self._coordinate_of_q[k]
            name = self.coordinates[i]
            functions.cloneAndAppend(splines.get(name) if splines.contains(name) else osim.Constant(self._defaults[i]))
        return functions

    def solve(self, functions: Any, times: np.ndarray) -> np.ndarray:
        """Generalized forces at ``times`` from ``InverseDynamicsSolver.solve(state, functions[, speed map], t)``.

        Returns
        -------
        (n, n_coordinates) N·m (rotational) / N (translational), coordinate-set order, OpenSim's signs.
        """
        solve, s, sm = self.solver.solve, self.state, self._speed_map
        out = np.empty((len(times), len(self.coordinates)))
        cols = np.array(self.u_index)
        for i, t in enumerate(times):
            res = solve(s, functions, float(t)) if sm is None else solve(s, functions, sm, float(t))
            out[i] = res.to_numpy()[cols]
        return out

    def frame_times(self, t0: float, t1: float) -> np.ndarray:
        """The ``.mot`` times inside [t0, t1] s (the same 1e-9 s slack as gaitlab's route)."""
        t = self.times
        return t[(t >= t0 - 1e-9) & (t <= t1 + 1e-9)]

    def run(self, t0: float, t1: float, cutoff: float | None) -> dict[str, np.ndarray]:
        """Filter, spline and solve; ``{"time": (n,), "<coordinate>_moment" / "_force": (n,)}``."""
        times = self.frame_times(t0, t1)
        gen = self.solve(self.coordinate_functions(self.fresh_storage(), cutoff), times)
        out = {"time": times}
        out.update({c + m: gen[:, i] for i, (c, m) in enumerate(zip(self.coordinates, self.motion, strict=True))})
        return out


def _skipped(reason: str) -> dict[str, dict[str, Any]]:
    return {k: {"value": None, "unit": u, "baseline": None, "ratio": None, "note": f"skipped: {reason}"}
            for k, u in ENTRIES.items()}


def _tool_run(osim: Any, files: dict[str, Path], setup: Any, results_dir: Path) -> None:
    tool = osim.InverseDynamicsTool()
    tool.setModelFileName(str(files["osim"]))
    tool.setCoordinatesFileName(str(files["mot"]))
    tool.setExternalLoadsFileName(str(files["xml"]))
    tool.setLowpassCutoffFrequency(-1.0 if setup.cutoff is None else float(setup.cutoff))
    tool.setStartTime(setup.time_range[0])
    tool.setEndTime(setup.time_range[1])
    excluded = osim.ArrayStr()
    for name in setup.forces_to_exclude:
        excluded.append(name)
    tool.setExcludedForces(excluded)
    tool.setResultsDir(str(results_dir))
    tool.setOutputGenForceFileName("subject01_walk_ID.sto")
    with _stdout_discarded():
        if not tool.run():
            raise RuntimeError("InverseDynamicsTool.run() returned False")


def run() -> dict[str, dict[str, Any]]:
    try:
        files = data_files()
    except Exception as exc:  # DatasetMissing
        return _skipped(str(exc))
    try:
        osim = import_opensim()
    except ImportError as exc:
        return _skipped(f"opensim not importable ({exc}); pip install .[bench]")

    from gaitlab.io.opensim import read_storage
    from gaitlab.io.osim import read_id_setup, read_osim
    from gaitlab.opensim_id import (
        build_pinocchio_model,
        compare_with_reference,
        coordinate_derivatives,
        generalized_forces,
        load_external_loads,
        run_opensim_id,
    )

    setup = read_id_setup(files["setup"])
    (t0, t1), cutoff = setup.time_range, setup.cutoff

    # --- OpenSim: set up outside the timing, then filter + splines + per-frame solves
    ref = OpenSimSolverID(files["osim"], files["xml"], files["mot"], setup.forces_to_exclude)
    times = ref.frame_times(t0, t1)
    n = times.size
    best_os = best_os_solve = float("inf")
    for _ in range(REPEATS):
        storage = ref.fresh_storage()
        a = time.perf_counter()
        functions = ref.coordinate_functions(storage, cutoff)
        b = time.perf_counter()
        gen_os = ref.solve(functions, times)
        c = time.perf_counter()
        best_os, best_os_solve = min(best_os, c - a), min(best_os_solve, c - b)

    # --- gaitlab: the same frames, computation only
    model = read_osim(files["osim"])
    pm = build_pinocchio_model(model)
    df, header = read_storage(files["mot"])
    t_all = df["time"].to_numpy(dtype=float)
    in_degrees = str(header.get("inDegrees", "no")).strip().lower() == "yes"
    q_all = np.column_stack([np.deg2rad(df[c].to_numpy(dtype=float))
                             if in_degrees and model.coordinates[c].motion == "rotational"
                             else df[c].to_numpy(dtype=float) for c in pm.coordinates])
    sel = (t_all >= t0 - 1e-9) & (t_all <= t1 + 1e-9)
    loads, _ = load_external_loads(files["xml"], t_all[sel])
    best_gl = best_gl_solve = float("inf")
    for _ in range(REPEATS):
        a = time.perf_counter()
        q, qd, qdd = coordinate_derivatives(t_all, q_all, cutoff)
        q, qd, qdd = q[sel], qd[sel], qdd[sel]
        b = time.perf_counter()
        gen_gl = generalized_forces(pm, q, qd, qdd, loads)
        c = time.perf_counter()
        best_gl, best_gl_solve = min(best_gl, c - a), min(best_gl_solve, c - b)
    if not np.array_equal(t_all[sel], times):
        raise RuntimeError("gaitlab and OpenSim frame times differ")

    # --- agreement: gaitlab's public route vs OpenSim this run and vs the stored .sto
    table, _ = run_opensim_id(files["mot"], files["xml"], files["osim"], t0=t0, t1=t1, cutoff=cutoff)
    cols = [f"{c}_moment" for c in JOINT_COORDINATES]
    g = table[cols].to_numpy()
    o = gen_os[:, [ref.coordinates.index(c) for c in JOINT_COORDINATES]]
    d_live = np.abs(g - o)
    vs_sto = compare_with_reference(table, files["sto"])
    d_sto = max(vs_sto[c]["max_abs"] for c in cols)
    sto, _ = read_storage(files["sto"])
    d_os_sto = max(float(np.max(np.abs(np.interp(times, sto["time"], sto[c]) - o[:, k]))) for k, c in enumerate(cols))
    composed = float(np.max(np.abs(gen_gl[:, [pm.coordinates.index(c) for c in JOINT_COORDINATES]] - g)))
    rms_live = float(np.sqrt(np.mean(d_live ** 2, axis=0)).max())
    worst = cols[int(np.argmax(d_live.max(axis=0)))]

    # --- whole routes from files
    t_route = best(lambda: run_opensim_id(files["mot"], files["xml"], files["osim"], t0=t0, t1=t1, cutoff=cutoff),
                   REPEATS)
    with tempfile.TemporaryDirectory(prefix="gaitlab-bench-opensim-") as tmp:
        t_tool = best(lambda: _tool_run(osim, files, setup, Path(tmp)), REPEATS)

    us = 1e6 / n
    where = (f"gait10dof18musc, {n} frames {times[0]:g}-{times[-1]:g} s, cutoff {cutoff} Hz, "
             f"opensim {osim.__version__}")
    return {
        "opensim_id_us_per_frame": {
            "value": best_gl * us, "unit": "us/frame", "baseline": best_os * us, "ratio": best_gl / best_os,
            "note": f"computation only, best of {REPEATS}: gaitlab coordinate_derivatives + generalized_forces "
                    f"(GRF already interpolated at the frames) vs OpenSim InverseDynamicsSolver as the tool drives "
                    f"it: Storage pad + lowpassIIR + deg->rad + GCVSplineSet(5) + per-frame "
                    f"solve(state, functions, speed map, t) (GRF splines built at initSystem, not timed); "
                    f"the per-frame part alone: gaitlab generalized_forces {best_gl_solve * us:.4g} vs "
                    f"OpenSim solve {best_os_solve * us:.4g} us/frame; {where}"},
        "opensim_id_max_abs_diff": {
            "value": float(d_live.max()), "unit": "N·m", "baseline": float(d_sto), "ratio": float(d_live.max() / d_sto),
            "note": f"max |gaitlab run_opensim_id - OpenSim| over hip/knee/ankle, both sides: vs OpenSim's solver "
                    f"this run (value; worst {worst}, largest RMS {rms_live:.2g} N·m) and vs the stored "
                    f"subject01_walk_ID.sto (baseline); OpenSim this run vs the .sto: {d_os_sto:.2g} N·m (the "
                    f"tool solves at its resampled times, <= 1.5 us off, and prints 8 digits); the timed "
                    f"gaitlab composition equals run_opensim_id to {composed:.2g} N·m; {where}"},
        "opensim_id_tool_us_per_frame": {
            "value": t_route * us, "unit": "us/frame", "baseline": t_tool * us, "ratio": t_route / t_tool,
            "note": f"whole route from files, best of {REPEATS}: gaitlab run_opensim_id (read .osim/.mot/"
                    f"ExternalLoads + GRF, build, filter, ID, joint table) vs OpenSim InverseDynamicsTool.run() "
                    f"(model from file, same setup, .sto written to a temporary directory); {where}"},
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run(), indent=2))

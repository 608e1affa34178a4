"""Echo-control ANN: windows, gradients, scikit-learn cross-check, persistence, streaming, stage and CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from gaitlab import echo, echo_settings
from gaitlab.errors import DatasetMissing, InputError
from gaitlab.stages import echo as stage

OPENSENSE_MAP = "tibia_r = 00B4227D\ntibia_l = 00B421ED\ncalcn_r = 00B421EF\ncalcn_l = 00B421E6\n"


def gait_like(n: int = 2400, rate: float = 80.0, period: float = 1.1, seed: int = 0):
    """Left angle: a few harmonics with slowly varying stride time; right: left half a stride later,
    slightly distorted, plus noise (rad)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    phase = 2 * np.pi * np.cumsum(1 + 0.03 * np.sin(2 * np.pi * t / 17)) / rate / period

    def ang(ph):
        return 0.15 * np.sin(ph) + 0.08 * np.sin(2 * ph + 0.5) + 0.04 * np.sin(3 * ph + 1.0)

    left = ang(phase)
    right = 1.1 * ang(phase - np.pi) + 0.02 + rng.normal(0, 0.005, n)
    return left, right


# -------------------------------------------------------------------------------------- windows
def test_windows_are_causal_and_stay_inside_the_range():
    x = np.arange(20.0)
    y = 100 + np.arange(20.0)
    X, Y, t = echo.make_windows(x, y, window=4, horizon=2, start=5, stop=15)
    assert t[0] == 8 and t[-1] == 12  # inputs 5..8 first, target 14 last
    np.testing.assert_array_equal(X[0], [5, 6, 7, 8])
    np.testing.assert_array_equal(Y, 100 + t + 2)
    assert X.min() >= 5 and (t + 2).max() < 15
    split = echo.Split.chronological(200, 0.7)
    _, _, ttr = echo.make_windows(np.zeros(200), np.zeros(200), 40, 0, 0, split.n_train)
    _, _, tte = echo.make_windows(np.zeros(200), np.zeros(200), 40, 0, split.n_train, 200)
    assert ttr.max() == 139 and (tte - 39).min() == 140 and tte.max() == 199  # no window crosses the split


# ------------------------------------------------------------------------------------ gradients
def test_gradient_matches_finite_differences():
    """Central differences (h = 1e-6) vs backpropagation, with dropout masks and L2: relative error < 1e-6."""
    rng = np.random.default_rng(3)
    params = echo.init_params([6, 5, 4, 1], rng)
    params = [p + rng.normal(0, 0.1, p.shape) for p in params]  # non-zero biases
    X, y = rng.normal(size=(9, 6)), rng.normal(size=9)
    masks = [(rng.random((9, 5)) < 0.8) / 0.8, (rng.random((9, 4)) < 0.8) / 0.8]
    for m in (None, masks):
        _, grads = echo.loss_and_grad(params, X, y, m, l2=0.3)
        for p, g in zip(params, grads, strict=True):
            num = np.zeros_like(p)
            for idx in np.ndindex(p.shape):
                old = p[idx]
                p[idx] = old + 1e-6
                lp, _ = echo.loss_and_grad(params, X, y, m, l2=0.3)
                p[idx] = old - 1e-6
                lm, _ = echo.loss_and_grad(params, X, y, m, l2=0.3)
                p[idx] = old
                num[idx] = (lp - lm) / 2e-6
            assert np.abs(num - g).max() <= 1e-6 * max(1.0, np.abs(num).max())


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_matches_scikit_learn_mlp_without_dropout():
    """Same windows, same architecture (2x128 ReLU), Adam lr 1e-3, batch 64, no dropout, no early stopping,
    150 epochs: test RMSE of gaitlab's MLP within 30 % (+0.2 deg) of scikit-learn's MLPRegressor; both far
    better than predicting the mean.  Tolerance: different random streams, so weights differ."""
    from sklearn.neural_network import MLPRegressor

    left, right = gait_like()
    split = echo.Split.chronological(len(left), 0.7)
    Xtr, ytr, _ = echo.make_windows(left, right, 40, 0, 0, split.n_train)
    Xte, yte, _ = echo.make_windows(left, right, 40, 0, split.n_train, split.n)
    cfg = echo.EchoConfig(dropout=0.0, max_epochs=150, patience=1000, validation_fraction=0.0, seed=1)
    ours = echo.EchoMLP(cfg).fit(Xtr, ytr)
    mx, sx, my, sy = ours.x_mean_, ours.x_std_, ours.y_mean_, ours.y_std_
    sk = MLPRegressor(hidden_layer_sizes=(128, 128), activation="relu", solver="adam", alpha=0.0, batch_size=64,
                      learning_rate_init=1e-3, max_iter=150, shuffle=True, random_state=1, tol=0.0,
                      n_iter_no_change=10_000)
    with echo.single_thread_blas():  # small matrices: one BLAS thread is several times faster
        sk.fit((Xtr - mx) / sx, (ytr - my) / sy)
    r_ours = np.degrees(echo.rmse(ours.predict(Xte), yte))
    r_sk = np.degrees(echo.rmse(sk.predict((Xte - mx) / sx) * sy + my, yte))
    r_mean = np.degrees(echo.rmse(np.full_like(yte, ytr.mean()), yte))
    print(f"gaitlab {r_ours:.3f} deg, scikit-learn {r_sk:.3f} deg, mean predictor {r_mean:.3f} deg")
    assert abs(r_ours - r_sk) <= 0.3 * r_sk + 0.2, (r_ours, r_sk)
    assert r_ours < 0.2 * r_mean and r_sk < 0.2 * r_mean


# -------------------------------------------------------------------------------- determinism
def test_deterministic_for_a_seed_and_dropout_only_in_training():
    left, right = gait_like(1200)
    X, y, _ = echo.make_windows(left, right, 40)
    cfg = echo.EchoConfig(max_epochs=5, seed=7)
    a, b = echo.EchoMLP(cfg).fit(X, y), echo.EchoMLP(cfg).fit(X, y)
    c = echo.EchoMLP(echo.EchoConfig(max_epochs=5, seed=8)).fit(X, y)
    for pa, pb, pc in zip(a.params_, b.params_, c.params_, strict=True):
        np.testing.assert_array_equal(pa, pb)
        assert not np.array_equal(pa, pc) or pa.ndim == 1
    np.testing.assert_array_equal(a.predict(X), a.predict(X))  # no dropout at prediction
    assert len(a.history_["val"]) == a.n_epochs_ and 1 <= a.best_epoch_ <= 5


def test_early_stopping_keeps_the_best_validation_epoch():
    left, right = gait_like(1500)
    X, y, _ = echo.make_windows(left, right, 40)
    m = echo.EchoMLP(echo.EchoConfig(max_epochs=300, patience=5, seed=0)).fit(X, y)
    val = np.array(m.history_["val"])
    assert m.best_epoch_ == int(np.argmin(val)) + 1
    assert m.n_epochs_ == min(300, m.best_epoch_ + 5)


# ----------------------------------------------------------------------------------- baselines
def test_stride_period_and_phase_shift_are_exact_on_a_periodic_signal():
    rate, period = 80.0, 1.2
    t = np.arange(2000) / rate
    x = np.sin(2 * np.pi * t / period) + 0.3 * np.sin(4 * np.pi * t / period)
    assert abs(echo.stride_period(x, rate) - period) < 0.01 * period
    y = np.interp(t - period / 2, t, x)
    idx = np.arange(200, 2000)
    pred = echo.phase_shift_predict(x, idx, period, rate)
    assert echo.rmse(pred, y[idx]) < 1e-3


def test_ridge_recovers_a_linear_window_map():
    rng = np.random.default_rng(0)
    x = rng.normal(size=3000)
    w = rng.normal(size=8)
    X, _, t = echo.make_windows(x, None, 8)
    y_full = np.zeros_like(x)
    y_full[t] = X @ w + 0.5
    _, Y, _ = echo.make_windows(x, y_full, 8)
    r = echo.RidgeWindows(alphas=(1e-8,), gap=7).fit(X, Y)
    np.testing.assert_allclose(r.predict(X), Y, atol=1e-6)


# ------------------------------------------------------------------------------ training recipe
def test_training_set_augments_only_the_fitting_part():
    """Mirrored and time-warped windows come from samples before the last fitting target (never from the
    early-stopping validation part), idle windows are dropped, and the real windows are unchanged."""
    left, right = gait_like(1600)
    left[:300] = right[:300] = 0.01  # standing start
    cfg = echo.EchoConfig(mirror=True, time_warp=(0.9, 1.1), idle_deg=2.0)
    X, Y, t, (Xe, Ye) = echo.training_set(left, right, cfg, 1200)
    assert t.min() >= 300  # no all-still window kept
    X0, Y0, t0 = echo.make_windows(left, right, 40, 0, 0, 1200)
    keep = np.isin(t0, t)
    np.testing.assert_array_equal(X, X0[keep])
    n_fit, n_val = cfg.fit_split(t.size)
    end = t[n_fit - 1] + 1  # samples [.., end) feed the fitting part
    # mirror without warping: exactly the windows of (right -> left) over the fitting span
    Xm, Ym, _ = echo.make_windows(right, left, 40, 0, int(t[0] - 39), int(end))
    assert Xe.shape[0] > 2 * n_fit
    mirrored = {tuple(np.round(r, 12)) for r in Xm}
    assert sum(tuple(np.round(r, 12)) in mirrored for r in Xe) == Xm.shape[0]
    val_values = set(np.round(left[t[-n_val] - 39:], 12)) | set(np.round(right[t[-n_val] - 39:], 12))
    fit_values = set(np.round(left[:end], 12)) | set(np.round(right[:end], 12))
    # unwarped extra samples are all from the fitting span; warped ones interpolate inside it
    assert np.all((Xe >= min(left[:end].min(), right[:end].min()) - 1e-12)
                  & (Xe <= max(left[:end].max(), right[:end].max()) + 1e-12))
    assert not (set(np.round(Xm.ravel(), 12)) & (val_values - fit_values))
    m = echo.EchoMLP(echo.EchoConfig(max_epochs=3, mirror=True)).fit(X, Y, extra=(Xe, Ye))
    assert m.n_extra_ == Xe.shape[0] and m.n_fit_ == n_fit


def test_time_warp_resamples_at_the_given_speed():
    x = np.arange(11.0)
    np.testing.assert_allclose(echo._warped(x, 2.0), [0, 2, 4, 6, 8, 10])
    np.testing.assert_allclose(echo._warped(x, 0.5)[:3], [0, 0.5, 1.0])


def test_ensemble_is_the_mean_of_its_members_and_round_trips(tmp_path):
    """An ensemble of 3 seeds predicts the mean of the three networks; batch, controller and saved model agree."""
    left, right = gait_like(900)
    X, y, t = echo.make_windows(left, right, 40)
    ens = echo.EchoMLP(echo.EchoConfig(max_epochs=3, ensemble=3, seed=4)).fit(X, y)
    singles = [echo.EchoMLP(echo.EchoConfig(max_epochs=3, seed=s)).fit(X, y) for s in (4, 5, 6)]
    for a, b in zip(ens.members_, [m.params_ for m in singles], strict=True):
        for pa, pb in zip(a, b, strict=True):
            np.testing.assert_array_equal(pa, pb)
    np.testing.assert_allclose(ens.predict(X), np.mean([m.predict(X) for m in singles], axis=0), atol=1e-12)
    ctl = echo.EchoController(ens)
    est = np.array([ctl.step(v) for v in left])
    np.testing.assert_allclose(est[t], ens.predict(X), atol=1e-12)
    stage.save_model(tmp_path / "e", ens, echo.RidgeWindows().fit(X, y), {})
    back, _, meta = stage.load_model(tmp_path / "e")
    assert meta["n_members"] == 3 and len(back.members_) == 3
    np.testing.assert_array_equal(back.predict(X), ens.predict(X))


def test_l2_shrinks_weights_and_refit_uses_the_chosen_epochs():
    left, right = gait_like(1200)
    X, y, _ = echo.make_windows(left, right, 40)
    plain = echo.EchoMLP(echo.EchoConfig(max_epochs=8, patience=100, seed=1)).fit(X, y)
    decayed = echo.EchoMLP(echo.EchoConfig(max_epochs=8, patience=100, seed=1, l2=30.0)).fit(X, y)
    norm = [sum(float(np.sum(W ** 2)) for W in m.params_[0::2]) for m in (plain, decayed)]
    assert norm[1] < 0.5 * norm[0]
    refit = echo.EchoMLP(echo.EchoConfig(max_epochs=8, patience=100, seed=1, refit=True)).fit(X, y)
    assert refit.best_epoch_ == plain.best_epoch_  # same early-stopping run chooses the epochs ...
    assert not np.array_equal(refit.params_[0], plain.params_[0])  # ... then all windows are trained on


def test_window_sweep_scores_every_window_on_the_same_targets():
    """Analytic: right = left half a stride (0.55 s = 44 samples) later.  The phase shift is near exact; the
    ridge model reaches it once its window covers the lag (>= 45 samples) and not before."""
    left, right = gait_like(1500, period=1.1)
    right = np.interp(np.arange(1500) - 44, np.arange(1500), left)
    split = echo.Split.chronological(1500, 0.7)
    sw = echo.window_sweep(left, right, 80.0, echo.EchoConfig(max_epochs=2), split, windows=(20, 60), seeds=(0,))
    assert sw["n_test"] == 1500 - split.n_train - 59 and abs(sw["half_stride_samples"] - 44) < 2
    assert sw["phase_shift_rmse_deg"] < 0.5
    r20, r60 = sw["rows"]
    assert r60["ridge_rmse_deg"] < 0.2 < 1.0 < r20["ridge_rmse_deg"]
    assert echo.sweep_warnings({**sw, "crossover_window": 60}, 40)[0].startswith("window sweep: the ANN beats")


def test_stage_refuses_bad_recipe(tmp_path):
    with pytest.raises(InputError, match="unknown training options"):
        echo_settings.stage_config(None, 80.0, 40, 0, 0, "left", 10, 0.7, {"dropout": 0.5})
    with pytest.raises(InputError, match="time_warp factors"):
        echo_settings.stage_config(None, 80.0, 40, 0, 0, "left", 10, 0.7, {"time_warp": [3.0]})
    cfg = echo_settings.stage_config(None, 80.0, 40, 0, 0, "left", 10, 0.7,
                                     {"mirror": True, "time_warp": [0.9], "l2": 1})
    assert cfg.mirror and cfg.time_warp == (0.9,) and cfg.l2 == 1.0 and cfg.window == echo.WINDOW_AVSPA


# --------------------------------------------------------------------------- streaming controller
def test_controller_steps_equal_batch_prediction():
    left, right = gait_like(900)
    X, y, t = echo.make_windows(left, right, 40)
    m = echo.EchoMLP(echo.EchoConfig(max_epochs=3)).fit(X, y)
    ctl = echo.EchoController(m, gain=100.0, offset=5.0)
    buf = ctl._buf
    est = np.array([ctl.step(v) for v in left])
    assert ctl._buf is buf and ctl.ready
    np.testing.assert_allclose(est[t], m.predict(X), rtol=0, atol=1e-12)
    ctl.reset()
    first = ctl.step(left[0])
    assert not ctl.ready
    np.testing.assert_allclose(first, m.predict(np.full((1, 40), left[0]))[0], atol=1e-12)
    assert ctl.stiffness(0.1) == pytest.approx(15.0)


def test_stiffness_command_is_linear_and_clipped():
    a = np.array([-0.2, 0.0, 0.1])
    np.testing.assert_allclose(echo.stiffness_command(a, 50.0, 10.0), [0.0, 10.0, 15.0])
    np.testing.assert_allclose(echo.stiffness_command(a, 50.0, 10.0, k_min=2.0, k_max=12.0), [2.0, 10.0, 12.0])
    assert echo.stiffness_command(0.1, 50.0, 10.0) == pytest.approx(15.0)


# ---------------------------------------------------------------------------------- model files
def test_model_files_round_trip_and_refuse_bad_files(tmp_path):
    left, right = gait_like(1200)
    X, y, _ = echo.make_windows(left, right, 40)
    m = echo.EchoMLP(echo.EchoConfig(max_epochs=3, horizon=0)).fit(X, y)
    r = echo.RidgeWindows().fit(X, y)
    npz = stage.save_model(tmp_path / "m", m, r, {"training": {"sha256": "x"}})
    assert npz.name == "m.npz" and (tmp_path / "m.json").is_file()
    with np.load(npz, allow_pickle=False) as z:
        assert all(z[k].dtype.kind in "fiu" for k in z.files)
        assert json.loads(z["config_json"].tobytes())["window"] == 40
    m2, r2, meta = stage.load_model(tmp_path / "m.json")
    np.testing.assert_array_equal(m2.predict(X), m.predict(X))
    np.testing.assert_array_equal(r2.predict(X), r.predict(X))
    assert meta["format_version"] == echo.MODEL_FORMAT_VERSION and meta["config"]["window"] == 40
    bad = json.loads((tmp_path / "m.json").read_text())
    bad["config"]["window"] = 41
    (tmp_path / "m.json").write_text(json.dumps(bad))
    with pytest.raises(InputError, match="config stored in the npz differs"):
        stage.load_model(tmp_path / "m")
    bad["config"]["window"] = 40
    bad["format_version"] = 99
    (tmp_path / "m.json").write_text(json.dumps(bad))
    with pytest.raises(InputError, match="format_version"):
        stage.load_model(tmp_path / "m")
    (tmp_path / "m.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="unreadable npz"):
        stage.load_model(tmp_path / "m")
    with pytest.raises(InputError, match="missing model file"):
        stage.load_model(tmp_path / "absent")


# --------------------------------------------------------------------------------- real recording
@pytest.fixture(scope="module")
def opensense_run(tmp_path_factory):
    from gaitlab import datasets

    try:
        d = datasets.path("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt").parent
    except DatasetMissing as exc:
        pytest.skip(f"xsens_opensense not available: {exc}")
    out = tmp_path_factory.mktemp("echo")
    smap = out / "opensense.map"
    smap.write_text(OPENSENSE_MAP)
    # the paper's configuration on the Awinda walk (docs/methods/echo.md keeps this result as measured)
    res = stage.run(d, out / "stage", sensor_map=smap, preset="avspa", window_sweep=(40, 64), learning_curve=())
    return d, smap, out, res


def test_stage_on_xsens_opensense(opensense_run):
    """Reference run on xsens_opensense (24 s, bilateral ankle-foot angles from shank + foot sensors, 80 Hz).
    Published AVSPA §IV.E: 1.8 deg / 6 % on a different subject; here the ANN must beat ridge regression
    on the same windows and stay within 1.5x the half-stride phase shift (measured: 6.90 vs 6.42 deg,
    ridge 8.30 deg, seed 0); the comparison with the phase shift is reported in the checks."""
    _, _, out, res = opensense_run
    d = out / "stage"
    assert (d / "results.json").is_file() and (d / "echo_model.npz").is_file() and (d / "echo_test.png").is_file()
    saved = json.loads((d / "results.json").read_text())
    assert saved["rmse_deg"] == pytest.approx(res["rmse_deg"], rel=1e-8)
    assert res["rate"] == 80.0 and res["n_train"] > 1000 and res["n_test"] > 400
    assert res["rmse_deg"] < res["baselines"]["ridge_rmse_deg"]
    assert res["rmse_deg"] < 1.5 * res["baselines"]["phase_shift_rmse_deg"]
    assert 1.2 < res["period_s"] < 1.7  # stride period of the OpenSense walk (autocorrelation)
    assert {c["name"] for c in res["checks"]} == {"echo ANN RMSE", "echo ANN RMSE % of angle range"}
    beat = {c["name"]: c for c in res["baseline_checks"]}
    assert beat["ANN beats ridge regression"]["pass"]
    assert beat["ANN beats half-stride phase shift"]["margin_deg"] == pytest.approx(
        res["baselines"]["phase_shift_rmse_deg"] - res["rmse_deg"])
    assert all(set(c) >= {"name", "measured", "published", "unit", "tolerance", "pass", "source"}
               for c in res["checks"])
    assert {f["file"] for f in res["figures"]} == {"echo_test.png", "echo_training.png", "echo_window_sweep.png",
                                                   "echo_test_stretch.png"}
    sw = res["window_sweep"]
    assert [r["window"] for r in sw["rows"]] == [40, 64] and 50 < sw["half_stride_samples"] < 65
    beats = [r["window"] for r in sw["rows"] if r["ann_rmse_deg"] < sw["phase_shift_rmse_deg"]]
    assert sw["crossover_window"] == (beats[0] if beats else None)
    said = [w for w in res["warnings"] if w.startswith("window sweep")]
    assert bool(said) == (sw["crossover_window"] is None or sw["crossover_window"] > 40)


def test_cli_evaluate_recognises_the_training_recording(opensense_run):
    from gaitlab.cli import cli

    d, smap, out, res = opensense_run
    runner = CliRunner()
    r = runner.invoke(cli, ["echo", "evaluate", str(out / "stage" / "echo_model"), str(d), "--sensor-map",
                            str(smap), "--json"])
    assert r.exit_code == 0, r.output
    j = json.loads(r.output)
    assert set(j) == {"rmse_deg", "rmse_pct_range", "baselines", "n_train", "n_test", "rate"}
    assert j["n_train"] == res["n_train"] and j["n_test"] == res["n_test"]
    assert j["rmse_deg"] == pytest.approx(res["rmse_deg"], rel=1e-9)
    r = runner.invoke(cli, ["echo", "predict", str(out / "stage" / "echo_model.npz"), str(d), "--sensor-map",
                            str(smap), "-o", str(out / "pred")])
    assert r.exit_code == 0, r.output
    import pandas as pd

    est = pd.read_csv(out / "pred" / "estimates.csv")
    assert {"time_s", "estimate_rad", "right_true_rad", "stiffness_nm_per_rad"} <= set(est.columns)
    assert len(est) > 1800 and np.all(np.isfinite(est.to_numpy()))


def test_cli_train_writes_model_and_errors_are_one_line(tmp_path, opensense_run):
    from gaitlab.cli import main

    d, smap, _, _ = opensense_run
    with pytest.raises(SystemExit) as exc:
        main(["echo", "train", str(d), "-o", str(tmp_path / "m"), "--max-epochs", "3"])
    assert exc.value.code == 3  # directory without a sensor map
    with pytest.raises(SystemExit) as exc:
        main(["echo", "evaluate", str(tmp_path / "nothing"), str(d), "--sensor-map", str(smap)])
    assert exc.value.code == 3
    from gaitlab.cli import cli

    r = CliRunner().invoke(cli, ["echo", "train", str(d), "--sensor-map", str(smap), "-o", str(tmp_path / "m"),
                                 "--max-epochs", "3", "--json"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "m.npz").is_file() and json.loads(r.stdout)["n_train"] > 0
    assert "gaitlab: warning: only" in r.stderr  # 24 s of data: the small-training-set warning


def test_stage_refuses_bad_options(tmp_path):
    with pytest.raises(InputError, match="unknown echo options"):
        stage.run(tmp_path, tmp_path / "o", windw=3)
    with pytest.raises(InputError, match="no such file"):
        stage.run(tmp_path / "absent.c3d", tmp_path / "o")
    with pytest.raises(InputError, match="input side"):
        stage.train(tmp_path, tmp_path / "m", input_side="middle")


def test_pig_c3d_input(shared, tmp_path):
    """PiG_Motion3_FF stores LAnkleAngles / RAnkleAngles (MANIFEST): both ankles are read in rad."""
    p = shared("btkdata", "PiG/PiG_Motion3_FF.c3d")
    bil = stage.load_bilateral(p)
    assert bil.kind == "pig" and bil.rate == 100.0
    for side in ("left", "right"):
        a = np.degrees(bil.angle[side])
        assert len(a) == 293 and -40 < np.nanmin(a) < 0 < np.nanmax(a) < 40


@pytest.mark.parametrize("hidden", [(16,), (8, 8, 8)])
def test_stacked_ensemble_controller_matches_predict_for_any_depth(hidden):
    """The controller's stacked ensemble (first layers side by side, batched hidden layers) is the members' mean."""
    left, right = gait_like(600)
    X, y, t = echo.make_windows(left, right, 30)
    ens = echo.EchoMLP(echo.EchoConfig(window=30, hidden=hidden, max_epochs=2, ensemble=4)).fit(X, y)
    ctl = echo.EchoController(ens)
    est = np.array([ctl.step(v) for v in left])
    np.testing.assert_allclose(est[t], ens.predict(X), atol=1e-12)


def _strides(lengths: list[tuple[int, int]], bump: np.ndarray) -> np.ndarray:
    """Strides of -0.3·cos(2πφ) + b·sin²(πφ) (minimum at φ 0, maximum at 0.5, continuous), halves ``(n1, n2)``
    samples long."""
    parts = []
    for (n1, n2), b in zip(lengths, bump, strict=True):
        phi = np.r_[0.5 * np.arange(n1) / n1, 0.5 + 0.5 * np.arange(n2) / n2]
        parts.append(-0.3 * np.cos(2 * np.pi * phi) + b * np.sin(np.pi * phi) ** 2)
    return np.concatenate(parts)


def test_oracle_references_know_the_strides_timing():
    """Strides of one shape with irregular timing (halves 30-50 samples): both oracle references, which place a
    sample by the target's own marks, reproduce it; a stride-to-stride change of shape shows up as its known RMS."""
    rng = np.random.default_rng(0)
    lengths = [(int(a), int(b)) for a, b in rng.integers(30, 51, (30, 2))]
    y = _strides(lengths, np.zeros(30))
    starts = np.cumsum([0] + [a + b for a, b in lengths])
    mins, maxs = echo.stride_marks(y, 1.0, 80.0)
    np.testing.assert_array_equal(mins, starts[1:-1])  # the first minimum (sample 0) has no left side
    np.testing.assert_array_equal(maxs, starts[1:-2] + [a for a, _ in lengths[1:-1]])
    n_train = int(starts[20])
    t = np.arange(n_train, len(y))
    ref = echo.oracle_estimates(y, t, 80.0, 1.0, [(y, n_train)])
    ok = np.isfinite(ref["template"])
    assert ok.sum() > 0.8 * t.size and np.array_equal(ok, np.isfinite(ref["previous_stride"]))
    for key in ("template", "previous_stride"):
        assert np.max(np.abs(ref[key][ok] - y[t][ok])) < 2e-3  # linear interpolation of 30+ samples per half
    y2 = _strides(lengths, np.where(np.arange(30) % 2 == 0, 0.0, 0.06))  # every other stride 0.06 rad higher
    ref2 = echo.oracle_estimates(y2, t, 80.0, 1.0, [(y2, n_train)])
    ok2 = np.isfinite(ref2["previous_stride"])
    err = ref2["previous_stride"][ok2] - y2[t][ok2]
    # the previous stride always has the other bump: error ±0.06·sin²(πφ), RMS 0.06·sqrt(3/8) over uniform φ
    np.testing.assert_allclose(np.sqrt(np.mean(err ** 2)), 0.06 * np.sqrt(3 / 8), rtol=0.02)
    assert not np.isfinite(echo.oracle_estimates(y, np.array([5]), 80.0, 1.0, [(y, n_train)])["previous_stride"][0])


def test_other_side_template_uses_the_input_marks_plus_the_training_delay():
    """A target that is the input delayed by exactly 40 samples: the other side's marks plus the measured delay
    place the template as well as the target's own marks do; when the target's maximum comes up to 3 samples
    earlier or later than the input's says (stride to stride), only its own marks place it exactly."""
    rng = np.random.default_rng(1)
    lengths = [(int(a), int(b)) for a, b in rng.integers(35, 46, (30, 2))]
    x = _strides(lengths, np.zeros(30))
    y = np.r_[np.full(40, x[0]), x[:-40]]
    n_train = 1500
    t = np.arange(n_train, len(x) - 100)
    own = echo.oracle_estimates(y, t, 80.0, 1.0, [(y, n_train)])["template"]
    other = echo.other_side_template(x, y, t, 80.0, 1.0, n_train)
    ok = np.isfinite(own) & np.isfinite(other)
    assert ok.sum() > 0.9 * t.size
    assert np.max(np.abs(other[ok] - y[t][ok])) < 2e-3 and np.max(np.abs(own[ok] - y[t][ok])) < 2e-3
    # the same target strides, each with its maximum moved by -3 ... +3 samples (stride length unchanged)
    jitter = rng.integers(-3, 4, 30)
    yj = np.r_[np.full(40, x[0]), _strides([(a + j, b - j) for (a, b), j in zip(lengths, jitter, strict=True)],
                                            np.zeros(30))[:len(x) - 40]]
    own_j = echo.oracle_estimates(yj, t, 80.0, 1.0, [(yj, n_train)])["template"]
    other_j = echo.other_side_template(x, yj, t, 80.0, 1.0, n_train)
    ok = np.isfinite(own_j) & np.isfinite(other_j)

    def rms(a: np.ndarray) -> float:
        return float(np.sqrt(np.mean((a[ok] - yj[t][ok]) ** 2)))

    assert rms(own_j) < 2e-3 < 0.01 < rms(other_j)

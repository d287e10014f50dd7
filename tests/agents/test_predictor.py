"""The learned success model: training, its file format, and its uses as a policy and ranking."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agents import offline
from agents.predictor import FitConfig, GraspTable, fit_model, split_objects
from analytic_planner.learned import MODEL_FEATURES, load_model, save_model
from sawyer_grasp_common.errors import InputError

FAST = FitConfig(hidden=(16,), epochs=300, seed=0)


def synthetic(n_objects: int = 20, per_object: int = 40, seed: int = 1) -> GraspTable:
    """Success is a known, noisy function of one feature (robust force closure, column 3):
    P = sigmoid(12 (rfc - 0.5)); the other features are noise. Scenes of 4 candidates."""
    rng = np.random.default_rng(seed)
    n = n_objects * per_object
    X = rng.normal(size=(n, len(MODEL_FEATURES)))
    X[:, 3] = rng.uniform(0, 1, n)
    y = rng.uniform(size=n) < 1 / (1 + np.exp(-12 * (X[:, 3] - 0.5)))
    objects = np.repeat([f"obj{k}" for k in range(n_objects)], per_object)
    scores = {
        "gravity_resistance": rng.uniform(1, 10, n),  # unrelated to success
        "ferrari_canny": rng.uniform(0, 0.02, n),
        "robust_force_closure": X[:, 3].copy(),
    }
    return GraspTable(X, y, objects, np.arange(n) // 4, np.arange(n) % 4, scores)


@pytest.fixture(scope="module")
def model_and_data() -> tuple[object, GraspTable]:
    data = synthetic()
    return fit_model(data, FAST, {"data": "synthetic"}), data


def test_the_model_ranks_by_the_feature_success_depends_on(model_and_data: tuple) -> None:
    from scipy.stats import spearmanr

    model, _ = model_and_data
    grid = np.zeros((50, len(MODEL_FEATURES)))
    grid[:, 3] = np.linspace(0, 1, 50)
    p = model.predict(grid)
    assert spearmanr(p, grid[:, 3]).statistic > 0.95
    assert p[0] < 0.2 and p[-1] > 0.8
    assert model.record["heldout_auc"] > 0.8  # the generating function's AUC is about 0.9


def test_training_is_reproducible_with_a_seed(model_and_data: tuple) -> None:
    model, data = model_and_data
    again = fit_model(data, FAST, {"data": "synthetic"})
    for a, b in zip(model.weights, again.weights, strict=True):
        np.testing.assert_array_equal(a, b)
    other = fit_model(data, replace(FAST, seed=1), {"data": "synthetic"})
    assert not np.array_equal(model.weights[0], other.weights[0])


def test_calibration_matches_the_generating_probabilities(model_and_data: tuple) -> None:
    model, _ = model_and_data
    rfc = np.linspace(0.05, 0.95, 10)
    grid = np.zeros((10, len(MODEL_FEATURES)))
    grid[:, 3] = rfc
    truth = 1 / (1 + np.exp(-12 * (rfc - 0.5)))
    assert np.abs(model.predict(grid) - truth).max() < 0.2


def test_held_out_objects_are_whole_objects() -> None:
    objects = np.repeat(["a", "b", "c", "d", "e"], 3)
    held = split_objects(objects, 0.4, seed=0)
    for name in "abcde":
        assert len(set(held[objects == name])) == 1
    assert held.sum() == 6


def test_model_file_round_trip_and_layout_check(model_and_data: tuple, tmp_path: Path) -> None:
    model, data = model_and_data
    path = tmp_path / "m.npz"
    save_model(model, path)
    loaded = load_model(path)
    np.testing.assert_array_equal(loaded.predict(data.X), model.predict(data.X))
    assert loaded.record["data"] == "synthetic"
    other = replace(model, feature_names=(*MODEL_FEATURES[:-1], "extent_w"))
    save_model(other, path)
    with pytest.raises(InputError, match=r"trained on features v1 .*retrain"):
        load_model(path)
    with pytest.raises(InputError, match=r"takes \(n, 20\) features"):
        model.predict(np.zeros((3, 17)))
    path.write_text("not a model")
    with pytest.raises(InputError, match="not a success-model file"):
        load_model(path)


def test_offline_selection_follows_the_score(model_and_data: tuple) -> None:
    model, data = model_and_data
    results = {r.policy: r for r in offline.compare(data, {"predictor": model})}
    # success depends on robust force closure only: its top-1 and the model's beat gravity's
    assert results["analytic:robust_force_closure"].rate > results["analytic:gravity"].rate + 0.1
    assert results["predictor"].rate > results["analytic:gravity"].rate + 0.1
    for r in results.values():
        assert r.rate <= results["oracle"].rate
    assert abs(results["analytic:gravity"].auc - 0.5) < 0.1


def test_the_learned_metric_needs_a_model(capsys: pytest.CaptureFixture[str]) -> None:
    from sawyer_grasp_cli import main

    out = "/tmp/never-written-plan.json"
    assert main(["plan", "--object", "cube", "--metric", "learned", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "--metric learned needs --model" in err and "Traceback" not in err
    assert not Path(out).exists()


def test_plan_ranks_by_the_model(model_and_data: tuple, tmp_path: Path) -> None:
    """A model that rates wide grasps high makes plan choose the widest ones."""
    import json

    from sawyer_grasp_cli import main

    model, _ = model_and_data
    w = np.zeros((len(MODEL_FEATURES), 1))
    w[4, 0] = 5.0  # the width feature
    wide = replace(
        model,
        weights=[w],
        biases=[np.zeros(1)],
        mean=np.zeros(len(MODEL_FEATURES)),
        std=np.ones(len(MODEL_FEATURES)),
        temperature=1.0,
    )
    save_model(wide, tmp_path / "wide.npz")
    args = ["plan", "--object", "pawn", "--candidates", "200", "--top", "3", "--seed", "0"]
    assert (
        main(
            [
                *args,
                "--metric",
                "learned",
                "--model",
                str(tmp_path / "wide.npz"),
                "--out",
                str(tmp_path / "p.json"),
            ]
        )
        == 0
    )
    plan = json.loads((tmp_path / "p.json").read_text())
    widths = [g["width"] for g in plan["grasps"]]
    p = plan["learned"]["success"]
    assert p == sorted(p, reverse=True)
    assert main([*args, "--metric", "ferrari_canny", "--out", str(tmp_path / "q.json")]) == 0
    others = [g["width"] for g in json.loads((tmp_path / "q.json").read_text())["grasps"]]
    assert min(widths) >= max(others) - 1e-9 or np.mean(widths) > np.mean(others)


@pytest.mark.slow
def test_the_predictor_policy_runs_an_episode(model_and_data: tuple, tmp_path: Path) -> None:
    from agents.evaluate import evaluate

    model, _ = model_and_data
    save_model(model, tmp_path / "m.npz")
    result = evaluate(f"predictor:{tmp_path / 'm.npz'}", "bundled", 2, seed=0)
    assert len(result.success) == 2


def test_the_shipped_model_loads_with_its_record() -> None:
    from analytic_planner.learned import LAYOUTS

    model = load_model("shipped")
    assert model.record["command"].startswith("sawyer-grasp predictor")
    assert 0.5 < model.record["heldout_auc"] <= 1.0
    assert model.feature_names in LAYOUTS
    p = model.predict(np.zeros((2, len(model.feature_names))))
    assert p.shape == (2,) and np.all((p > 0) & (p < 1))


def test_data_too_small_to_validate_is_refused() -> None:
    """Three objects: the one held out has only failures, so its Brier score would be 0.000
    and its AUC nan; no model is made from that."""
    data = synthetic(n_objects=3, per_object=8)
    held = split_objects(data.objects, FAST.holdout, FAST.seed)
    y = data.y.copy()
    y[held] = False
    y[~held] = np.arange(int((~held).sum())) % 2 == 0
    with pytest.raises(InputError, match="held-out objects' 8 rows are all failures"):
        fit_model(data._replace(y=y), FAST, {"data": "tiny"})


def test_the_temperature_is_fitted_on_the_held_out_objects(model_and_data: tuple) -> None:
    """Calibration is fitted on rows the network never trained on: the model's temperature is
    the fit on the held-out objects' raw logits. On its own training rows the network is over
    confident in a different amount (here a temperature of about 0.5 against 0.8)."""
    from agents.predictor import fit_temperature

    model, data = model_and_data
    held = split_objects(data.objects, FAST.holdout, FAST.seed)
    z = model.logits(data.X)
    on_held = fit_temperature(z[held], data.y[held])
    on_training = fit_temperature(z[~held], data.y[~held])
    assert model.temperature == pytest.approx(on_held, rel=1e-5)
    assert abs(on_training - on_held) > 0.1 * on_held


def test_over_confident_logits_get_a_temperature_above_one() -> None:
    """Labels drawn from sigmoid(z / 3): the fit recovers T = 3 (not 1/3), and sigmoid(z / T)
    has a lower log loss on fresh draws than the raw logits."""
    from agents.predictor import fit_temperature

    rng = np.random.default_rng(5)

    def draws(n: int) -> tuple[np.ndarray, np.ndarray]:
        z = rng.normal(0.0, 4.0, n)
        return z, rng.uniform(size=n) < 1 / (1 + np.exp(-z / 3.0))

    z, y = draws(20000)
    t = fit_temperature(z, y)
    assert t == pytest.approx(3.0, rel=0.1)
    z2, y2 = draws(20000)

    def log_loss(scale: float) -> float:
        return float(np.mean(np.logaddexp(0.0, z2 / scale) - y2 * z2 / scale))

    assert log_loss(t) < log_loss(1.0) - 0.05


def test_reliability_bins_by_hand() -> None:
    """Ten bins: 0.0, 0.05 and 0.095 in the first (eleven bins would move 0.095 up), 0.15
    twice in the second, 0.85 alone in the ninth, 0.95 and exactly 1.0 in the last (the top
    edge belongs to it; a cap one bin lower would merge the ninth into it); empty bins are
    left out."""
    from agents.predictor import reliability

    p = np.array([0.05, 0.15, 0.15, 0.95, 1.0, 0.0, 0.095, 0.85])
    labels = np.array([0, 1, 0, 1, 1, 0, 0, 0])
    assert reliability(p, labels) == [
        {"predicted": pytest.approx(0.145 / 3), "observed": 0.0, "count": 3},
        {"predicted": pytest.approx(0.15), "observed": 0.5, "count": 2},
        {"predicted": pytest.approx(0.85), "observed": 0.0, "count": 1},
        {"predicted": pytest.approx(0.975), "observed": 1.0, "count": 2},
    ]


def test_a_probability_on_a_bin_edge_goes_to_the_bin_above() -> None:
    from agents.predictor import reliability

    rows = reliability(np.array([0.25, 0.5, 0.74]), np.array([1, 0, 1]), bins=4)
    assert [r["count"] for r in rows] == [1, 2]
    assert rows[0]["predicted"] == 0.25 and rows[1]["observed"] == 0.5


def _geometry_model(model: object, column: str, weight: float) -> object:
    """A one-layer model of the geometry layout that rates only ``column``."""
    from analytic_planner.learned import GEOMETRY_MODEL_FEATURES

    f = len(GEOMETRY_MODEL_FEATURES)
    w = np.zeros((f, 1))
    w[GEOMETRY_MODEL_FEATURES.index(column), 0] = weight
    return replace(
        model,  # type: ignore[type-var]
        weights=[w],
        biases=[np.zeros(1)],
        mean=np.zeros(f),
        std=np.ones(f),
        temperature=1.0,
        feature_names=GEOMETRY_MODEL_FEATURES,
    )


def test_plan_gives_a_geometry_model_what_the_pads_meet(
    model_and_data: tuple, tmp_path: Path
) -> None:
    """A model rating only the pads' lesser cover: each planned grasp's P(success) is the
    sigmoid of its cover, measured again here on the plan's poses (the object upright)."""
    import json

    import meshes
    from analytic_planner.gripper import GripperSpec
    from analytic_planner.pad_geometry import GEOMETRY_NAMES, pad_geometry
    from sawyer_grasp_cli import main

    model, _ = model_and_data
    save_model(_geometry_model(model, "pad_cover_min", 4.0), tmp_path / "g.npz")
    assert load_model(tmp_path / "g.npz").uses_geometry
    args = ["plan", "--object", "pawn", "--candidates", "200", "--top", "3", "--seed", "0"]
    out = tmp_path / "p.json"
    assert (
        main([*args, "--metric", "learned", "--model", str(tmp_path / "g.npz"), "--out", str(out)])
        == 0
    )
    plan = json.loads(out.read_text())
    T = np.array([g["T_obj_tip"] for g in plan["grasps"]])
    cover = pad_geometry(meshes.load("pawn").mesh, T, np.eye(3), GripperSpec())[
        :, GEOMETRY_NAMES.index("pad_cover_min")
    ]
    expected = 1 / (1 + np.exp(-4.0 * cover))
    assert plan["learned"]["success"] == pytest.approx(expected.tolist(), abs=1e-9)


@pytest.mark.slow
def test_the_env_offer_gives_a_geometry_model_the_believed_pose(model_and_data: tuple) -> None:
    """The geometry of each offered candidate under the pose the attempt is aimed with (the
    believed one: the policy cannot see the true one; the geometry features depend only on
    which way is up, which the env's yaw and x-y calibration error leave as it is)."""
    from agents.policies import offer_inputs
    from analytic_planner.pad_geometry import pad_geometry
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    model, _ = model_and_data
    geo = _geometry_model(model, "height", 1.0)
    env = SawyerGraspEnv(EnvConfig(objects="bundled"))
    try:
        env.reset(seed=6)  # the nozzle on its side
        X = offer_inputs(geo, env)
        T_obj_tip = np.array([o["T_obj_tip"] for o in env.offered])
        believed = pad_geometry(env.simulator.mesh, T_obj_tip, env._T_believed[:3, :3])
        upright = pad_geometry(env.simulator.mesh, T_obj_tip, np.eye(3))
        base = offer_inputs(model, env)
    finally:
        env.close()
    assert X.shape == (len(T_obj_tip), 35) and np.array_equal(X[:, :20], base)
    assert np.allclose(X[:, 20:], believed, atol=1e-9)
    assert not np.allclose(X[:, 20:], upright, atol=1e-3)  # the resting pose matters

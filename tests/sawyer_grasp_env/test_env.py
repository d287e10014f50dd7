"""SawyerGrasp-v0 conformance: checkers, determinism, isolation, vector envs, bad actions."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sawyer_grasp_env  # noqa: F401  (registers SawyerGrasp-v0)

CUBE_ONLY = {"objects": "bundled"}


def _make(**kw: object) -> gym.Env:  # type: ignore[type-arg]
    return gym.make("SawyerGrasp-v0", **kw)


@pytest.mark.parametrize("mode", ["select_residual", "select", "residual"])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(mode: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _make(action_mode=mode)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()


def test_depth_observations() -> None:
    env = _make(obs_mode="depth", depth_size=32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert obs["depth"].shape == (32, 32, 1) and 0 < obs["depth"].min() < obs["depth"].max() <= 1
    env.close()


def _rollout(env: gym.Env, seed: int, actions: list[np.ndarray]) -> list[tuple]:  # type: ignore[type-arg]
    obs, _ = env.reset(seed=seed)
    out = [(obs.copy(),)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.copy(), r, term, trunc, info["is_success"], info["reward_terms"]))
        if term or trunc:
            obs, _ = env.reset()
            out.append((obs.copy(),))
    return out


def _same(a: list[tuple], b: list[tuple]) -> bool:  # type: ignore[type-arg]
    return all(
        all(
            np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
            for x, y in zip(s, t, strict=True)
        )
        for s, t in zip(a, b, strict=True)
    )


def test_same_seed_same_actions_same_rollout() -> None:
    env = _make()
    actions = [np.random.default_rng(i).uniform(-1, 1, 14).astype(np.float32) for i in range(4)]
    first = _rollout(env, 11, actions)
    second = _rollout(env, 11, actions)
    assert _same(first, second)
    assert not _same(first, _rollout(env, 12, actions))
    env.close()


def test_seeded_reset_after_history_equals_fresh_seeded_reset() -> None:
    fresh = _make()
    obs_fresh, _ = fresh.reset(seed=5)
    used = _make()
    used.reset(seed=99)
    for _ in range(3):
        used.step(used.action_space.sample())
        used.reset()
    obs_used, _ = used.reset(seed=5)
    np.testing.assert_array_equal(obs_used, obs_fresh)
    a = np.zeros(14, dtype=np.float32)
    a[0] = 1
    assert fresh.step(a)[1:4] == used.step(a)[1:4]
    fresh.close()
    used.close()


def test_two_instances_do_not_interfere() -> None:
    a_alone, b_alone = _make(), _make(top_k=4, action_mode="select")
    ra = _rollout(a_alone, 3, [np.eye(14, dtype=np.float32)[0]] * 2)
    rb = _rollout(b_alone, 4, [np.int64(1)] * 2)
    a, b = _make(), _make(top_k=4, action_mode="select")
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=4)
    inter_a, inter_b = [(oa.copy(),)], [(ob.copy(),)]
    for _ in range(2):
        for env, log, act in (
            (a, inter_a, np.eye(14, dtype=np.float32)[0]),
            (b, inter_b, np.int64(1)),
        ):
            obs, r, term, trunc, info = env.step(act)
            log.append((obs.copy(), r, term, trunc, info["is_success"], info["reward_terms"]))
            if term or trunc:
                obs, _ = env.reset()
                log.append((obs.copy(),))
    assert _same(ra, inter_a) and _same(rb, inter_b)
    clients_a = {s.client._client for s in a.unwrapped.objects.sims.values()}  # type: ignore[attr-defined]
    clients_b = {s.client._client for s in b.unwrapped.objects.sims.values()}  # type: ignore[attr-defined]
    assert clients_a and clients_b and not clients_a & clients_b
    for env in (a_alone, b_alone, a, b):
        env.close()


def test_reward_terms_sum_and_success_info() -> None:
    env = _make(place=True)
    env.reset(seed=2)
    a = np.zeros(14, dtype=np.float32)
    a[0] = 1
    _, reward, terminated, _, info = env.step(a)
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    assert terminated and isinstance(info["is_success"], bool)
    assert set(info) >= {"chosen", "scores", "lift_height", "failure", "reward_terms", "is_success"}
    env.close()


def test_invalid_selection_is_a_failed_attempt() -> None:
    env = _make(action_mode="select", max_attempts=2)
    env.reset(seed=0)
    env.unwrapped._slots = env.unwrapped._slots[:2]  # type: ignore[attr-defined]
    env.unwrapped._slot_info = env.unwrapped._slot_info[:2]  # type: ignore[attr-defined]
    assert env.unwrapped.action_masks().tolist() == [True, True] + [False] * 6  # type: ignore[attr-defined]
    _, reward, terminated, _, info = env.step(np.int64(5))
    assert reward == -0.1 and not terminated and info["failure"] == "invalid candidate"
    env.close()


@pytest.mark.parametrize(
    ("mode", "action", "match"),
    [
        ("select_residual", np.full(14, np.nan, dtype=np.float32), "finite"),
        ("select_residual", np.full(14, 2.0, dtype=np.float32), r"\[-1, 1\]"),
        ("select_residual", np.zeros(3, dtype=np.float32), "shape"),
        ("select", np.int64(8), "integer in"),
        ("residual", np.zeros(14, dtype=np.float32), "shape"),
    ],
)
def test_bad_actions_raise_clear_errors(mode: str, action: np.ndarray, match: str) -> None:
    env = _make(action_mode=mode)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(action)
    env.close()


def test_render_rgb_array_headless() -> None:
    env = _make(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 5
    env.close()


def test_async_vector_env_and_sb3_subproc() -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    env_id = "sawyer_grasp_env:SawyerGrasp-v0"  # workers import the package themselves
    vec = gym.vector.AsyncVectorEnv([lambda: gym.make(env_id) for _ in range(2)])
    obs, _ = vec.reset(seed=[0, 1])
    assert obs.shape == (2, 144)
    _, rewards, terms, _, _ = vec.step(vec.action_space.sample())
    assert rewards.shape == (2,) and terms.all()
    vec.close()
    sb3 = make_vec_env(env_id, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    sb3.reset()
    _, rewards, _dones, infos = sb3.step(np.stack([sb3.action_space.sample() for _ in range(2)]))
    assert rewards.shape == (2,) and all("is_success" in i for i in infos)
    sb3.close()


def test_object_sets() -> None:
    from sawyer_grasp_env.candidates import object_files

    test, train = object_files("random_urdfs:test"), object_files("random_urdfs:train")
    assert len(test) == 100 and len(train) == 900
    assert all(f.parent.name.endswith("0") for f in test)
    assert not {f.parent.name for f in test} & {f.parent.name for f in train}
    with pytest.raises(ValueError, match="split"):
        object_files("random_urdfs:val")
    with pytest.raises(ValueError, match="directory"):
        object_files("/nonexistent/folder")


def test_directory_of_meshes_and_random_urdfs(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import trimesh

    trimesh.creation.box((0.04, 0.05, 0.06)).export(tmp_path / "box.stl")
    trimesh.creation.cylinder(radius=0.025, height=0.08).export(tmp_path / "can.obj")
    env = _make(objects=str(tmp_path))
    names = {env.reset(seed=s)[1]["object"] for s in range(6)}
    assert names == {"box", "can"}
    env.close()
    env = _make(objects="random_urdfs:test", top_k=4)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["object"].endswith("0")
    env.close()


def test_gravity_scores_follow_the_episodes_resting_pose() -> None:
    """The offered candidates' gravity resistance is for gravity along the world -z of this
    episode's resting pose, about the mesh's centre of mass (recomputed here from the env's
    public outputs), not the upright value of the course convention."""
    from analytic_planner.config import GraspConfig
    from analytic_planner.gravity import gravity_resistance
    from meshes.mass import center_of_mass

    env = _make(objects="bundled")
    base = env.unwrapped
    tilted = 0
    for seed in range(40):
        env.reset(seed=seed)
        T = base._T_believed  # yaw error only: the same gravity direction as the true pose
        cands = base.objects.candidates[base._current]
        mesh = base.objects.meshes[base._current]
        g_obj = T[:3, :3].T @ np.array([0.0, 0.0, -1.0])
        if g_obj[2] > -0.99:
            tilted += 1
        cfg = GraspConfig(
            gravity_direction=tuple(g_obj), center_of_mass=tuple(center_of_mass(mesh))
        )
        for info in base._slot_info[:3]:
            i = info["index"]
            expected = gravity_resistance(cands.points[i], cands.normals[i], cfg)
            np.testing.assert_allclose(info["gravity_resistance"], expected, rtol=1e-6)
    env.close()
    assert tilted >= 5  # the check covered objects lying on their side


def test_believed_pose_carries_the_configured_calibration_error() -> None:
    """The robot aims at a believed object pose off the true one by pose_noise per table axis
    (and yaw_noise about z), as an AR-tag calibration would be."""
    env = _make(objects="bundled")
    base = env.unwrapped
    cfg = base.config
    shifts, yaws = [], []
    for seed in range(50):
        env.reset(seed=seed)
        T_true = base.objects.sims[base._current].T_world_obj0
        T_b = base._T_believed
        shifts.append(T_b[:3, 3] - T_true[:3, 3])
        R = T_b[:3, :3] @ T_true[:3, :3].T
        yaws.append(np.arctan2(R[1, 0], R[0, 0]))
    env.close()
    shifts = np.asarray(shifts)
    np.testing.assert_allclose(shifts[:, :2].std(), cfg.pose_noise, rtol=0.25)
    np.testing.assert_allclose(shifts[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.std(yaws), cfg.yaw_noise, rtol=0.3)


def _object_folder(tmp_path: Path, sizes: dict[str, float]) -> Path:
    import trimesh

    for name, edge in sizes.items():
        box = trimesh.creation.box((edge, edge, edge))
        (tmp_path / f"{name}.obj").write_text(trimesh.exchange.obj.export_obj(box))
    return tmp_path


def test_ungraspable_objects_are_left_out_with_one_warning(tmp_path: Path) -> None:
    folder = _object_folder(tmp_path, {"cube": 0.05, "huge": 0.4, "tiny": 0.005})
    with pytest.warns(UserWarning) as caught:
        env = _make(objects=str(folder))
    named = " ".join(str(w.message) for w in caught)
    assert "huge.obj" in named and "tiny.obj" in named and "cube.obj" not in named
    assert len(caught) == 2
    seen = {env.reset(seed=s)[1]["object"] for s in range(12)}
    assert seen == {"cube"}
    env.close()


def test_lazy_check_draws_the_same_objects_whatever_ran_before(tmp_path: Path) -> None:
    """Large sets are checked object by object on first draw; a seeded reset after a history
    that already found the ungraspable ones equals a fresh env's."""
    folder = _object_folder(tmp_path, {"a": 0.05, "b": 0.045, "huge": 0.4})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        used = _make(objects=str(folder), eager_check_limit=0)
        for s in range(10):
            used.reset(seed=s)
        fresh = _make(objects=str(folder), eager_check_limit=0)
        for s in (3, 7, 11):
            assert used.reset(seed=s)[1]["object"] == fresh.reset(seed=s)[1]["object"]
    assert "huge" not in {used.reset(seed=s)[1]["object"] for s in range(10)}
    used.close()
    fresh.close()


def test_a_set_with_nothing_graspable_is_an_error(tmp_path: Path) -> None:
    folder = _object_folder(tmp_path, {"huge": 0.4})
    with pytest.warns(UserWarning), pytest.raises(ValueError, match=r"no object of .* grasped"):
        _make(objects=str(folder))


def test_an_unreadable_mesh_in_the_set_is_left_out_too(tmp_path: Path) -> None:
    folder = _object_folder(tmp_path, {"cube": 0.05})
    (folder / "broken.obj").write_text("v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.warns(UserWarning, match="broken.obj"):
        env = _make(objects=str(folder))
    assert env.reset(seed=0)[1]["object"] == "cube"
    env.close()


@pytest.mark.parametrize(
    ("metric", "weights"),
    [
        ("gravity", (1.0, 1.0, 1.0)),
        ("ferrari_canny", (1.0, 1.0, 1.0)),
        ("robust_force_closure", (1.0, 1.0, 1.0)),
        ("combined", (1.0, 1.0, 1.0)),
        ("combined", (0.0, 0.0, 1.0)),
    ],
)
def test_the_env_offers_candidates_in_the_planners_order(
    metric: str, weights: tuple[float, float, float]
) -> None:
    """The offered slots are the object's candidates in the planner's ranking (the same
    function, weights included), the unusable ones skipped; combined with weights 0 0 1 is the
    robust-force-closure order."""
    from analytic_planner.ranking import rank_order

    env = _make(metric=metric, weights=weights).unwrapped
    for seed in (0, 1):
        env.reset(seed=seed)
        c = env.objects.candidates[env._current]  # type: ignore[attr-defined]
        gravity = c.pose_gravity_resistance[env._pose]  # type: ignore[attr-defined]
        order = list(rank_order(gravity, c.ferrari_canny, c.robust_force_closure, metric, weights))
        offered = [o["index"] for o in env.offered]  # type: ignore[attr-defined]
        assert offered, "no candidate offered"
        positions = [order.index(i) for i in offered]
        assert positions == sorted(positions), (metric, positions)
        if weights == (0.0, 0.0, 1.0):
            rfc = [o["robust_force_closure"] for o in env.offered]  # type: ignore[attr-defined]
            assert rfc == sorted(rfc, reverse=True)
    env.close()


def test_the_feature_layout_is_the_named_function() -> None:
    """Every offered slot of the observation is candidate_features of that candidate, whose
    numbers are the documented ones (checked independently for the scores and the axes)."""
    from analytic_planner.features import FEATURE_NAMES, MODEL_MASS
    from sawyer_grasp_env.observation import SLOT, candidate_features

    assert len(FEATURE_NAMES) == SLOT
    env = _make().unwrapped
    obs, _ = env.reset(seed=2)
    c = env.objects.candidates[env._current]  # type: ignore[attr-defined]
    gravity = c.pose_gravity_resistance[env._pose]  # type: ignore[attr-defined]
    T_obj = env._T_believed  # type: ignore[attr-defined]
    for k, info in enumerate(env.offered):  # type: ignore[attr-defined]
        i = info["index"]
        T = T_obj @ c.T_obj_tip[i]
        f = candidate_features(c, gravity, i, T, T_obj)
        np.testing.assert_array_equal(obs[k * SLOT : (k + 1) * SLOT], np.clip(f, -10, 10))
        named = dict(zip(FEATURE_NAMES, f, strict=True))
        assert named["valid"] == 1.0
        expected = min(MODEL_MASS * 9.81 / gravity[i], 10.0)
        assert named["gravity_score"] == pytest.approx(expected, rel=1e-6)
        assert named["robust_force_closure"] == pytest.approx(c.robust_force_closure[i])
        np.testing.assert_allclose(f[5:8], T[:3, 2], atol=1e-6)
    empty = len(env.offered)  # type: ignore[attr-defined]
    if empty < env.config.top_k:  # type: ignore[attr-defined]
        assert not obs[empty * SLOT : (empty + 1) * SLOT].any()
    env.close()


def test_simulators_are_bounded_and_a_candidate_can_be_tried_without_a_step() -> None:
    env = _make(max_simulators=2).unwrapped
    for seed in range(6):
        env.reset(seed=seed)
        assert len(env.objects.sims) <= 2  # type: ignore[attr-defined]
    tried = env.simulate_candidate(0)  # type: ignore[attr-defined]
    _, _, _, _, info = env.step(np.eye(env.config.top_k + 6, dtype=np.float32)[0])  # type: ignore[attr-defined]
    assert info["is_success"] == tried.lifted and info["attempts"] == 1
    with pytest.raises(ValueError, match="candidate must be"):
        env.simulate_candidate(99)  # type: ignore[attr-defined]
    env.close()


def test_objects_in_memory_are_bounded_and_a_dropped_one_comes_back_the_same() -> None:
    """With room for one object, drawing the three bundled ones in turn keeps at most the
    drawn and the current one; the first object, read again from the disk cache, gives the
    same episode as before it was dropped."""
    env = _make(max_cached_objects=1, eager_check_limit=0).unwrapped
    first, _ = env.reset(seed=5, options={"object": 0})
    for idx in (1, 2, 1):
        env.reset(seed=5, options={"object": idx})
        assert len(env.objects.candidates) <= 2 and len(env.objects.meshes) <= 2  # type: ignore[attr-defined]
    assert sorted(env.objects.candidates) == [1, 2]  # type: ignore[attr-defined]
    again, _ = env.reset(seed=5, options={"object": 0})
    np.testing.assert_array_equal(first, again)
    with pytest.raises(ValueError, match="max_cached_objects"):
        _make(max_cached_objects=0)
    env.close()


def test_with_placing_success_needs_the_object_upright() -> None:
    from robot_core.outcome import AttemptOutcome, Failure

    env = _make(place=True).unwrapped
    env.reset(seed=0)
    sim = env.objects.sims[env._current]  # type: ignore[attr-defined]
    sim.execute = lambda T, planned_width=None, **_: AttemptOutcome(True, False, Failure.TOPPLED)
    _, reward, _, _, info = env.step(np.eye(env.config.top_k + 6, dtype=np.float32)[0])  # type: ignore[attr-defined]
    assert not info["is_success"] and reward == 1.0  # lifted, not placed
    sim.execute = lambda T, planned_width=None, **_: AttemptOutcome(True, True, None)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.eye(env.config.top_k + 6, dtype=np.float32)[0])  # type: ignore[attr-defined]
    assert info["is_success"] and reward == 1.5
    env.close()


def test_reset_can_name_the_object() -> None:
    from sawyer_grasp_common.errors import InputError
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    env = SawyerGraspEnv(EnvConfig(objects="bundled"))
    try:
        for which, name in ((2, "cube"), ("pawn", "pawn")):
            _, info = env.reset(seed=4, options={"object": which})
            assert info["object"] == name and env.objects.files[info["object_index"]].stem == name
        T = env.true_object_pose
        assert T.shape == (4, 4) and env.simulator.mesh is not None
        with pytest.raises(InputError, match="options\\['object'\\] must be"):
            env.reset(seed=4, options={"object": "teapot"})
    finally:
        env.close()


def _success_action(env: gym.Env) -> np.ndarray:  # type: ignore[type-arg]
    """Select the best offered candidate with no residual (the cube's top grasp lifts)."""
    a = np.full(env.action_space.shape, -1.0, dtype=np.float32)
    a[0] = 1.0
    a[-6:] = 0.0
    return a


def test_step_after_termination_or_close_is_refused() -> None:
    """gymnasium's contract: after terminated, step() needs a reset(); a closed env cannot
    step, and reset() opens it again."""
    from gymnasium.error import ResetNeeded

    env = _make(objects="bundled", max_attempts=1)
    env.reset(seed=3, options={"object": "cube"})
    *_, terminated, _, _ = env.step(_success_action(env))
    assert terminated
    with pytest.raises(ResetNeeded, match="terminated: call reset"):
        env.step(_success_action(env))
    env.reset(seed=4, options={"object": "cube"})
    env.step(_success_action(env))  # a new episode steps again
    env.close()
    with pytest.raises(ResetNeeded, match="closed"):
        env.step(_success_action(env))
    obs, _ = env.reset(seed=5, options={"object": "cube"})
    assert env.observation_space.contains(obs)
    env.close()


@pytest.mark.parametrize("seed", [-1, 2.5, "7"])
def test_a_bad_first_seed_is_refused_and_leaves_the_env_usable(seed: object) -> None:
    env = _make(objects="bundled")
    with pytest.raises(ValueError, match="seed must be a whole number >= 0"):
        env.reset(seed=seed)  # type: ignore[arg-type]
    obs, _ = env.reset(seed=1)
    _, reward, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs) and np.isfinite(reward)
    env.close()


def test_first_use_of_an_object_says_what_it_builds_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A fresh cache: one line per object before its collision shape and candidates are built
    (when stderr is not a terminal too), with an estimate; nothing once they are cached. An
    object too large for the gripper is said once too, and later left out at once, for the
    same reason, with no line about building."""
    import trimesh

    monkeypatch.setenv("SAWYER_GRASP_CACHE", str(tmp_path / "cache"))
    objects = tmp_path / "objects"
    objects.mkdir()
    trimesh.creation.box((0.05, 0.05, 0.05)).export(objects / "block.obj")
    trimesh.creation.box((0.12, 0.12, 0.12)).export(objects / "crate.obj")
    reasons = []
    for first in (True, False):
        with pytest.warns(UserWarning, match="leaving out .*crate.obj"):
            env = _make(objects=str(objects))
        env.reset(seed=0)
        reasons.append(env.unwrapped.objects.excluded)
        env.close()
        err = capsys.readouterr().err
        said = [line for line in err.splitlines() if "first use of" in line]
        if first:
            assert len(said) == 2 and "block.obj" in said[0] and "crate.obj" in said[1]
            assert "collision shape (CoACD" in said[0] and "grasp candidates (1-15 s)" in said[0]
        else:
            assert said == []
    assert reasons[0] == reasons[1] and "apart" in reasons[0][1]


def test_a_slot_2_simulation_is_offered_only_what_slot_2_can_grasp() -> None:
    """The offer follows the simulated gripper (it used to be slot 3's candidates whatever
    EnvConfig.sim.gripper said): every offered width fits slot 2's opening."""
    from analytic_planner.gripper import GripperSpec
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.sim import SimConfig

    slot2 = GripperSpec(slot=2)
    env = SawyerGraspEnv(EnvConfig(objects="bundled", sim=SimConfig(gripper=slot2)))
    widths = []
    for seed in range(6):
        env.reset(seed=seed)
        widths += [slot["width"] for slot in env.offered]
    env.close()
    assert widths and max(widths) <= slot2.max_opening and min(widths) >= slot2.min_opening


def test_no_offered_candidate_fails_as_unreachable_or_blocked() -> None:
    """The offer passes the executor's own motion check (the one rule of robot_core.feasibility)
    and its inverse kinematics: over 6 episodes of the bundled set, without calibration noise,
    every offered candidate tried is neither unreachable nor blocked, and none is refused."""
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.sim.outcome import Failure

    env = SawyerGraspEnv(EnvConfig(objects="bundled", pose_noise=0.0, yaw_noise=0.0))
    outcomes = []
    for seed in range(6):
        env.reset(seed=seed)
        outcomes += [env.simulate_candidate(k) for k in range(len(env.offered))]
    env.close()
    assert len(outcomes) >= 6 * 4
    bad = [o for o in outcomes if o.failure in (Failure.UNREACHABLE, Failure.BLOCKED)]
    assert bad == [] and all(o.refused == "" for o in outcomes)


def test_the_offer_is_the_first_top_k_each_checked_alone_would_pass() -> None:
    """The offer's batched checks against asking each candidate in turn, alone: with the pads'
    clearance raised to 2 cm, few of the first 60 candidates of this episode pass, scattered,
    so the batches refill four times; the same first ``top_k`` indices."""
    from robot_core.motion import SafetyConfig
    from robot_core.sequence import grasp_sequence
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.offer import first_feasible
    from sawyer_grasp_env.sim import SimConfig

    cfg = EnvConfig(objects="bundled", sim=SimConfig(safety=SafetyConfig(table_clearance=0.02)))
    env = SawyerGraspEnv(cfg)
    env.reset(seed=1)
    sim, believed = env.simulator, env._T_believed  # type: ignore[attr-defined]
    c = env.objects.candidates[env._current]  # type: ignore[attr-defined]
    T_world = believed @ c.T_obj_tip
    eligible = list(range(60))
    expected = []
    for i in eligible:
        seq = grasp_sequence(T_world[i], sim.cfg.motion, place=sim.cfg.place)
        reach = sim.pregrasp_reach(T_world[i])
        if sim.feasibility(seq, believed).ok and reach <= cfg.sim.ik_tolerance:
            expected.append(i)
        if len(expected) == cfg.top_k:
            break
    refused = eligible.index(expected[-1]) + 1 - len(expected)
    sim._feasible.clear()  # the batch plans anew instead of reading the answers kept above
    got = first_feasible(sim, T_world, believed, iter(eligible), env.config)
    env.close()
    assert got == expected and len(got) == cfg.top_k and refused > 10


def test_the_offer_drops_what_the_motion_check_refuses() -> None:
    """With the pads' clearance of the table raised from 2 mm to 7 cm, the check refuses the
    low grasps: the offer holds only candidates that pass it, and fewer."""
    from robot_core.motion import SafetyConfig
    from robot_core.sequence import grasp_sequence
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.sim import SimConfig

    strict = SimConfig(safety=SafetyConfig(table_clearance=0.07))
    counts = []
    for sim_cfg in (SimConfig(), strict):
        env = SawyerGraspEnv(EnvConfig(objects="bundled", sim=sim_cfg))
        env.reset(seed=1)
        sim = env.simulator
        for slot in env.offered:
            seq = grasp_sequence(slot["T_world_tip"], sim.cfg.motion, place=sim.cfg.place)
            assert sim.feasibility(seq, env._T_believed).ok  # type: ignore[attr-defined]
        counts.append(len(env.offered))
        env.close()
    assert 0 < counts[1] < counts[0]


def test_the_candidates_budget_counts_what_the_offer_can_choose_from() -> None:
    """The cache's per-pose count of offerable candidates (which decides its refill rounds,
    counted with the object resting on z = 0) equals what the offer's rule passes in the
    world at a reset, derived here from the table check under the believed pose, and every
    offered candidate is one of them."""
    from analytic_planner.candidates import clears_table
    from analytic_planner.config import TABLE_MARGIN
    from sawyer_grasp_env.candidates import offerable_per_pose

    env = _make(**CUBE_ONLY).unwrapped
    cfg = env.config  # type: ignore[attr-defined]
    for seed, name in ((0, "cube"), (1, "nozzle"), (2, "pawn"), (3, "pawn"), (4, "nozzle")):
        env.reset(seed=seed, options={"object": name})
        c = env.objects.candidates[env._current]  # type: ignore[attr-defined]
        T_world = env._T_believed @ c.T_obj_tip  # type: ignore[attr-defined]
        passes = [
            i
            for i in range(len(c.width))
            if T_world[i, 2, 2] < -0.2
            and c.force_closure[i]
            and clears_table(
                cfg.sim.gripper,
                float(c.width[i]),
                T_world[i : i + 1],
                travel=cfg.sim.sequence.pregrasp_offset,
                table_z=cfg.sim.table_height,
                margin=TABLE_MARGIN,
            )[0]
        ]
        pose = c.stable_poses[env._pose][None]  # type: ignore[attr-defined]
        counted = offerable_per_pose(c.grasps, pose, cfg.sim.gripper, at_most=10**9)
        assert counted.tolist() == [len(passes)], (name, seed)
        assert {o["index"] for o in env.offered} <= set(passes)  # type: ignore[attr-defined]
    env.close()

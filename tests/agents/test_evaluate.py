"""Scripted baselines and the evaluation protocol."""

from __future__ import annotations

import importlib.util
import json

import pytest

from agents.evaluate import evaluate
from agents.policies import policy_named
from sawyer_grasp_cli import main


@pytest.fixture(scope="module")
def runs() -> dict[str, list[bool]]:
    names = ["random", "analytic:gravity", "analytic:robust_force_closure", "oracle"]
    return {n: evaluate(n, "bundled", 6, seed=3).success for n in names}


def test_the_oracle_is_never_below_an_analytic_baseline(runs: dict[str, list[bool]]) -> None:
    for name in ("analytic:gravity", "analytic:robust_force_closure"):
        assert all(o >= a for o, a in zip(runs["oracle"], runs[name], strict=True)), name


def test_evaluations_are_reproducible(runs: dict[str, list[bool]]) -> None:
    assert evaluate("random", "bundled", 6, seed=3).success == runs["random"]
    assert evaluate("analytic:gravity", "bundled", 6, seed=3).success == runs["analytic:gravity"]


def test_the_json_record(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--policy", "analytic:combined", "--episodes", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"success_rate", "ci95", "episodes", "per_object"}
    assert out["episodes"] == 3 and 0 <= out["ci95"][0] <= out["success_rate"] <= out["ci95"][1]
    assert sum(v["episodes"] for v in out["per_object"].values()) == 3


def test_an_unknown_policy_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--policy", "analytic:nope", "--episodes", "1"]) == 2
    assert "analytic policy metric must be one of" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown policy"):
        policy_named("greedy")


@pytest.mark.xdist_group("ray")  # one local Ray cluster at a time: conftest.py
@pytest.mark.slow
def test_parallel_evaluations_are_the_same_episodes(runs: dict[str, list[bool]]) -> None:
    from sawyer_grasp_common.parallel import Backend

    serial = evaluate("random", "bundled", 6, seed=3)
    backends = [Backend("local", 2)]
    if importlib.util.find_spec("ray") is not None:
        backends.append(Backend("ray", 2))
    for backend in backends:
        parallel = evaluate("random", "bundled", 6, seed=3, backend=backend)
        assert parallel.success == runs["random"], backend
        assert parallel.object_names == serial.object_names, backend


@pytest.mark.slow
def test_the_shipped_policy_runs_an_episode() -> None:
    from agents.evaluate import model_env

    old = {"action_mode": "select_residual", "pose_cue": "none"}
    assert model_env("pretrained:select-residual-mlp") == old
    cue = {"action_mode": "residual", "pose_cue": "camera"}
    assert model_env("pretrained:residual-camera") == cue
    shipped = "residual-camera, pretrained:select-residual-mlp, pretrained:select-residual-slots"
    with pytest.raises(ValueError, match=f"shipped: pretrained, pretrained:{shipped}"):
        model_env("pretrained:nothing")
    assert len(evaluate("pretrained:select-residual-mlp", "bundled", 1, seed=0).success) == 1
    slots = {"action_mode": "select_residual", "pose_cue": "camera", "slot_model": "shipped"}
    assert model_env("pretrained") == model_env("pretrained:select-residual-slots") == slots
    assert len(evaluate("pretrained", "bundled", 1, seed=0).success) == 1


class _FakeEnv:
    """Offers two candidates; only candidate 1 with a residual of positive x succeeds."""

    def __init__(self, mode: str = "select_residual", k_wins: int = 1) -> None:
        from types import SimpleNamespace

        self.config = SimpleNamespace(action_mode=mode, top_k=3, place=False)
        self.offered = [{}, {}]
        self.tried: list[tuple[int, object]] = []
        self.k_wins = k_wins

    def simulate_candidate(self, k: int, residual: object = None) -> object:
        from types import SimpleNamespace

        import numpy as np

        self.tried.append((k, None if residual is None else np.array(residual)))
        wins = k == self.k_wins and residual is not None and float(residual[0]) > 0  # type: ignore[index]
        return SimpleNamespace(lifted=wins, placed_upright=wins)

    def is_success(self, outcome: object) -> bool:
        return bool(outcome.lifted)  # type: ignore[attr-defined]


def test_the_residual_oracle_tries_each_candidate_as_offered_then_with_residuals() -> None:
    import numpy as np

    from agents.policies import RESIDUAL_ORACLE_DRAWS, RESIDUAL_ORACLE_SCALE

    act = policy_named("oracle:residual")
    env = _FakeEnv()
    action = act(env, None, np.random.default_rng(0))
    assert [k for k, _ in env.tried[: RESIDUAL_ORACLE_DRAWS + 2]] == [0] * (
        RESIDUAL_ORACLE_DRAWS + 1
    ) + [1]
    assert env.tried[0][1] is None and env.tried[RESIDUAL_ORACLE_DRAWS + 1][1] is None
    found = env.tried[-1][1]
    assert found is not None and found[0] > 0 and np.all(np.abs(found) <= RESIDUAL_ORACLE_SCALE)
    np.testing.assert_array_equal(action, np.r_[0, 1, 0, found].astype(np.float32))
    never = _FakeEnv(k_wins=5)
    fallback = act(never, None, np.random.default_rng(0))
    assert len(never.tried) == 2 * (RESIDUAL_ORACLE_DRAWS + 1)
    np.testing.assert_array_equal(fallback, np.r_[1, 0, 0, np.zeros(6)])
    only_top = _FakeEnv(mode="residual", k_wins=5)
    act(only_top, None, np.random.default_rng(0))
    assert {k for k, _ in only_top.tried} == {0}
    with pytest.raises(ValueError, match="residual action mode"):
        act(_FakeEnv(mode="select"), None, np.random.default_rng(0))


def test_a_step_meets_the_outcome_simulate_candidate_gave_for_the_same_residual() -> None:
    """What the residual oracle relies on: a float32 residual tried from the episode's state and
    the same residual stepped give the same outcome."""
    import numpy as np

    from agents.policies import action_for
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    env = SawyerGraspEnv(EnvConfig(objects="bundled"))
    rng = np.random.default_rng(4)
    for seed in range(3):
        env.reset(seed=seed)
        r = rng.uniform(-0.5, 0.5, 6).astype(np.float32)
        tried = env.simulate_candidate(0, r)
        _, _, _, _, info = env.step(action_for(env, 0, r))
        assert info["is_success"] == tried.lifted
        height = tried.min_height if np.isfinite(tried.min_height) else 0.0
        assert info["lift_height"] == height
    env.close()


def test_the_table_has_a_row_per_object_and_policy() -> None:
    """The rows per object add up to the overall episodes, with each object's own rate."""
    from agents.evaluate import Evaluation, table

    a = Evaluation(
        "random", "bundled", 0, [True, False, True, True], ["cube", "pawn", "cube", "pawn"]
    )
    b = Evaluation(
        "oracle", "bundled", 0, [True, True, True, False], ["cube", "pawn", "cube", "pawn"]
    )
    text = table([a, b])
    rows = [line.split() for line in text.splitlines() if line.split()[1:2] in (["cube"], ["pawn"])]
    assert [(r[0], r[1], float(r[2]), int(r[4])) for r in rows] == [
        ("random", "cube", 1.0, 2), ("oracle", "cube", 1.0, 2),
        ("random", "pawn", 0.5, 2), ("oracle", "pawn", 0.5, 2),
    ]  # fmt: skip
    many = Evaluation("random", "set", 0, [True] * 40, [f"o{k}" for k in range(40)])
    assert "(40 objects: per object in --json)" in table([many])
    long = Evaluation("pretrained:select-residual-slots", "bundled", 0, [True], ["cube"])
    lines = table([a, long]).splitlines()
    starts = {line.index("bundled") for line in lines if "bundled" in line}
    assert len(starts) == 1  # the objects column starts at one place, however long a name
    assert {line.index("cube") for line in lines if " cube " in line} == starts


def test_an_evaluation_record_by_hand() -> None:
    """Three of four episodes succeed, two objects: the rate, the Wilson interval, the rates per
    object and the JSON record; an evaluation with no episodes has no rate."""
    import math

    from agents.evaluate import Evaluation, table
    from analytic_planner.stats import wilson

    e = Evaluation(
        "oracle", "bundled", 7, [True, False, True, True], ["cube", "pawn", "cube", "pawn"]
    )
    assert e.success_rate == 0.75 and e.ci95 == wilson(3, 4)
    assert e.per_object() == {
        "cube": {"success_rate": 1.0, "episodes": 2},
        "pawn": {"success_rate": 0.5, "episodes": 2},
    }
    assert e.to_json() == {
        "policy": "oracle",
        "objects": "bundled",
        "seed": 7,
        "episodes": 4,
        "success_rate": 0.75,
        "ci95": list(wilson(3, 4)),
        "per_object": e.per_object(),
        "episode_success": [True, False, True, True],
        "episode_objects": ["cube", "pawn", "cube", "pawn"],
    }
    assert math.isnan(Evaluation("random", "bundled", 0).success_rate)
    lines = table([e]).splitlines()
    assert lines[0].split() == ["policy", "objects", "success", "95%", "CI", "episodes"]
    assert set(lines[1]) == {"-"} and len(lines[1]) == len(lines[0])
    lo, hi = wilson(3, 4)
    assert lines[2].split() == ["oracle", "bundled", "0.75", f"{lo:.2f}-{hi:.2f}", "4"]
    assert lines[3] == "" and lines[4].split()[:2] == ["per", "object"]
    lo, hi = wilson(1, 2)
    assert lines[6].split() == ["oracle", "pawn", "0.50", f"{lo:.2f}-{hi:.2f}", "2"]
    exactly = Evaluation("random", "set", 0, [True] * 30, [f"o{k}" for k in range(30)])
    assert len(table([exactly]).splitlines()) == 3 + 2 + 30  # 30 objects still get their rows


def test_a_paired_comparison_by_hand() -> None:
    """Won and lost count the episodes where exactly one of the two succeeds; the sign test of
    6 won and none lost is 2 * 0.5**6; the table lists each policy against the first; other
    episodes are refused."""
    from agents.evaluate import Evaluation, paired, table

    names = [f"o{k}" for k in range(9)]
    a = Evaluation("a", "set", 0, [True] * 7 + [False, False], names)
    b = Evaluation("b", "set", 0, [False] * 6 + [True, True, False], names)
    d = paired(a, b)
    assert (d.won, d.lost) == (6, 1)  # episodes 0-5 won, 7 lost; 6 and 8 tie
    assert d.p_value == pytest.approx(2 * 8 / 2**7)  # P(X <= 1) + P(X >= 6) of Bin(7, 1/2)
    six = paired(a, Evaluation("c", "set", 0, [False] * 6 + [True, False, False], names))
    assert (six.won, six.lost) == (6, 0) and six.p_value == pytest.approx(2 * 0.5**6)
    rows = [line.split() for line in table([b, a]).splitlines()]
    assert ["a", "6", "1", f"{d.p_value:.3f}"] in rows  # a against b, the first
    assert all(r[:1] != ["a"] or len(r) != 4 or r[1:3] == ["6", "1"] for r in rows)
    other = Evaluation("d", "set", 1, a.success, names)
    with pytest.raises(ValueError, match="needs the same episodes"):
        paired(a, other)
    assert "d" + " " * 29 + " (other episodes: not paired)" in table([a, other])

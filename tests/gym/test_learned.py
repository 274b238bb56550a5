"""The ``learned`` strategy and its policy: the bench runs it within 10 frames per view (frames and
camera time in results.json), the shipped weights load only when their manifest vouches for them,
and the SB3-trained actor exported to the strategies layer acts as SB3's deterministic predict."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import bench_fakes  # noqa: E402

from glowsim.bench.config import make_config  # noqa: E402
from glowsim.bench.protocol import load_protocol  # noqa: E402
from glowsim.bench.results import load_results  # noqa: E402
from glowsim.bench.runner import run_benchmark  # noqa: E402
from glowsim.errors import UserError  # noqa: E402
from glowsim.gym import RenderFolders, World  # noqa: E402
from glowsim.strategies import learned  # noqa: E402
from glowsim.strategies.registry import STRATEGIES  # noqa: E402


def policy(seed: int = 0, frame_size=(16, 12)) -> learned.PolicyNet:
    from glowsim.sensor.params import SearchSpace

    torch.manual_seed(seed)
    return learned.PolicyNet({"names": list(SearchSpace.named("paper7").names),
                              "frame_size": list(frame_size), "hidden": 16,
                              "max_step": 0.25}).eval()


@pytest.fixture
def random_policy(monkeypatch):
    monkeypatch.setattr(learned.LearnedStrategy, "policy", policy())


def _run(tmp_path, renders, budget_line=None):
    text = bench_fakes.TINY_PROTOCOL.format(seed=3)
    if budget_line:
        text = text.replace("population = 5\niterations = 4", budget_line)
    (tmp_path / "tiny.toml").write_text(text)
    cfg = make_config(load_protocol(tmp_path / "tiny.toml"), ("learned", "default"),
                      out=tmp_path / "out", renders=renders, progress=False)
    return load_results(run_benchmark(cfg, bench_fakes.components).out)


def test_learned_is_registered():
    assert "learned" in STRATEGIES.names()
    assert STRATEGIES.get("learned").expected_frames(type("S", (), {"budget": 250})) == 9


def test_the_bench_runs_learned_within_ten_frames(tmp_path, random_policy):
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=3)
    res = _run(tmp_path, renders, "population = 20\niterations = 30")    # budget 50: capped at 10
    rec = res["strategies"]["learned"]
    for v in rec["views"]:
        assert v["evaluations"] == 9 and v["frames"] == 10 and len(v["trace"]) == 9
        assert all(0.0 <= x <= 1.0 for x in v["x"])
    assert rec["camera_s"] > 0
    (tmp_path / "again").mkdir()
    again = _run(tmp_path / "again", renders, "population = 20\niterations = 30")
    assert [v["x"] for v in again["strategies"]["learned"]["views"]] == \
        [v["x"] for v in rec["views"]]                      # deterministic


def test_the_policy_is_part_of_the_run_identity(tmp_path, monkeypatch):
    # a results folder must never mix items of two policies: the policy's digest is in the
    # run's components (results.json) and a resume with another policy is refused
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=2)
    monkeypatch.setattr(learned.LearnedStrategy, "policy", policy(0))
    first = _run(tmp_path, renders)
    digest = first["components"]["policy_sha256"]
    assert digest.startswith("in-process:")
    monkeypatch.setattr(learned.LearnedStrategy, "policy", policy(1))
    with pytest.raises(UserError, match="other components"):
        _run(tmp_path, renders)                              # the same out folder
    (tmp_path / "other").mkdir()
    assert _run(tmp_path / "other", renders)["components"]["policy_sha256"] != digest


def test_a_run_without_learned_records_no_policy(tmp_path):
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=2)
    (tmp_path / "tiny.toml").write_text(bench_fakes.TINY_PROTOCOL.format(seed=3))
    cfg = make_config(load_protocol(tmp_path / "tiny.toml"), ("default",),
                      out=tmp_path / "out", renders=renders, progress=False)
    res = load_results(run_benchmark(cfg, bench_fakes.components).out)
    assert "policy_sha256" not in res["components"]


def test_learned_never_exceeds_the_protocol_budget(tmp_path, random_policy):
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=3)
    res = _run(tmp_path, renders, "population = 3\niterations = 2")     # budget 5
    assert {v["frames"] for v in res["strategies"]["learned"]["views"]} == {5}


def test_the_strategy_moves_as_the_environment_does(tmp_path):
    """The strategy's options after its moves are the env's action rule applied to the policy's
    actions on the frames it captured (one definition of observation and action)."""
    from glowsim.bench.context import RunContext
    from glowsim.sensor.params import CameraParams, SearchSpace

    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=1)
    world = World(RenderFolders([renders]), components=bench_fakes.components)
    net = policy(1)
    ctx = RunContext(space=SearchSpace.named("paper7"), base_params=CameraParams.default(),
                     settings=type("S", (), {"budget": 10})(), root_seed=1, view=0,
                     strategy="learned", camera=world.camera, prepared=world.prepared(0),
                     perception=world.perception)
    frames = []
    orig = ctx.capture
    ctx.capture = lambda x: frames.append((x.copy(), orig(x))) or frames[-1][1]
    learned.LearnedStrategy.policy = net
    try:
        result = learned.LearnedStrategy().run(ctx)
    finally:
        learned.LearnedStrategy.policy = None
    x = ctx.defaults.copy()
    for (asked, frame) in frames:
        np.testing.assert_array_equal(asked[0], x)
        x = learned.apply_action(x, net.act(learned.observe_frames(frame[0], (16, 12)), x))
    np.testing.assert_array_equal(result.x, x)
    assert result.evaluations == len(frames) == 9


def test_on_a_wider_space_the_policy_moves_its_own_options_only(tmp_path):
    """On the `paper` protocol's 9 options the 7-option policy moves its 7 exactly as on paper7
    (the same frames, the same moves) and leaves gamma and white balance at the defaults; a space
    that lacks one of its options is a one-line error."""
    from glowsim.bench.context import RunContext
    from glowsim.sensor.params import CameraParams, SearchSpace

    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=1)
    world = World(RenderFolders([renders]), components=bench_fakes.components)

    def run(space):
        ctx = RunContext(space=space, base_params=CameraParams.default(),
                         settings=type("S", (), {"budget": 10})(), root_seed=1, view=0,
                         strategy="learned", camera=world.camera, prepared=world.prepared(0),
                         perception=world.perception)
        return ctx, learned.LearnedStrategy().run(ctx)

    learned.LearnedStrategy.policy = policy(1)
    try:
        s7, s9 = SearchSpace.named("paper7"), SearchSpace.named("paper9")
        ctx7, r7 = run(s7)
        ctx9, r9 = run(s9)
        with pytest.raises(UserError, match="lacks sharpness"):
            run(SearchSpace.custom(s7.names[:-1]))
    finally:
        learned.LearnedStrategy.policy = None
    p7 = s7.from_unit(r7.x)
    p9 = s9.from_unit(r9.x)
    assert not np.allclose(r7.x, ctx7.defaults)                 # the policy did move
    assert p9 == p7                                             # gamma, white balance: defaults
    rest = [i for i, n in enumerate(s9.names) if n not in s7.names]
    np.testing.assert_array_equal(r9.x[rest], ctx9.defaults[rest])


def test_a_policy_file_loads_only_when_its_manifest_vouches(tmp_path):
    from glowsim.perception.weights import save_weights

    net = policy(2)
    path = tmp_path / "models" / "p.pt"
    save_weights(path, learned.POLICY_KIND, net.config, net.state_dict(), {"command": "test"})
    back = learned.load_policy(path)
    f = torch.zeros(3, 12, 16, dtype=torch.uint8)
    np.testing.assert_array_equal(back.act(f, np.full(7, 0.5)), net.act(f, np.full(7, 0.5)))
    data = bytearray(path.read_bytes())
    data[-10] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(UserError, match="match no policy entry"):
        learned.load_policy(path)
    with pytest.raises(UserError, match="missing"):
        learned.load_policy(tmp_path / "none.pt")


def test_the_shipped_policy_is_in_the_manifest_and_runs_in_milliseconds():
    import time

    path = learned.default_policy_path()
    if not path.is_file():
        pytest.fail(f"{path} is not shipped")
    from glowsim.perception.weights import read_manifest

    entry = read_manifest(path.parent)["files"][path.name]
    assert entry["kind"] == "policy" and entry["command"].startswith("python benchmarks/rl/")
    assert learned.LearnedStrategy.weights_identity() == {"policy_sha256": entry["sha256"]}
    # trained through the shipped camera, with the shipped detector giving the reward
    from glowsim.perception.data import camera_digest
    from glowsim.perception.weights import default_path, sha256_file

    assert entry["data"]["camera_config"] == camera_digest("d435"), \
        "the shipped policy was trained through another d435 preset: retrain it (docs/learned-control.md)"
    assert entry["data"]["reward_detector_sha256"] == sha256_file(default_path("detector")), \
        "the shipped policy was trained with another detector's reward: retrain it (docs/learned-control.md)"
    assert entry["training"]["train_seconds"] > 0 and "general" in entry["data"]["variants"]
    net = learned.load_policy()
    f = torch.zeros(3, *net.frame_size[::-1], dtype=torch.uint8)
    net.act(f, np.full(7, 0.5))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)       # as the bench runs it (glowsim.bench.executor.fix_torch)
    best = np.inf
    for _ in range(20):        # the best of 20: the machine may be busy with other work
        t = time.perf_counter()
        a = net.act(f, np.full(7, 0.5))
        best = min(best, time.perf_counter() - t)
    torch.set_num_threads(threads)
    assert best < 0.02 and a.shape == (7,)


def test_the_exported_actor_is_sb3s_deterministic_policy(tmp_path, repo_script):
    sb3_policy = repo_script("benchmarks/rl/sb3_policy.py")
    from stable_baselines3 import PPO

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    renders = bench_fakes.write_renders(tmp_path / "renders", n_views=2)
    world = World(RenderFolders([renders]), components=bench_fakes.components)
    venv = sb3_policy.SB3VecEnv(2, world, frame_size=(16, 12))
    venv.seed(0)
    model = PPO("MultiInputPolicy", venv, n_steps=9, batch_size=18, n_epochs=1, seed=0,
                device="cpu", policy_kwargs=sb3_policy.policy_kwargs(hidden=16))
    model.learn(18)
    config = sb3_policy.policy_config(venv.envs[0], hidden=16)
    entry = sb3_policy.export_policy(model, config, tmp_path / "m" / "policy.pt", {"command": "t"})
    assert entry["kind"] == "policy"
    net = learned.load_policy(tmp_path / "m" / "policy.pt")
    obs = venv.reset()
    want, _ = model.predict(obs, deterministic=True)
    got = np.stack([net.act(torch.from_numpy(obs["frame"][i]), obs["options"][i])
                    for i in range(2)])
    np.testing.assert_allclose(got, want, atol=1e-6)
    # an ended episode comes back reset, with its last observation in the info
    for _ in range(9):
        obs, _, dones, infos = venv.step(np.zeros((2, 7), np.float32))
    assert dones.all() and "terminal_observation" in infos[0]
    assert venv.envs[0].episode.frames == 1
    shutil.rmtree(tmp_path / "m")
    torch.set_num_threads(threads)


def test_a_ray_actor_with_another_policy_is_refused(monkeypatch):
    # the Ray executor compares each actor's identity with the driver's: the strategies' own
    # weights (the policy's digest) are part of it, so a node holding another policy.pt is refused
    from glowsim.bench.config import Components
    from glowsim.bench.ray_executor import _check_identity
    from glowsim.bench.run_folder import source_sha256, strategy_weights

    monkeypatch.setattr(learned.LearnedStrategy, "policy", policy(0))
    driver = strategy_weights(("default", "learned"))
    assert set(driver) == {"policy_sha256"} and strategy_weights(("default", "nf_grad")) == {}
    comps = Components(camera=None, perception=None, identity={"detector_sha256": "d"})
    actor = {"source_sha256": source_sha256(), "components": dict(comps.identity),
             "weights": dict(driver), "host": "node-1", "pid": 1}
    _check_identity(actor, comps, driver)                   # the same policy: accepted
    monkeypatch.setattr(learned.LearnedStrategy, "policy", policy(1))
    actor["weights"] = strategy_weights(("learned",))
    with pytest.raises(UserError, match="other strategy weights"):
        _check_identity(actor, comps, driver)

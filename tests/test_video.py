"""Episode videos and replays: `attn eval ... video=K`, `attn simulate video=K`, `attn eval
replay`, the traces behind them, the GIF fallback and bad `video=` values."""

import json

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from attn_cli.cli import main
from attn_cli.config import config_dir
from attn_cli.env.tracking_env import TargetTrackingEnv
from attn_cli.evaluation import replay, runner, video
from attn_cli.evaluation.video import read_frames

FRAME = (448, 800, 3)


@pytest.fixture(scope="module")
def eval_run(tmp_path_factory):
    """The issue's command: 3 episodes of the shipped ATTN model on navigation, 3 videos."""
    out = tmp_path_factory.mktemp("eval") / "run"
    args = ["agent=attn", "task=navigation", "episodes=3", "video=3", "progress=false"]
    assert main(["eval", *args, f"hydra.run.dir={out}"]) == 0
    return out


def test_eval_video_writes_a_playable_video_per_episode(eval_run):
    import imageio.v2 as iio

    paths = sorted(eval_run.glob("episode_*.mp4"))
    assert [p.name for p in paths] == ["episode_000.mp4", "episode_001.mp4", "episode_002.mp4"]
    for p in paths:
        reader = iio.get_reader(p, format="FFMPEG")  # decoded back with imageio's ffmpeg
        try:
            assert reader.count_frames() == 101  # the reset state and 100 steps
            first, last = reader.get_data(0), reader.get_data(100)
        finally:
            reader.close()
        assert first.shape == last.shape == FRAME
        assert first.std() > 10 and not np.array_equal(first, last)  # a picture that moves
    assert not (eval_run / replay.PARTIAL_DIR).exists()
    with np.load(eval_run / "positions.npz") as z:
        assert z["trace_pose"].shape == (3, 101, 3)
        assert z["trace_cov"].shape == (3, 101, 1, 2, 2, 2)


def test_replay_gives_the_videos_frames(eval_run, tmp_path, capsys):
    out = tmp_path / "again.mp4"
    assert main(["eval", "replay", str(eval_run), "--episode", "1", "--out", str(out)]) == 0
    assert "episode 1" in capsys.readouterr().out
    # The same frames through the same encoder: the same file, byte for byte.
    assert out.read_bytes() == (eval_run / "episode_001.mp4").read_bytes()


def test_trace_replay_draws_the_live_frames():
    # Frames rendered live at every step equal those replayed from the trace, bit for bit
    # (two targets, obstacles, collisions, random actions: every field of the trace matters).
    env = TargetTrackingEnv(num_targets=2, episode_length=12, render_mode="rgb_array")
    rec = replay.TraceRecorder(env)
    rng = np.random.default_rng(0)
    rec.reset(seed=5)
    live = [env.render()]
    for _ in range(12):
        rec.step(int(rng.integers(12)))
        live.append(env.render())
    trace = rec.pop()
    assert trace.steps == 12
    fresh = TargetTrackingEnv(num_targets=2, episode_length=12, render_mode="rgb_array")
    again = list(replay.frames(fresh, trace))
    assert len(again) == len(live)
    for a, b in zip(live, again, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(fresh.visit_count, env.visit_count)
    # Only some steps: the same frames.
    (f5,) = replay.frames(fresh, trace, steps=[5])
    np.testing.assert_array_equal(f5, live[5])


def _snapshot(folder):
    return {
        p.relative_to(folder): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize("bad", ["-1", "1.5", "abc", "true"])
def test_bad_video_is_a_clear_error_and_changes_nothing(bad, eval_run, tmp_path, capsys):
    before = _snapshot(eval_run)
    for run_dir in (eval_run, tmp_path / "new"):
        args = ["eval", "agent=attn", "task=navigation", "episodes=3", f"video={bad}"]
        assert main([*args, f"hydra.run.dir={run_dir}"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: video=") and "must be an integer >= 0" in err
        assert "Traceback" not in err
    assert _snapshot(eval_run) == before
    assert not (tmp_path / "new").exists()
    assert main(["simulate", f"video={bad}", f"hydra.run.dir={tmp_path / 'sim'}"]) == 2
    assert "video=" in capsys.readouterr().err and not (tmp_path / "sim").exists()


def test_bad_replay_arguments(eval_run, tmp_path, capsys):
    assert main(["eval", "replay", str(eval_run), "--episode", "3"]) == 2
    assert "--episode=3: the run holds episodes 0 to 2" in capsys.readouterr().err
    assert main(["eval", "replay", str(tmp_path)]) == 2
    assert "no finished evaluation job" in capsys.readouterr().err
    assert main(["eval", "replay", str(eval_run), "--out", str(tmp_path / "a.avi")]) == 2
    assert "must end in .mp4 or .gif" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def eval_cfg(*overrides):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("eval", overrides=["progress=false", *overrides])


def short_set(folder, task_name: str, episodes: int, steps: int) -> str:
    """The first stored episodes of a task cut to ``steps`` steps, as an episode_set file."""
    from attn_cli.evaluation.episodes import EpisodeSet, stored_set
    from attn_cli.evaluation.tasks import load_task

    s = stored_set(load_task(task_name)).head(episodes)
    cut = EpisodeSet(
        s.config_id,
        dict(s.params),
        s.set_seed,
        s.obstacles,
        s.rotations,
        s.agent,
        s.beliefs,
        s.targets,
        s.paths[:, :, :steps],
    )
    return str(cut.save(folder / f"{task_name}_{steps}.npz"))


def test_finished_job_gets_its_videos_from_the_traces(tmp_path, monkeypatch):
    episodes = f"episode_set={short_set(tmp_path, 'in_sight', 2, 8)}"
    run = tmp_path / "run"
    runner.evaluate(eval_cfg("agent=greedy", "task=in_sight", episodes), run, quiet=True)
    assert not list(run.glob("episode_*"))  # no video= : nothing rendered
    summary = (run / "summary.json").read_bytes()

    def no_run(*a, **k):
        raise AssertionError("a finished job runs no episode again")

    monkeypatch.setattr(runner, "run_episode", no_run)
    done = runner.evaluate(eval_cfg("agent=greedy", "task=in_sight", episodes, "video=5"), run)
    assert done["skipped"]
    # video=5 on a job of 2 episodes: both, 9 frames each (the reset state and 8 steps).
    assert sorted(p.name for p in run.glob("episode_*")) == ["episode_000.mp4", "episode_001.mp4"]
    assert read_frames(run / "episode_001.mp4").shape == (9, *FRAME)
    assert (run / "summary.json").read_bytes() == summary


def test_no_video_renders_nothing(tmp_path, monkeypatch):
    from attn_cli.env import render

    def refuse(self, *a, **k):
        raise AssertionError("rendered without video=")

    monkeypatch.setattr(render.Renderer, "frame", refuse)
    episodes = f"episode_set={short_set(tmp_path, 'in_sight', 1, 5)}"
    runner.evaluate(eval_cfg("agent=random", "task=in_sight", episodes), tmp_path / "r", quiet=True)
    assert not list((tmp_path / "r").glob("episode_*"))


@pytest.mark.parametrize("num_envs", [1, 2])  # the per-episode and the batched path
def test_resumed_job_keeps_every_trace(tmp_path, monkeypatch, num_envs):
    cfg = eval_cfg("agent=random", "episodes=3", f"num_envs={num_envs}")
    runner.evaluate(cfg, tmp_path / "full", quiet=True)
    name = "run_episode" if num_envs == 1 else "batch_episode_results"
    real = getattr(runner, name)

    def cut_after_two(*args, **kwargs):  # the job is stopped after its second episode
        if num_envs == 1:
            if args[3] == 2:
                raise KeyboardInterrupt
            return real(*args, **kwargs)
        return _stop_after(real(*args, **kwargs), 2)

    monkeypatch.setattr(runner, name, cut_after_two)
    with pytest.raises(KeyboardInterrupt):
        runner.evaluate(cfg, tmp_path / "cut", quiet=True)
    assert len(list((tmp_path / "cut" / replay.PARTIAL_DIR).glob("*.npz"))) == 2
    monkeypatch.setattr(runner, name, real)
    runner.evaluate(cfg, tmp_path / "cut", quiet=True)
    with (
        np.load(tmp_path / "full" / "positions.npz") as a,
        np.load(tmp_path / "cut" / "positions.npz") as b,
    ):
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key])
    assert not (tmp_path / "cut" / replay.PARTIAL_DIR).exists()


def _stop_after(results, n):
    for i, item in enumerate(results):
        if i == n:
            raise KeyboardInterrupt
        yield item


def test_simulate_video(tmp_path):
    out = tmp_path / "sim"
    args = ["simulate", "episodes=2", "video=1", "env.episode_length=10", f"hydra.run.dir={out}"]
    assert main(args) == 0
    assert sorted(p.name for p in out.glob("episode_*")) == ["episode_000.mp4"]
    assert read_frames(out / "episode_000.mp4").shape == (11, *FRAME)
    assert json.loads((out / "summary.json").read_text())["episodes"] == 2


def test_gif_where_ffmpeg_is_missing(tmp_path, monkeypatch):
    monkeypatch.setattr(video, "have_ffmpeg", lambda: False)
    assert video.video_suffix() == ".gif"
    env = TargetTrackingEnv(episode_length=4, render_mode="rgb_array")
    rec = replay.TraceRecorder(env)
    rec.reset(seed=1)
    for a in (0, 1, 2, 3):
        rec.step(a)
    trace = rec.pop()
    path = video.write_video(tmp_path / "ep.gif", replay.frames(env, trace))
    frames = read_frames(path)
    assert frames.shape[0] == 5 and frames.shape[1:] == FRAME
    assert [p.name for p in tmp_path.iterdir()] == ["ep.gif"]  # no temporary file left


def test_a_failed_video_leaves_no_file(tmp_path):
    def broken():
        yield np.zeros(FRAME, dtype=np.uint8)
        raise RuntimeError("render failed")

    with pytest.raises(RuntimeError):
        video.write_video(tmp_path / "ep.mp4", broken())
    assert list(tmp_path.iterdir()) == []

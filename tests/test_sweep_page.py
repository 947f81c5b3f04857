"""The aggregate's index.html (every link and image it names exists, in the folder, no network)
and the figures drawn from the jobs' traces (recovery.png, visit_freq_map.png), on a small
sweep of short episodes: ATTN and ARVI in sight (with videos) and on the empty map."""

import shutil
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import matplotlib.image
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from attn_cli.config import config_dir
from attn_cli.evaluation import episode_figures, replay, runner
from attn_cli.evaluation.aggregate import _collect_jobs, aggregate
from attn_cli.evaluation.episodes import EpisodeSet, generate_set, stored_set
from attn_cli.evaluation.tasks import load_task
from attn_cli.evaluation.video import read_frames


def _cfg(*overrides):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose("eval", overrides=["progress=false", *overrides])


def _cut(s: EpisodeSet, steps: int, path: Path) -> str:
    arrays = (s.obstacles, s.rotations, s.agent, s.beliefs, s.targets, s.paths[:, :, :steps])
    return str(EpisodeSet(s.config_id, dict(s.params), s.set_seed, *arrays).save(path))


def _force_observed(job: Path, observed: np.ndarray) -> None:
    """Give episode 0 of a job's stored trace this sight pattern (the frames do not read it)."""
    with np.load(job / "positions.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["trace_observed"][0, :, 0] = observed
    np.savez_compressed(job / "positions.npz", **arrays)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("page")
    in_sight = _cut(stored_set(load_task("in_sight")).head(2), 20, root / "in_sight.npz")
    empty = _cut(generate_set(load_task("discovery", {"map": "empty"}), 2), 10, root / "e.npz")
    sweep = root / "sweep"
    for agent in ("attn", "arvi"):
        fast = ["agent.budget_s=0.01"] if agent == "arvi" else []
        ins = [f"agent={agent}", "task=in_sight", f"episode_set={in_sight}", *fast]
        runner.evaluate(_cfg(*ins, "video=1"), sweep / f"{agent}_in_sight", quiet=True)
        disc = [f"agent={agent}", "task=discovery", "task.map=empty", f"episode_set={empty}"]
        runner.evaluate(_cfg(*disc, *fast), sweep / f"{agent}_empty", quiet=True)
    # ATTN loses the target at t = 5 and sees it again at t = 9; ARVI loses it at t = 6 for good.
    seen = np.ones(21, dtype=bool)
    seen[5:9] = False
    _force_observed(sweep / "attn_in_sight", seen)
    seen = np.ones(21, dtype=bool)
    seen[6:] = False
    _force_observed(sweep / "arvi_in_sight", seen)
    aggregate(sweep)
    return sweep


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if name in ("href", "src") and value is not None:
                self.links.append(value)


def _links(index: Path) -> list[str]:
    parser = _Links()
    parser.feed(index.read_text(encoding="utf-8"))
    return parser.links


def _check_links(folder: Path) -> set[Path]:
    """Every href/src of folder/index.html: a relative path to an existing file inside the
    folder, or an anchor of the page; returns the files named."""
    index = folder / "index.html"
    page = index.read_text(encoding="utf-8")
    named = set()
    for link in _links(index):
        if link.startswith("#"):
            assert f'id="{link[1:]}"' in page, link
            continue
        url = urlparse(link)
        assert not url.scheme and not url.netloc and not link.startswith("/"), link
        path = (folder / unquote(url.path)).resolve()
        assert path.is_relative_to(folder.resolve()), link
        assert path.is_file(), link
        named.add(path)
    return named


def test_index_links_only_files_that_exist_and_names_every_one(sweep):
    out = sweep / "aggregate"
    named = _check_links(out)
    written = {p.resolve() for p in out.rglob("*") if p.is_file() and p.name != "index.html"}
    assert written <= named  # every table, figure and video is on the page
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "<script" not in page and "http" not in page  # no code, no network
    for name in ("recovery.png", "visit_freq_map.png", "eval_qv.png", "in_sight_q.csv"):
        assert (out / name).resolve() in named
    videos = sorted((out / "videos").rglob("*.mp4"))
    assert [p.parent.name for p in videos] == ["arvi_in_sight", "attn_in_sight"]
    for v in videos:
        job = sweep / v.parent.name / v.name
        assert v.read_bytes() == job.read_bytes()
        assert read_frames(v).shape[0] == 21


def test_stale_videos_leave_the_page_and_the_folder_moves_whole(sweep, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep, copy)
    (copy / "arvi_in_sight" / "episode_000.mp4").unlink()
    aggregate(copy)  # into the copied aggregate folder, which holds both videos
    out = copy / "aggregate"
    assert [p.parent.name for p in (out / "videos").rglob("*.mp4")] == ["attn_in_sight"]
    assert not (out / "videos" / "arvi_in_sight").exists()
    moved = tmp_path / "moved"
    shutil.move(out, moved)
    assert (moved / "videos" / "attn_in_sight" / "episode_000.mp4").resolve() in _check_links(moved)


def test_recovery_picks_the_episode_and_steps_by_its_rule(sweep):
    _, _, ok = _collect_jobs(sweep)
    pick = episode_figures.pick_recovery(ok)
    assert pick is not None and pick.episode == 0 and pick.attn_recovers
    assert pick.steps == {"attn": (8, 18), "arvi": (9, 19)}
    img = matplotlib.image.imread(sweep / "aggregate" / "recovery.png")
    assert img.shape[0] > 1000 and img[..., :3].std() > 0.05
    # Its panels are the replayed frames of those steps, cropped to the map.
    job = pick.jobs["arvi"]
    (frame,) = episode_figures._map_frames(job, 0, [19])
    trace = job.traces.episode(0)
    env = replay.replay_env(replay.run_config(job.folder), trace.steps)
    (full,) = replay.frames(env, trace, [19])
    np.testing.assert_array_equal(frame, full[:, : frame.shape[1]])


def test_recovery_needs_both_agents_to_lose_the_target(sweep, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep, copy)
    _force_observed(copy / "arvi_in_sight", np.ones(21, dtype=bool))
    _, _, ok = _collect_jobs(copy)
    assert episode_figures.pick_recovery(ok) is None
    assert episode_figures.plot_recovery(ok, tmp_path / "r.png") is None
    assert not (tmp_path / "r.png").exists()


def test_first_loss():
    seen = np.array([1, 1, 0, 1, 1, 0, 0, 0, 0, 1], dtype=bool)
    assert episode_figures.first_loss(seen) == 5  # the loss at 2 lasts one state only
    assert episode_figures.first_loss(seen, hold=1) == 2
    assert episode_figures.first_loss(np.array([0, 0, 1, 1], dtype=bool)) is None
    assert episode_figures.first_loss(np.array([1, 1, 0, 0], dtype=bool)) is None  # too late
    two = np.array([[1, 0], [0, 1], [0, 0], [0, 0], [0, 0], [0, 0]], dtype=bool)
    assert episode_figures.first_loss(two) == 2  # neither target in view from t = 2


def test_visit_freq_map_counts_the_scanned_cells(sweep):
    img = matplotlib.image.imread(sweep / "aggregate" / "visit_freq_map.png")
    assert img.shape[0] > 800 and img[..., :3].std() > 0.05
    job = sweep / "attn_empty"
    traces = replay.StoredTraces(job / "positions.npz")
    trace = traces.episode(0)
    env = replay.replay_env(replay.run_config(job), trace.steps, render=False)
    counts = replay.scan_counts(env, trace)
    # Each state scans the cells of its fan once; the robot's own cell at every state.
    assert counts.max() <= trace.steps + 1
    cx, cy = env.unwrapped.grid.cell_of(trace.pose[0, :2])
    assert counts[cy, cx] >= 1
    # The cells scanned while no target was in view are the environment's visit count.
    assert np.all(counts >= env.unwrapped.visit_count)

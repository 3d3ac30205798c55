"""Reports: statistics by hand, figures from real and hand-made run folders, report.html for a run and a grid
(checked in headless Chromium where one is installed), and TensorBoard event files read back."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dqnlab.config import ConfigError, load_config
from dqnlab.report import plots
from dqnlab.report.html import write_report
from dqnlab.report.stats import bootstrap_ci, iqm, summarize
from dqnlab.training.run import run

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
TINY = ["train.total_steps=3000", "train.eval_every=1000", "train.record_values=true"]


def assert_png(path: Path, min_side: int = 100) -> None:
    from matplotlib.image import imread

    assert path.exists() and path.stat().st_size > 1000, path
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = imread(path)
    assert image.ndim == 3 and image.shape[0] >= min_side and image.shape[1] >= min_side


def count_img(html: str) -> int:
    return len(re.findall(r"<img\b", html))


def embedded_pngs(html: str) -> list[bytes]:
    import base64

    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)]


@pytest.fixture(scope="module")
def real_run(tmp_path_factory) -> Path:
    """A real CartPole run of 3,000 env steps with values.csv (about a second of training)."""
    out = tmp_path_factory.mktemp("run") / "cartpole"
    run(load_config("cartpole", TINY), out, progress=False)
    return out


@pytest.fixture(scope="module")
def grid_dir(tmp_path_factory) -> Path:
    """A grid folder of two real trials (networks a and b, seed 0) and one failed trial without a folder."""
    grid = tmp_path_factory.mktemp("grid") / "grid"
    trials = []
    for net, hidden in (("a", "[32]"), ("b", "[64, 64]")):
        rel = f"trials/{net}/s0"
        run(load_config("cartpole", ["train.total_steps=2000", "train.eval_every=1000", f"net.hidden={hidden}"]),
            grid / rel, progress=False)
        (grid / rel / "done.json").write_text("{}")
        trials.append({"id": f"{net}/s0", "labels": {"net": net, "seed": "0"}, "run_dir": rel,
                       "status": "finished", "error": None})
    trials.append({"id": "c/s0", "labels": {"net": "c", "seed": "0"}, "run_dir": "trials/c/s0",
                   "status": "failed", "error": "ConfigError: net.hidden <must> be non-empty"})
    (grid / "grid.json").write_text(json.dumps({
        "name": "nets & seeds", "description": "two networks <tiny>", "axes": ["net", "seed"], "rows": "net",
        "cols": None, "trials": trials}))
    (grid / "table.csv").write_text("net,trials,final_eval_iqm\na,1,123.4\nb,1,150.0\nc,0,\n")
    (grid / "table.md").write_text("| net | trials |\n|---|---|\n")
    return grid


def write_fake_run(folder: Path, episodes: int, *, mountaincar: bool = False, score: bool = False,
                   crowd: bool = False, description: str = "") -> Path:
    """A hand-made run folder: config.yaml, metrics.csv (with the newer columns where asked), evals.csv."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.yaml").write_text(f"name: fake\ndescription: {json.dumps(description)}\nseed: 0\n")
    (folder / "summary.json").write_text(json.dumps({"status": "finished", "env_steps": episodes * 200}))
    cols = ["episode", "step", "return", "length", "epsilon", "loss", "wall_s"]
    cols += ["score", "train_return", "max_position"] if (mountaincar or score) else []
    cols += ["variability", "top_action", "success", "collision", "timeout"] if crowd else []
    lines = [",".join(cols)]
    for e in range(1, episodes + 1):
        row = [e, e * 200, -200 + e, 200 - e, max(0.01, 1 - e / episodes), "" if e < 3 else 0.5 / e, e * 0.1]
        if mountaincar or score:
            row += [-150 + e if score else -200 + e, -190 + e, -0.5 + e / episodes if mountaincar else ""]
        if crowd:  # every third episode a success, the rest collisions, then timeouts; turning right more and more
            end = "success" if e % 3 == 0 else ("collision" if e < episodes / 2 else "timeout")
            row += [min(1.0, 0.2 + e / episodes), 0 if e > episodes / 2 else e % 21,
                    *(str(end == k) for k in ("success", "collision", "timeout"))]
        lines.append(",".join(str(c) for c in row))
    (folder / "metrics.csv").write_text("\n".join(lines) + "\n")
    (folder / "evals.csv").write_text("step,mean,std,min,max,episodes,train_wall_s,score_mean,score_std\n"
                                      "1000,-200,0,-200,-200,5,1.0,-180,0\n2000,-150,3,-155,-145,5,2.0,-120,3\n")
    return folder


# ---------------------------------------------------------------- stats


def test_iqm_by_hand():
    assert iqm([7.0]) == 7.0
    assert iqm([1, 2]) == 1.5  # int(0.5) = 0 cut: the mean
    assert iqm([1, 2, 9]) == 4.0  # int(0.75) = 0 cut: the mean
    assert iqm([4, 1, 3, 2]) == 2.5  # cut 1 each end: (2 + 3) / 2
    assert iqm([0, 0, 0, 100]) == 0.0
    assert iqm([5, 1, 4, 2, 3]) == 3.0  # cut 1: (2 + 3 + 4) / 3
    assert iqm([10, 1, 100, 5, 7, 3]) == 6.25  # sorted 1 3 5 7 10 100, cut 1: (3 + 5 + 7 + 10) / 4
    assert iqm(range(1, 9)) == 4.5  # cut 2: (3 + 4 + 5 + 6) / 4
    assert iqm(np.array([[1.0, 2.0], [3.0, 4.0]])) == 2.5
    with pytest.raises(ValueError, match="no values"):
        iqm([])
    with pytest.raises(ValueError, match="finite"):
        iqm([1.0, math.nan])


def test_iqm_matches_trim_mean_definition():
    rng = np.random.default_rng(1)
    for n in range(1, 30):
        x = rng.normal(size=n)
        cut = int(0.25 * n)  # scipy.stats.trim_mean(x, 0.25)
        assert iqm(x) == pytest.approx(np.sort(x)[cut:n - cut].mean())


def test_bootstrap_ci_by_hand():
    # two values: resampled means are 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4, so the 95% interval is (0, 1)
    assert bootstrap_ci([0.0, 1.0], statistic=np.mean) == (0.0, 1.0)
    assert bootstrap_ci([3.0]) == (3.0, 3.0)
    assert bootstrap_ci([2.0, 2.0, 2.0, 2.0]) == (2.0, 2.0)
    x = np.arange(20.0)
    low, high = bootstrap_ci(x)
    assert low < iqm(x) < high and bootstrap_ci(x) == (low, high)  # deterministic for a seed
    narrow = bootstrap_ci(x, confidence=0.5)
    assert low <= narrow[0] <= narrow[1] <= high
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_ci(x, confidence=1.0)


def test_summarize_by_hand():
    s = summarize([1, 2, 3, 4])
    assert s["mean"] == 2.5 and s["iqm"] == 2.5 and s["n"] == 4
    assert s["std"] == pytest.approx(math.sqrt(5 / 3))  # sample std: squared deviations 5.0 over n - 1 = 3
    assert 1.0 <= s["ci_low"] <= 2.5 <= s["ci_high"] <= 4.0 and s["few"]
    one = summarize([5.0])
    assert one == {"mean": 5.0, "std": None, "iqm": 5.0, "ci_low": 5.0, "ci_high": 5.0, "n": 1, "few": True}
    five = summarize([2, 4, 4, 4, 6])  # squared deviations 4 + 0 + 0 + 0 + 4 = 8, over 4: variance 2
    assert five["std"] == pytest.approx(math.sqrt(2)) and not five["few"] and five["iqm"] == 4.0


# ---------------------------------------------------------------- plots


def test_trailing_mean():
    np.testing.assert_allclose(plots.trailing_mean(np.array([1.0, 2, 3, 4]), 2), [1, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(plots.trailing_mean(np.array([1.0, np.nan, 3]), 5), [1, 1, 2])
    assert plots.trailing_mean(np.array([]), 3).size == 0


def test_plots_of_a_real_run(real_run, tmp_path):
    assert_png(plots.training_curve(real_run, tmp_path / "curve.png"))
    assert_png(plots.eval_curve([real_run], tmp_path / "evals.png"))
    assert_png(plots.training_band([real_run, real_run], tmp_path / "band.png", label="cartpole", band="std"))
    written = plots.study0(real_run, tmp_path / "study0")
    assert [p.name for p in written] == ["study0_length.png", "study0_values.png", "study0_epsilon_loss.png"]
    for p in written:
        assert_png(p)
    assert not plots.has_data(real_run, "metrics.csv", "max_position")


def test_plots_tolerate_missing_and_empty_files(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "metrics.csv").write_text("")
    assert_png(plots.training_curve(empty, tmp_path / "a.png"))
    assert_png(plots.eval_curve([empty, tmp_path / "missing"], tmp_path / "b.png"))
    assert_png(plots.mountaincar(empty, tmp_path / "c.png"))
    assert_png(plots.group_band({"none": [empty]}, tmp_path / "d.png"))
    assert [p.name for p in plots.study0(empty, tmp_path / "s")] == ["study0_length.png", "study0_epsilon_loss.png"]
    (empty / "values.csv").write_text("episode,t,q_taken,return\n")  # header only
    assert len(plots.study0(empty, tmp_path / "s")) == 3


def test_mountaincar_and_score_columns(tmp_path):
    mc = write_fake_run(tmp_path / "mc", 40, mountaincar=True, score=True)
    assert plots.has_data(mc, "metrics.csv", "max_position")
    assert_png(plots.mountaincar(mc, tmp_path / "mc.png"))
    assert_png(plots.training_curve(mc, tmp_path / "curve.png"))
    assert_png(plots.eval_curve([mc], tmp_path / "evals.png"))
    y, what = plots._score(plots.metrics(mc))
    assert what == "score" and y[0] == -149
    plain = write_fake_run(tmp_path / "plain", 5, mountaincar=True)  # score column equal to return
    assert plots._score(plots.metrics(plain))[0][0] == -199
    no_position = write_fake_run(tmp_path / "np", 5, score=True)  # columns there, max_position empty
    assert not plots.has_data(no_position, "metrics.csv", "max_position")


def test_band_aggregates_only_where_runs_have_data(tmp_path):
    short = write_fake_run(tmp_path / "short", 10)
    long = write_fake_run(tmp_path / "long", 30)
    grid, lengths, what = plots._band_series([short, long], window=1)
    assert grid.shape == (2, 30) and sorted(lengths.tolist()) == [10, 30] and what == "return"
    assert np.isfinite(grid[:, :10]).all() and np.isnan(grid[0, 10:]).all() and np.isfinite(grid[1]).all()
    out = plots.group_band({"x": [short, long], "y": [long]}, tmp_path / "band.png", window=5)
    assert_png(out)
    with pytest.raises(ValueError, match="band"):
        plots.group_band({"x": [short]}, tmp_path / "bad.png", band="iqr")  # type: ignore[arg-type]


def test_crowdnav_plot_of_episode_ends(tmp_path):
    crowd = write_fake_run(tmp_path / "crowd", 60, crowd=True)
    assert plots.has_data(crowd, "metrics.csv", "success")  # True / False cells count as data
    rows = plots.metrics(crowd)
    success = plots._flag(rows, "success")
    assert success.tolist() == [float(e % 3 == 0) for e in range(1, 61)]
    ends = sum(plots._flag(rows, k) for k in ("success", "collision", "timeout"))
    assert np.all(ends == 1)  # exactly one end per episode, read back from True / False
    assert_png(plots.crowdnav(crowd, tmp_path / "crowd.png", window=10))
    assert not plots.has_data(write_fake_run(tmp_path / "plain", 5), "metrics.csv", "success")  # no such column
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "metrics.csv").write_text("")
    assert_png(plots.crowdnav(empty, tmp_path / "none.png"))  # "no data", not an error


# ---------------------------------------------------------------- html


def test_run_report(real_run):
    out = write_report(real_run)
    assert out == real_run / "report.html"
    html = out.read_text()
    # training, evaluations and study 000's three figures
    assert count_img(html) == 5
    pngs = embedded_pngs(html)
    assert len(pngs) == 5 and all(p[:8] == PNG_SIGNATURE for p in pngs)
    assert "final_eval_mean" in html and "<pre>" in html and "record_values: true" in html
    assert "MountainCar" not in html and "<video" not in html
    assert "http://" not in html and "https://" not in html  # nothing fetched
    assert 'addEventListener("load"' in html and "document.body.dataset.images" in html


def test_run_report_mountaincar_recording_and_escaping(tmp_path):
    from PIL import Image

    mc = write_fake_run(tmp_path / "mc", 30, mountaincar=True, description="<script>alert(1)</script> & co")
    frames = [Image.new("RGB", (16, 16), (i * 80, 0, 0)) for i in range(3)]
    frames[0].save(mc / "recording.gif", save_all=True, append_images=frames[1:], duration=100)
    (mc / "recording.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42")
    html = write_report(mc).read_text()
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in html and "<script>alert" not in html
    assert "MountainCar (study 002)" in html and "study 000" not in html  # no values.csv: no study 000 panel
    assert 'src="data:image/gif;base64,' in html and '<video controls muted loop src="data:video/mp4;base64,' in html
    # training, evaluations, MountainCar, the GIF
    assert count_img(html) == 4


def test_run_report_shows_crowd_ends_only_where_logged(tmp_path, real_run):
    html = write_report(write_fake_run(tmp_path / "crowd", 40, crowd=True)).read_text()
    assert "Crowd navigation: how episodes ended" in html
    # training, evaluations, the crowd figure
    assert count_img(html) == 3
    assert "Crowd navigation" not in write_report(real_run).read_text()


def test_report_of_a_folder_that_is_neither(tmp_path):
    from dqnlab.errors import RunFolderError

    with pytest.raises(RunFolderError, match="neither a run folder"):
        write_report(tmp_path)


def test_grid_report(grid_dir):
    html = write_report(grid_dir, trial_reports=True).read_text()
    assert "<h1>nets &amp; seeds</h1>" in html and "two networks &lt;tiny&gt;" in html
    assert "<th>final_eval_iqm</th>" in html and "123.4" in html  # table.csv
    assert "Failures" in html and "net.hidden &lt;must&gt; be non-empty" in html
    assert "net = a" in html and "net = b" in html and "net = c" in html
    # a band and an evaluation plot per cell with finished trials (a, b), and all cells together
    assert count_img(html) == 5
    assert all(p[:8] == PNG_SIGNATURE for p in embedded_pngs(html))
    for net in ("a", "b"):
        assert f'href="trials/{net}/s0/report.html"' in html
        assert (grid_dir / "trials" / net / "s0" / "report.html").exists()
    assert 'href="trials/c/s0/report.html"' not in html


# ---------------------------------------------------------------- headless browser


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def browser_image_count(html_path: Path, profile: Path) -> tuple[int, int]:
    binary = find_chromium()
    if binary is None:
        pytest.skip("no Chromium binary on PATH: install the Debian package with `apt-get install -y chromium`")
    result = subprocess.run(
        [binary, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--dump-dom", html_path.resolve().as_uri()],
        capture_output=True, text=True, timeout=60, check=False)
    match = re.search(r'<body[^>]*\bdata-images="(\d+)/(\d+)"', result.stdout)
    assert match, f"no data-images on <body> (exit {result.returncode}): {result.stderr[-2000:]}"
    return int(match.group(1)), int(match.group(2))


@pytest.mark.skipif(sys.platform == "win32", reason="headless Chromium check runs on Linux / macOS")
def test_reports_show_every_image_in_chromium(real_run, grid_dir, tmp_path):
    for folder in (real_run, grid_dir):
        report = write_report(folder)
        n = count_img(report.read_text())
        assert n >= 1
        assert browser_image_count(report, tmp_path / "profile") == (n, n)


# ---------------------------------------------------------------- tensorboard


def test_tensorboard_log_reads_back(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from dqnlab.training.tensorboard import TensorBoardLog

    tb = TensorBoardLog(tmp_path)
    tb.episode({"episode": 1, "step": 10, "return": 10.0, "length": 10, "epsilon": 1.0, "loss": None})
    tb.episode({"episode": 2, "step": 30, "return": 20.0, "length": 20, "epsilon": 0.5, "loss": 0.25,
                "score": -3.0})
    tb.evaluation({"step": 30, "mean": 15.5, "std": 1.0, "score_mean": 7.0})
    tb.evaluation({"step": 60, "mean": 40.0, "score_mean": None})
    tb.close()
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
    acc = EventAccumulator(str(tmp_path / "tb"))
    acc.Reload()

    def scalars(tag: str) -> list[tuple[int, float]]:
        return [(e.step, pytest.approx(e.value)) for e in acc.Scalars(tag)]

    assert set(acc.Tags()["scalars"]) == {"episode/return", "episode/length", "episode/score", "train/epsilon",
                                          "train/loss", "eval/mean", "eval/score_mean"}
    assert scalars("episode/return") == [(10, 10.0), (30, 20.0)]
    assert scalars("episode/length") == [(10, 10.0), (30, 20.0)]
    assert scalars("episode/score") == [(30, -3.0)]
    assert scalars("train/epsilon") == [(10, 1.0), (30, 0.5)]
    assert scalars("train/loss") == [(30, 0.25)]
    assert scalars("eval/mean") == [(30, 15.5), (60, 40.0)]
    assert scalars("eval/score_mean") == [(30, 7.0)]


def test_tensorboard_missing_is_a_config_error(tmp_path, monkeypatch):
    from dqnlab.training.tensorboard import TensorBoardLog

    monkeypatch.setitem(sys.modules, "tensorboard", None)  # import tensorboard -> ImportError
    for name in [m for m in sys.modules if m.startswith("torch.utils.tensorboard")]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(ConfigError, match=r"pip install 'dqnlab\[tensorboard\]'"):
        TensorBoardLog(tmp_path)
    assert not (tmp_path / "tb").exists()


def test_training_with_tensorboard_writes_every_episode(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from dqnlab.training.log import read_csv

    out = tmp_path / "run"
    run(load_config("cartpole", ["train.total_steps=2000", "train.eval_every=1000", "train.tensorboard=true"]),
        out, progress=False)
    acc = EventAccumulator(str(out / "tb"))
    acc.Reload()
    metrics, evals = read_csv(out / "metrics.csv"), read_csv(out / "evals.csv")
    assert [(e.step, e.value) for e in acc.Scalars("episode/return")] == \
        [(int(r["step"]), float(r["return"])) for r in metrics]
    assert [e.step for e in acc.Scalars("eval/mean")] == [int(r["step"]) for r in evals]


@pytest.mark.slow
def test_compare_and_report_commands(tmp_path):
    """The commands a user types: a grid runs, writes its table and report; `dqnlab report` rewrites it, and a
    folder that is neither a run nor a grid is refused with exit status 2."""
    import yaml

    grid = tmp_path / "g.yaml"
    grid.write_text(yaml.safe_dump({
        "name": "g", "base": "cartpole", "axes": {"net.name": ["study2-a", "study2-b"], "seed": [0]},
        "set": {"train.total_steps": 1500, "train.eval_every": 500, "train.eval_episodes": 2,
                "train.stop_threshold": None, "train.stop_after_evals": None}, "table": {"rows": "net.name"}}))
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "dqnlab", "compare", str(grid), "--out", str(out),
                           "--workers", "2"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 finished" in done.stdout and "| study2-a |" in done.stdout and (out / "report.html").is_file()
    html = (out / "report.html").read_text()
    assert count_img(html) >= 2 and "study2-a" in html
    again = subprocess.run([sys.executable, "-m", "dqnlab", "report", str(out), "--trial-reports"],
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert (out / "trials" / "study2-a" / "s0" / "report.html").is_file()
    bad = subprocess.run([sys.executable, "-m", "dqnlab", "report", str(tmp_path)], capture_output=True, text=True)
    assert bad.returncode == 2 and "error:" in bad.stderr
    listed = subprocess.run([sys.executable, "-m", "dqnlab", "compare", str(grid), "--out", str(out), "--list"],
                            capture_output=True, text=True)
    assert listed.returncode == 0 and "study2-a/s0" in listed.stdout and "finished" in listed.stdout
    unknown = subprocess.run([sys.executable, "-m", "dqnlab", "compare", "nope"], capture_output=True, text=True)
    assert unknown.returncode == 2 and "unknown grid 'nope'" in unknown.stderr

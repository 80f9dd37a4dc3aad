import base64
import json
import shutil
from dataclasses import dataclass, field
from html.parser import HTMLParser
from urllib.parse import unquote

import numpy as np
import pytest

from sporadic.experiments.rundir import RunDir
from sporadic.report.html import build_report, render_markdown


@dataclass(frozen=True)
class Budget:
    episodes: int = 4
    horizon_s: float = 12.5


@dataclass(frozen=True)
class ReportConfig:
    seed: int = 3
    name: str = "demo <run>"
    budget: Budget = field(default_factory=Budget)


def _red_figure(run, name, caption):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(4, 2), facecolor=(1.0, 0.0, 0.0))
    path = run.save_figure(fig, name, caption=caption, dpi=60, facecolor=(1.0, 0.0, 0.0))
    plt.close(fig)
    return path


def _video(run, name):
    import imageio.v2 as imageio

    frames = np.zeros((12, 64, 64, 3), np.uint8)  # a black (blank) first frame, then
    for i in range(1, 12):  # green bars, to find in a screenshot: frame 1 is the poster
        frames[i, :, : 5 * (i + 1) + 24, 1] = 255
    path = run.video_path(name)
    with run.atomic_path(path) as tmp:
        writer = imageio.get_writer(tmp, format="FFMPEG", fps=6, codec="libx264")
        for frame in frames:
            writer.append_data(frame)
        writer.close()
    return path


@pytest.fixture
def run_dir(tmp_path):
    with RunDir(tmp_path / "runs" / "demo", console=False) as run:
        run.save_config(ReportConfig())
        run.write_metrics(
            {
                "reward": 1.25,
                "steps": 40,
                "solved": True,
                "recognition": {"accuracy": 0.875, "missing_link": [3, 4]},
                "per_skill": [
                    {"skill": "approach", "error": 0.1},
                    {"skill": "grip", "error": 0.4},
                ],
            }
        )
        _red_figure(run, "red square", "Fig. 5: a red rectangle.")
        _video(run, "observed")
        run.set_caption(run.video_path("observed"), "The observed episode.")
        run.write_text("summary.csv", "condition,metric,mean\nguided,steps,12.5\n")
    return run.path


class _Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _parse(text):
    parser = _Collect()
    parser.feed(text)
    return parser.tags


def test_report_discovers_config_metrics_tables_figures_and_videos(run_dir):
    path = build_report(run_dir, sections=[("Notes", "Ran **fine**.\n\n- one\n- two")])
    assert path == run_dir / "report.html"
    text = path.read_text()
    tags = _parse(text)
    imgs = [a["src"] for t, a in tags if t == "img"]
    videos = [a["src"] for t, a in tags if t == "video"]
    sources = [a for t, a in tags if t == "source"]
    assert imgs == ["figures/red%20square.png"]
    assert videos == ["video/observed.mp4"]
    assert sources[0]["type"] == "video/mp4"
    for src in imgs + videos:
        assert not src.startswith(("/", "file:"))  # relative: the directory can move
        assert (run_dir / unquote(src)).is_file()
    assert "Fig. 5: a red rectangle." in text
    assert "The observed episode." in text
    # nested metrics: a table of their own, rows named without the group's prefix
    assert "<h3>recognition</h3>" in text and "<th>accuracy</th><td class=num>0.875</td>" in text
    assert "<th>skill</th>" in text and "grip" in text  # list of records as a table
    assert "summary.csv" in text and "guided" in text
    assert "budget.horizon_s" in text and "12.5" in text
    assert "demo &lt;run&gt;" in text  # config values are escaped
    assert "<strong>fine</strong>" in text and "<li>two</li>" in text
    assert "status complete" in text
    assert not [p for p in run_dir.iterdir() if ".tmp" in p.name]


def test_each_video_shows_its_first_meaningful_frame_as_its_poster(run_dir):
    import io

    from PIL import Image

    from sporadic.world.video import read_video_frames

    tags = _parse(build_report(run_dir).read_text())
    (video,) = [a for t, a in tags if t == "video"]
    head, data = video["poster"].split(",", 1)
    assert head == "data:image/png;base64"  # in the page: the report adds no file
    poster = np.asarray(Image.open(io.BytesIO(base64.b64decode(data))))
    frames = read_video_frames(run_dir / "video" / "observed.mp4", max_frames=3)
    assert frames[0].std() < 1  # the black first frame is passed over ...
    np.testing.assert_array_equal(poster, frames[1])  # ... for the first one with content
    assert sorted(p.name for p in (run_dir / "video").iterdir()) == ["observed.mp4",
                                                                     "observed.txt"]


def test_report_of_an_interrupted_run_says_so(tmp_path):
    run = RunDir(tmp_path / "r", console=False)
    run.write_metrics({"x": 1})
    text = build_report(run.path, title="Half").read_text()
    assert "Incomplete" in text and "not to be trusted" in text
    assert "<title>Half</title>" in text


def test_report_refuses_a_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        build_report(tmp_path / "nothing")


def test_markdown_escapes_html_and_unsafe_links():
    out = render_markdown("<script>alert(1)</script> [x](javascript:alert(1)) [ok](figures/a.png)")
    assert "<script>" not in out and "&lt;script&gt;" in out
    assert 'href="javascript' not in out
    assert '<a href="figures/a.png">ok</a>' in out
    assert render_markdown("# Title\n\n```\na < b\n```\n1. first\n2. second") == (
        "<h3>Title</h3><pre><code>a &lt; b</code></pre><ol><li>first</li><li>second</li></ol>"
    )


def test_report_renders_in_headless_chromium_after_the_directory_moves(run_dir, tmp_path, browse):
    build_report(run_dir, title="Moved run")
    moved = tmp_path / "elsewhere" / "archive"
    moved.parent.mkdir()
    shutil.move(run_dir, moved)
    url = (moved / "report.html").as_uri()

    dom = browse("--dump-dom", url)
    tags = _parse(dom)
    assert ("h1", {}) in tags and "Moved run" in dom
    assert [a["src"] for t, a in tags if t == "img"] == ["figures/red%20square.png"]
    assert [a["src"] for t, a in tags if t == "video"] == ["video/observed.mp4"]
    assert "Fig. 5: a red rectangle." in dom

    shot = tmp_path / "shot.png"
    browse(f"--screenshot={shot}", "--window-size=1280,2400", url)
    import matplotlib.image as mpimg

    pixels = mpimg.imread(shot)[..., :3]
    assert pixels.shape[:2] == (2400, 1280)
    assert pixels.std() > 0.05  # not blank
    red = (pixels[..., 0] > 0.9) & (pixels[..., 1] < 0.1) & (pixels[..., 2] < 0.1)
    # The red figure was loaded through its relative path and drawn (240 x 120 px).
    assert red.sum() > 0.8 * 240 * 120, red.sum()
    # The video's poster, its first frame with content (34 green columns of 64 px, partly
    # darkened by the player's control overlay), is on the page; nothing else is this green.
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    green = (g > r + 0.25) & (g > b + 0.25)
    assert green.sum() > 0.2 * 64 * 64, green.sum()


def test_sections_must_be_pairs(run_dir):
    with pytest.raises(TypeError, match="heading, text"):
        build_report(run_dir, sections=["just text"])
    assert json.loads((run_dir / "metrics.json").read_text())["steps"] == 40

"""`sporadic demo` on a tiny budget as a user meets it: the terminal summary, `--json`, and
the report rendered in headless Chromium -- the summary first, holding the run's headline
numbers, and the summary and Fig. 5 on the first screenful (1280 x 800).

The default suite runs the demo once, here (the ``demo`` fixture, on one xdist worker):
these tests and the demo's smoke test read that one run."""

import json
import os
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from sporadic.report.story import demo_story, lookup

# the two tests that read one run share it on one xdist worker (make test: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("demo")

TINY = ["max_steps=60", "video_width=160", "video_height=120", "approach_ball_traces=150",
        "life_seconds=150", "guided_budget=60", "guided_tests=1", "final_tests=1",
        "observe_steps=300", "noise_draws=2"]
"""A demo of about a minute: too small to learn the lift, big enough to find it."""

HEADLINES = ("lift.steps", "lift.viterbi.recall_B", "lift.viterbi.recall_G",
             "lift.viterbi.agreement", "guided.final_success")
"""Numbers the summary must hold whatever the budget; plus how exploration went (below)."""

SCREEN = (1280, 800)


def run_demo(out, *extra):
    script = Path(sys.executable).parent / "sporadic"
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "sporadic.cli"]
    args = ["demo", "--out", str(out), *[a for s in TINY for a in ("--set", s)], *extra]
    env = {**os.environ, "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1",
           "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "run"
    proc = run_demo(out)
    return proc, out, json.loads((out / "metrics.json").read_text())


def test_demo_ends_with_a_short_summary_naming_the_report(demo):
    proc, out, metrics = demo
    lines = proc.stdout.splitlines()
    assert 5 <= len(lines) <= 25, proc.stdout
    assert f"report:  {out / 'report.html'}" in lines
    assert (out / "report.html").is_file()
    assert "{" not in proc.stdout  # not the metrics JSON
    text = " ".join(" ".join(lines).split())
    for line in demo_story(metrics):
        assert line.label in text
        for number in line.numbers:
            assert number.text in text, (number, proc.stdout)


def test_demo_prints_nothing_but_its_summary_and_json_prints_exactly_the_metrics(
        demo, tmp_path, monkeypatch, capsys):
    proc, out, metrics = demo
    lines = proc.stdout.splitlines()  # no stray output of the experiment around the summary
    assert lines[0].startswith("sporadic demo: done") and lines[-1].startswith("metrics: ")
    # --json on the demo command, its run replayed from the one above (not run again)
    from sporadic import cli
    from sporadic.experiments import registry

    def replay(exp, config, target, *, force=False):
        assert exp.name == "demo" and (config.max_steps, config.guided_budget) == (60, 60)
        shutil.copytree(out, target)
        return json.loads((Path(target) / "metrics.json").read_text())

    monkeypatch.setattr(registry, "run_experiment", replay)
    args = ["demo", "--out", str(tmp_path / "run"), "--json", "--no-report"]
    assert cli.main([*args, *[a for s in TINY for a in ("--set", s)]]) == 0
    assert json.loads(capsys.readouterr().out) == metrics


def test_the_demo_run_is_complete_and_its_report_shows_every_figure(demo):
    _, out, metrics = demo
    assert (out / "COMPLETE").is_file()
    assert json.loads((out / "config.json").read_text())["seed"] == 0
    report = (out / "report.html").read_text()
    for name in ("demonstration_perception", "fig5_recognition", "learning_curve"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000, name
        assert f'src="figures/{name}.png"' in report, name
    for video in sorted((out / "video").glob("*.mp4")):
        assert f'src="video/{video.name}"' in report
        assert 'poster="data:image/png;base64,' in report
    for row in metrics.get("models", []):
        assert (out / row["file"]).exists() and row["file"] in report, row


class _Body(HTMLParser):
    """The tags of the body, in order, with their attributes."""

    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


_PROBE = """<script>
window.addEventListener("load", () => {
  const box = (e) => { const b = e.getBoundingClientRect();
                       return [b.left, b.top, b.right, b.bottom]; };
  const img = document.querySelector("#fig5 img");
  const content = [...document.body.children].filter((e) => !["H1", "SCRIPT"].includes(e.tagName));
  const out = {first: content[0].id, summary: box(document.getElementById("summary")),
               fig5: box(img), fig5_width: img.naturalWidth, fig5_done: img.complete,
               after: content.slice(1).map((e) => box(e)[1])};
  const pre = document.createElement("pre");
  pre.id = "probe";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def test_demo_report_opens_with_the_summary_and_fig5_in_chromium(demo, browse, tmp_path):
    _, out, metrics = demo
    url = (out / "report.html").as_uri()
    dom = browse("--dump-dom", url)

    # the summary block is the first content after the title
    tags = _Body()
    tags.feed(dom[dom.index("<body"):])
    blocks = [(t, a) for t, a in tags.tags[1:] if t in ("section", "figure", "p", "div", "table")]
    assert blocks[0] == ("section", {"id": "summary"}), blocks[:3]
    summary = dom[dom.index('<section id="summary"'):]
    summary = summary[: summary.index("</section>")]

    # ... and holds the run's headline numbers, each as recorded in metrics.json
    numbers = _Numbers()
    numbers.feed(summary)
    shown = {k: v for k, v, _ in numbers.found}
    explored = ("guided.seconds_to_goal", "guided.traces_to_goal") if metrics["guided"][
        "reached"] else ("guided.seconds_censored", "guided.traces_spent")
    for key in (*HEADLINES, *explored):
        assert key in shown, (key, sorted(shown))
    for key, value, text in numbers.found:
        assert value == lookup(metrics, key), key
        if isinstance(value, float) and key.endswith(("recall_B", "recall_G", "agreement",
                                                      "final_success")):
            assert text == f"{100 * value:.0f} %", (key, text)

    # the first screenful shows the summary and Fig. 5, loaded
    probe_page = out / "probe.html"
    probe_page.write_text((out / "report.html").read_text().replace("</body>", _PROBE
                                                                     + "</body>"))
    size = f"--window-size={SCREEN[0]},{SCREEN[1]}"
    probed = browse("--dump-dom", size, "--virtual-time-budget=5000", probe_page.as_uri())
    probe = json.loads(probed[probed.index('<pre id="probe">') + 16:].split("</pre>")[0])
    assert probe["first"] == "summary"
    assert probe["fig5_done"] and probe["fig5_width"] > 600
    for name in ("summary", "fig5"):
        left, top, right, bottom = probe[name]
        assert 0 <= left and right <= SCREEN[0] and 0 <= top and bottom <= SCREEN[1], probe
    assert probe["summary"][3] <= probe["fig5"][1]
    assert min(probe["after"]) >= probe["summary"][1]

    # and the screenshot of that screenful shows Fig. 5's own colours where the probe says
    shot = tmp_path / "report.png"
    browse(f"--screenshot={shot}", size, "--virtual-time-budget=5000", url)
    import matplotlib.image as mpimg

    pixels = (mpimg.imread(shot)[..., :3] * 255).astype(int)
    assert pixels.shape[:2] == (SCREEN[1], SCREEN[0])
    left, top, right, bottom = (int(round(v)) for v in probe["fig5"])
    region = pixels[top:bottom, left:right].reshape(-1, 3)
    figure = (mpimg.imread(out / "figures" / "fig5_recognition.png")[..., :3] * 255).astype(int)
    for colour in _dominant_colours(figure):
        near = np.abs(region - colour).max(axis=1) <= 12
        assert near.mean() > 0.01, (colour, near.mean())
    if os.environ.get("SPORADIC_SCREENSHOT"):
        shutil.copyfile(shot, os.environ["SPORADIC_SCREENSHOT"])


class _Numbers(HTMLParser):
    """(data-key, data-value, shown text) of every marked number."""

    def __init__(self):
        super().__init__()
        self.found, self._open = [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "data-key" in a:
            self._open = [a["data-key"], json.loads(a["data-value"]), ""]

    def handle_data(self, data):
        if self._open is not None:
            self._open[2] += data

    def handle_endtag(self, tag):
        if self._open is not None and tag == "span":
            self.found.append(tuple(self._open))
            self._open = None


def _dominant_colours(image, n=3):
    """The ``n`` most frequent non-grey colours of an image (the bars of Fig. 5)."""
    flat = image.reshape(-1, 3)
    coloured = flat[np.ptp(flat, axis=1) > 60]
    values, counts = np.unique(coloured, axis=0, return_counts=True)
    return values[np.argsort(counts)[::-1][:n]]

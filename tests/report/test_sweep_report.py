"""The report of a sweep, on a real (tiny) sweep of a toy experiment: the per-condition table
holds scipy's intervals of the trials' numbers, each curve metric is drawn with its band, every
trial's report is linked and exists, and a sweep with a report resumes."""

import base64
import json
import re
from dataclasses import dataclass
from html.parser import HTMLParser

import numpy as np
import pytest
from scipy import stats

from sporadic.experiments import registry
from sporadic.experiments.rundir import RunDir
from sporadic.report.html import build_report
from sporadic.report.sweep_data import find_curves, is_sweep


@dataclass(frozen=True)
class ToyConfig:
    seed: int = 0
    """Seed of the toy trial."""
    rate: float = 0.5
    """How fast the toy learns."""


def toy_trial(config, run):
    """A toy trial: a noisy score, a yes/no outcome, a learning curve, a missing value."""
    rng = np.random.default_rng([config.seed, int(1000 * config.rate)])
    seconds = np.cumsum(rng.uniform(5, 15, size=5)).round(1)
    success = np.minimum(1.0, config.rate * seconds / 40 + rng.uniform(0, 0.1, 5)).round(3)
    score = float(config.rate + rng.normal(0, 0.1))
    reached = bool(success[-1] >= 0.8)
    return {
        "score": score,
        "reached": reached,
        "seconds_to_goal": float(seconds[-1]) if reached else None,
        "label": "toy",
        "curve": [{"seconds": 0.0, "traces": 0, "success": 0.0}]
        + [{"seconds": float(s), "traces": k + 1, "success": float(v)}
           for k, (s, v) in enumerate(zip(seconds, success, strict=True))],
    }


TOY = registry.Experiment("toy", toy_trial, ToyConfig, help="A toy learner.",
                          conditions={"slow": {"rate": 0.3}, "fast": {"rate": 1.5}})


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.cells, self.links, self.images, self.ids = [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "td" and "data-key" in a:
            self.cells.append(a)
        if tag == "a":
            self.links.append(a["href"])
        if tag == "img":
            self.images.append(a["src"])


def _parse(path):
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def _sweep(out, seeds=(0, 1, 2)):
    return registry.sweep_experiment(TOY, ToyConfig(), list(seeds), out, backend="serial",
                                     progress=False, console=False)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "toy"
    result = _sweep(out)
    return out, result, build_report(out)


def test_a_sweep_directory_gets_the_sweep_page_with_summary_first(sweep):
    out, _, path = sweep
    assert is_sweep(out) and path == out / "report.html"
    page = _parse(path)
    assert page.ids[:4] == ["summary", "curves", "conditions", "per-condition"]
    text = path.read_text()
    assert "6 of 6" in text and "Student t interval" in text and "Wilson score" in text


def test_the_per_condition_table_holds_scipys_intervals_of_the_trials(sweep):
    out, result, path = sweep
    cells = {(c["data-condition"], c["data-key"]): c for c in _parse(path).cells}
    for cond in ("slow", "fast"):
        recs = [r["metrics"] for r in result.records if r["trial"]["condition"] == cond]
        score = np.array([m["score"] for m in recs])
        lo, hi = stats.t.interval(0.95, len(score) - 1, loc=score.mean(), scale=stats.sem(score))
        cell = cells[(cond, "score")]
        assert cell["data-method"] == "t" and json.loads(cell["data-n"]) == 3
        assert json.loads(cell["data-mean"]) == pytest.approx(score.mean(), rel=1e-12)
        assert json.loads(cell["data-low"]) == pytest.approx(lo, rel=1e-12)
        assert json.loads(cell["data-high"]) == pytest.approx(hi, rel=1e-12)
        k = sum(m["reached"] for m in recs)
        ci = stats.binomtest(k, 3).proportion_ci(method="wilson")
        cell = cells[(cond, "reached")]
        assert cell["data-method"] == "wilson"
        assert json.loads(cell["data-mean"]) == pytest.approx(k / 3)
        assert (json.loads(cell["data-low"]), json.loads(cell["data-high"])) == pytest.approx(
            (ci.low, ci.high), abs=1e-12)
        given = [m["seconds_to_goal"] for m in recs if m["seconds_to_goal"] is not None]
        if given and len(given) < 3:
            assert json.loads(cells[(cond, "seconds_to_goal")]["data-n"]) == len(given)
    assert not any(key == "label" for _, key in cells)  # text is not summarised


def test_each_curve_metric_is_a_figure_in_the_page(sweep):
    out, result, path = sweep
    assert [c.key for c in find_curves(result.records[0]["metrics"])] == ["curve"]
    images = [s for s in _parse(path).images if s.startswith("data:image/png;base64,")]
    assert len(images) == 1
    png = base64.b64decode(images[0].split(",", 1)[1])
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert 'data-key="curve"' in path.read_text()
    assert not (out / "figures").exists() or not list((out / "figures").iterdir())


def test_every_trial_is_linked_to_its_own_report(sweep):
    out, result, path = sweep
    links = [h for h in _parse(path).links if h.startswith("runs/")]
    assert sorted(links) == sorted(f"runs/{r['trial']['id']}/report.html" for r in result.records)
    for rec in result.records:
        trial = out / "runs" / rec["trial"]["id"] / "report.html"
        assert trial.is_file()
        assert f"toy: {rec['trial']['condition']}, seed {rec['trial']['seed']}" in trial.read_text()
        assert json.dumps(rec["metrics"]["score"]) in trial.read_text()  # its data-value


def test_a_reported_sweep_resumes_and_grows(sweep, tmp_path):
    out = tmp_path / "toy"
    _sweep(out, seeds=(0, 1))
    build_report(out)  # writes the trials' reports after the sweep completed
    again = _sweep(out, seeds=(0, 1, 2))
    assert (again.n_skipped, again.n_run) == (4, 2)
    page = build_report(out).read_text()
    assert "6 of 6" in page


def test_an_unfinished_sweep_says_so_and_names_what_is_missing(sweep, tmp_path):
    out = tmp_path / "toy"
    result = _sweep(out, seeds=(0, 1))
    missing = result.records[0]["trial"]["id"]
    (out / "trials" / f"{missing}.json").unlink()
    (out / RunDir.COMPLETE).unlink()
    (out / "trials" / f"{missing}.error.txt").write_text("Traceback ...\nRuntimeError: boom\n")
    text = build_report(out).read_text()
    assert "Incomplete: the sweep has not finished" in text and "3 of 4" in text
    row = re.search(rf"<tr><td>[^<]*(<a [^>]*>)?{missing}(</a>)?</td>.*?</tr>", text)
    assert row and f"trials/{missing}.error.txt" in row.group(0) and "failed" in row.group(0)
    assert "slow (n=1)" in text

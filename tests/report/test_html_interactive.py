"""The interactive HTML page without a browser: embedded trace data, escaping, row links, filter
bars, collapsed run sections, nothing external; and the trace data of a run."""
from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest
from report.interactive_support import BARRIERS, HOSTILE, RUNS, sample_document, trace_data
from report.support import probe, write_synthetic_runs

from pipeline.report.document import anchor_for
from pipeline.report.html import render_html, script_json
from pipeline.report.templates import load_template


class Elements(HTMLParser):
    """Start tags with their attributes, and the text inside each <script> element."""

    def __init__(self) -> None:
        super().__init__()
        self.elements: list[tuple[str, dict]] = []
        self.scripts: list[tuple[dict, str]] = []
        self._script: dict | None = None

    def handle_starttag(self, tag, attrs):
        self.elements.append((tag, dict(attrs)))
        if tag == "script":
            self._script = dict(attrs)
            self.scripts.append((self._script, ""))

    def handle_endtag(self, tag):
        if tag == "script":
            self._script = None

    def handle_data(self, data):
        if self._script is not None:
            attrs, text = self.scripts[-1]
            self.scripts[-1] = (attrs, text + data)

    def find(self, tag: str, **attrs) -> list[dict]:
        return [a for t, a in self.elements if t == tag and all(a.get(k) == v for k, v in attrs.items())]


@pytest.fixture(scope="module")
def page():
    text = render_html(sample_document(trace_runs=2))
    parser = Elements()
    parser.feed(text)
    return text, parser


def test_trace_data_is_embedded_once_per_view_and_parses_back(page):
    text, parser = page
    views = parser.find("details")
    views = [v for v in views if "zoom" in v.get("class", "").split()]
    assert len(views) == 2 and all("hidden" in v for v in views)  # shown by the script only
    data = {a["id"]: body for a, body in parser.scripts if a.get("type") == "application/json"}
    assert sorted(data) == sorted(v["data-traces"] for v in views)
    for i, view in enumerate(views):
        expected = json.loads(json.dumps(trace_data(i)))  # NaN already None: JSON's own values
        assert json.loads(data[view["data-traces"]]) == expected
        assert text.count(f'id="{view["data-traces"]}"') == 1


def test_user_text_is_text_in_the_markup_and_in_the_json(page):
    text, parser = page
    assert "b" not in {tag for tag, _ in parser.elements}
    assert HOSTILE in "".join(probe(text).text)
    plain = [body for attrs, body in parser.scripts if "type" not in attrs]
    assert len(plain) == 1 and plain[0].strip() == load_template("report.js").strip()
    assert len(parser.scripts) == 3  # the page's script and the two views' data, nothing from a note
    for attrs, body in parser.scripts:
        assert "</" not in body and "<!--" not in body, attrs
    names = [line["name"] for a, body in parser.scripts if a.get("type")
             for panel in json.loads(body)["panels"] for line in panel["lines"]]
    assert f"P1 raw {HOSTILE}" in names


def test_script_json_escapes_what_ends_or_bends_a_script_element():
    value = {"note": "</script><!-- <b>", "n": [1.5, None]}
    text = script_json(value)
    assert "</" not in text and "<!--" not in text
    assert json.loads(text) == value


def test_the_page_script_can_be_inlined():
    script = load_template("report.js")
    assert "</" not in script and "<!--" not in script
    assert re.search(r"https?:", script) is None


def test_results_rows_link_to_their_run_sections(page):
    text, parser = page
    ids = {a["id"] for _, a in parser.elements if "id" in a}
    results = text[text.index('<section id="results">'):text.index('<section id="other">')]
    links = re.findall(r'<tr[^>]*><td class="text"><a href="#([^"]+)">([^<]+)</a>', results)
    assert links == [(anchor_for("run", r), r) for r in RUNS]
    assert {anchor for anchor, _ in links} <= ids


def test_filter_bar_lists_each_columns_values_and_each_flag(page):
    text, parser = page
    bars = [a for a in parser.find("div") if a.get("class") == "filter-bar"]
    assert len(bars) == 1 and "hidden" in bars[0]
    block = text[text.index('<div class="filter-bar"'):text.index("</div>", text.index('<div class="filter-bar"'))]
    selects = re.findall(r'<select data-column="(\d+)">(.*?)</select>', block)
    values = {int(c): re.findall(r'<option value="([^"]*)">', body) for c, body in selects}
    assert values == {1: ["", "check", "slit"], 2: ["", "20", "25"],
                      4: ["", "clock_unsynced", "no_video", "sensor_saturated", "—"]}
    assert sorted(set(BARRIERS.values())) == values[1][1:]
    assert 'type="search"' in block and ">5 of 5 runs shown</output>" in block
    other = text[text.index('<section id="other">'):]
    assert "filter-bar" not in other.split("</section>")[0]  # a table without filter columns


def test_value_u_cells_wrap_before_the_uncertainty_only(page):
    text, _ = page
    assert '2.499 <span class="u">± 0.014</span>' in text
    assert "2.499 ± 0.014" in "".join(probe(text).text)
    assert 'class="data wide"' in text


def test_run_sections_are_collapsed_details_with_the_failure_marked(page):
    text, parser = page
    for run in RUNS:
        anchor = anchor_for("run", run)
        start = text.index(f'<section id="{anchor}" class="collapsible">')
        assert text[start:].split(">", 1)[1].lstrip().startswith('<details class="section"><summary><h3>')
    failed = text[text.index(f'id="{anchor_for("run", "R05")}"'):]
    assert "failure-badge" in failed.split("</summary>")[0]
    assert "failure-badge" not in text[text.index(f'id="{anchor_for("run", "R01")}"'):].split("</summary>")[0]
    assert '<section id="results">' in text  # summary subsections stay open


def test_nothing_external(page):
    text, _ = page
    assert "http://" not in text and "https://" not in text
    for target in probe(text).targets:
        assert target.startswith(("data:image/png;base64,", "#")), target[:80]
    for tag in ("<link", "<iframe", "@import", "url("):
        assert tag not in text


def test_figure_without_png_keeps_its_zoomable_view():
    document = sample_document(trace_runs=1)
    figure = document.figures()[0]
    figure.png, figure.error = None, "drawing failed"
    text = render_html(document)
    assert "Figure not shown: drawing failed" in text
    assert text.count('class="zoom"') == 1


def test_sensor_traces_of_a_run_are_compact_and_keep_the_peaks(tmp_path):
    from pipeline.report.inputs import load_inputs
    from pipeline.report.interactive import sensor_traces

    out = tmp_path / "out"
    write_synthetic_runs(out, 1, samples=30000)
    run = load_inputs(out).runs[0]
    data = sensor_traces(run)
    json.dumps(data, allow_nan=False)
    (panel,) = data["panels"]  # not reduced: no F'(t) panel, no arrival, raw lines only
    assert [line["name"] for line in panel["lines"]] == ["P1 raw", "P2 raw", "P3 raw", "P4 raw"]
    assert len(panel["xs"]) == 1 and all(line["x"] == 0 for line in panel["lines"])  # one time axis
    x = np.array(panel["xs"][0])
    assert np.all(np.diff(x) >= 0) and len(x) <= 2 * 1500
    for line, channel in zip(panel["lines"], (run.run.channels[f"P{k}"] for k in range(1, 5)), strict=True):
        assert len(line["y"]) == len(x)
        peak = channel.values.max() / 1e3
        assert max(line["y"]) == pytest.approx(peak, rel=1e-4)  # the envelope keeps the peak


def test_trace_times_keep_the_sample_steps_apart():
    from pipeline.report.interactive import _rounded_times

    t = 9.0 + np.arange(100) / 4000.0  # 0.25 ms steps, 9 s in: 5 significant digits alone give 1 ms
    rounded = np.array(_rounded_times(t))
    assert np.all(np.diff(rounded) > 0)
    assert np.max(np.abs(rounded - t)) < 0.25e-3 / 10

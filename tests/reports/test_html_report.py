"""``lineanalog report``: the page's content and escaping (read as text), then the page in a real browser.

The browser is Debian's Chromium driven by Playwright's Python API with ``executable_path`` (no browser download
works here).  The browser tests skip only where Chromium or Playwright is missing *and* CI is not set: in CI
(``.ci/run`` sets ``CI=true`` and installs Chromium) a missing browser fails them instead.
"""

from __future__ import annotations

import html
import io
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from hostile import PAYLOADS, hostile_netlist

from lineanalog.cli import main
from lineanalog.reports.html import CONTENT_SECURITY_POLICY, json_for_script

TREES = ("stergiopulos1992-55", "circle-of-willis")
"""Two bundled trees: the 55-artery tree (named sites, 28 terminals) and the circle of Willis (loops)."""

FIGURES = ("tree", "impedance", "waveforms", "reflections")

# Chromium as root in a closed network: no sandbox (root), no GPU, and none of its background connections (each
# would be refused here, and would show up as a request that left the page)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _report(netlist, folder: Path, name: str) -> tuple[Path, str]:
    path = folder / f"{name}.html"
    # no warning is allowed (a figure whose layout collapsed warned): the suite's "error" filter raises any out of
    # main (tests/conftest.py's LINEANALOG_STRICT_WARNINGS)
    assert main(["report", str(netlist), "-o", str(path), "--quiet"]) == 0
    return path, path.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reports")
    return {name: _report(name, folder, name) for name in TREES}


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hostile")
    netlist = folder / "hostile.toml"
    netlist.write_text(hostile_netlist(), encoding="utf-8")
    return _report(netlist, folder, "hostile")


# --- the page as text -----------------------------------------------------------------------------------------

def test_the_page_has_every_section_and_loads_nothing(pages):
    for name, (_, page) in pages.items():
        for figure in FIGURES:
            assert f'id="figure-{figure}"' in page, (name, figure)
        assert page.count("<svg") == len(FIGURES), name
        assert f'content="{CONTENT_SECURITY_POLICY}"' in page
        assert "default-src 'none'" in CONTENT_SECURITY_POLICY and "script-src" not in CONTENT_SECURITY_POLICY
        # the only script element is the JSON data block, which a browser does not run
        assert re.findall(r"<script\b[^>]*>", page) == ['<script type="application/json" id="lineanalog-data">']
        # nothing that a browser would fetch: every src/href is a fragment of the page itself or a data: URL
        links = re.findall(r'\b(?:src|href)\s*=\s*"([^"]*)"', page)
        assert all(link.startswith(("#", "data:")) for link in links), [x for x in links if x[:1] != "#"][:3]
        ids = re.findall(r'\bid="([^"]+)"', page)
        assert len(ids) == len(set(ids)), "an id used twice: the figures' definitions would clash"


def test_the_tables_hold_the_indices_and_reflections(pages):
    from lineanalog import examples
    from lineanalog.io.netlist import read_netlist

    _, page = pages["stergiopulos1992-55"]
    network = read_netlist(examples.path("stergiopulos1992-55"))
    for label in network.sites:
        assert f"<td class=\"text\">{html.escape(label)}</td>" in page
    assert "pulse wave velocity" in page and "total peripheral resistance" in page
    for vessel in network.vessels:  # a tooltip and a table row per vessel
        assert f"<title>{html.escape(vessel.name)} (" in page
    data = json.loads(re.search(r'id="lineanalog-data">(.*?)</script>', page, re.S).group(1))
    assert [v["name"] for v in data["vessels"]] == [v.name for v in network.vessels]
    assert len(data["frequencies_Hz"]) == network.frequencies.size


def test_names_of_any_length_leave_every_figure_room_to_lay_out(tmp_path):
    """Names ten times the hostile ones (up to 1,700 characters in a legend entry): each figure is widened to fit
    its texts (reports.html.wide_enough), so constrained layout places every one (a collapsed layout warns, and the
    suite's "error" filter fails this in-process build on any warning) and the page still has every figure."""
    import hostile

    from lineanalog.io.netlist import read_netlist
    from lineanalog.reports.html import PLOT_INCHES, build_report

    long = {key: payload * 10 for key, payload in PAYLOADS.items()}
    netlist = tmp_path / "long.toml"
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(hostile, "PAYLOADS", long)
        netlist.write_text(hostile_netlist(), encoding="utf-8")
    page = build_report(read_netlist(netlist)).html
    for figure in FIGURES:
        assert f'id="figure-{figure}"' in page, figure
    # the widest figure (the reflections' legend of 1,700-character names) is far wider than its own 10 in
    widths = [float(w) for w in re.findall(r'<svg[^>]* width="([\d.]+)pt"', page)]
    assert len(widths) == len(FIGURES) and max(widths) > 10 * 72 + PLOT_INCHES * 72, widths


def test_json_for_script_round_trips_and_cannot_close_its_block():
    data = {"name": PAYLOADS["left"], "x": [1.5, float("nan"), np.float64(2.0)], "<k>": "&amp;\u2028"}
    text = json_for_script(data)
    assert "<" not in text and ">" not in text and "&" not in text
    assert json.loads(text) == {"name": PAYLOADS["left"], "x": [1.5, None, 2.0], "<k>": "&amp;\u2028"}


def test_every_netlist_text_is_escaped(hostile):
    _, page = hostile
    for key, payload in PAYLOADS.items():
        assert payload not in page, f"{key} written raw"
        assert html.escape(payload) in page, f"{key} not shown"
    assert re.findall(r"<script\b[^>]*>", page) == ['<script type="application/json" id="lineanalog-data">']
    data = json.loads(re.search(r'id="lineanalog-data">(.*?)</script>', page, re.S).group(1))
    assert data["title"] == PAYLOADS["title"]
    assert {v["name"] for v in data["vessels"]} == {PAYLOADS[k] for k in ("parent", "left", "right")}


def test_bad_input_is_one_message_and_no_page(tmp_path, capsys):
    from lineanalog.frequency.error_estimate import DiscretisationWarning

    assert main(["report", "bifurcation", "-o", str(tmp_path / "report.txt")]) == 1
    assert "name it NAME.html" in capsys.readouterr().err
    # a closed tube has no steady return path: its pulse over a beat has no periodic steady state.  Its netlist's
    # frequencies (every 0.25 Hz) hold the lossless tube's quarter-wave resonances, 6.25 Hz and its multiples, so
    # the solve before the failing step warns of them first, as it must (tests/circuit/test_discretisation_rule.py)
    with pytest.warns(DiscretisationWarning, match=r"resonance .* 6\.25 Hz \(a zero"):
        assert main(["report", "uniform-closed", "-o", str(tmp_path / "closed.html"), "--no-reflections"]) == 1
    err = capsys.readouterr().err
    assert "the pulse over one beat" in err and "no return path" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# --- the page in a browser ------------------------------------------------------------------------------------

def _chromium() -> str:
    """The system Chromium's path; skip without it (and without Playwright) unless in CI, where that fails."""
    in_ci = os.environ.get("CI", "").lower() in ("1", "true", "yes")
    missing = None
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing = "Playwright (pip install -e '.[test]')"
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None and missing is None:
        missing = "Chromium (Debian package chromium)"
    if missing:
        if in_ci:
            pytest.fail(f"{missing} is not installed: .ci/run installs it")
        pytest.skip(f"{missing} is not installed")
    return path


def test_a_missing_browser_fails_in_ci_and_skips_only_outside(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="is not installed: .ci/run installs it"):
        _chromium()
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception):
        _chromium()


@pytest.fixture(scope="module")
def browser():
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


class Visit:
    """A page opened in a fresh context, recording what it asked for and said."""

    def __init__(self, browser, path: Path, *, bypass_csp: bool = False):
        self.context = browser.new_context(viewport={"width": 1280, "height": 900}, bypass_csp=bypass_csp)
        self.page = self.context.new_page()
        self.requests, self.console_errors, self.page_errors, self.dialogs = [], [], [], []
        self.page.on("request", lambda request: self.requests.append(request.url))
        self.page.on("console", lambda m: self.console_errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda error: self.page_errors.append(str(error)))

        def dialog(d):
            self.dialogs.append(d.message)
            d.dismiss()

        self.page.on("dialog", dialog)
        self.url = path.resolve().as_uri()
        self.page.goto(self.url, wait_until="load")

    def left_the_page(self) -> list:
        return [url for url in self.requests if url != self.url]

    def close(self):
        self.context.close()


def _distinct_colours(png: bytes) -> int:
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return len(np.unique(image, axis=0))


@pytest.mark.parametrize("name", TREES)
def test_the_page_renders_in_chromium(browser, pages, name, tmp_path):
    path, _ = pages[name]
    visit = Visit(browser, path)
    try:
        page = visit.page
        for figure in FIGURES:
            svg = page.locator(f"#figure-{figure} > svg")
            box = svg.bounding_box()
            assert box is not None and box["width"] > 100 and box["height"] > 100, (figure, box)
            # drawn, not just sized: its picture has the axes, lines and text of a figure (a blank or failed SVG
            # is one or two colours; the smallest figure here, the tree of 3 colours plus anti-aliasing, has
            # hundreds)
            assert _distinct_colours(svg.screenshot()) > 50, figure
            paths = svg.evaluate("e => e.querySelectorAll('path').length")
            assert paths > 20, (figure, paths)
        # hovering a vessel shows it: its highlight (CSS :hover) and its values (the <title> tooltip)
        # (by the mouse at the line's middle: a stroked horizontal line's box has no height, so Playwright's
        # hover would call it invisible)
        vessel = page.locator("g.lv-vessel").first
        middle = vessel.locator("path").evaluate("e => { e.scrollIntoView({block: 'center'}); "
                                                 "const r = e.getBoundingClientRect(); "
                                                 "return [r.x + r.width / 2, r.y + r.height / 2]; }")
        page.mouse.move(*middle)
        opacity = vessel.locator("path").evaluate("e => getComputedStyle(e).strokeOpacity")
        assert float(opacity) == pytest.approx(0.35)
        assert "mean radius" in vessel.locator("title").text_content()
        page.screenshot(path=tmp_path / f"{name}.png", full_page=True)
        assert visit.console_errors == [] and visit.page_errors == []
        assert visit.left_the_page() == []
    finally:
        visit.close()


@pytest.mark.parametrize("bypass_csp", [False, True], ids=["with the policy", "policy bypassed"])
def test_hostile_names_show_as_text_and_run_nothing(browser, hostile, bypass_csp, tmp_path):
    """Escaping alone must hold: with the page's Content-Security-Policy bypassed too, nothing runs."""
    path, _ = hostile
    visit = Visit(browser, path, bypass_csp=bypass_csp)
    try:
        page = visit.page
        page.wait_for_timeout(300)  # an onerror or onload would have fired by now (they fire on load)
        assert page.evaluate("() => window.__pwned") is None
        assert visit.dialogs == []
        assert visit.left_the_page() == []
        assert page.evaluate("() => document.querySelectorAll('img, iframe, a, math').length") == 0
        assert page.evaluate("() => document.scripts.length") == 1
        assert page.locator("body").is_visible()
        text = page.locator("body").inner_text()
        for key in ("title", "parent", "left", "right", "root", "site"):
            assert PAYLOADS[key] in text, key
        assert page.title().startswith(PAYLOADS["title"])
        page.screenshot(path=tmp_path / "hostile.png", full_page=True)
        assert visit.console_errors == [] and visit.page_errors == []
    finally:
        visit.close()

"""index.html in a real browser: headless Chromium, the network off, a probe script in a copy of the page.

The copy gets a script at the top of ``<head>`` that records console errors
and failed loads, and at the load event writes what the page looks like into
the DOM (every image's natural width, every ``<math>`` element's box, whether
each fraction's numerator sits above its denominator, the page height);
``chromium --dump-dom`` returns that DOM.  The page itself has no script.
Screenshots of the first screen and of the Hopf section are saved beside the
report (and into ``$GRANFRIC_SCREENSHOTS`` when set).
"""
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest

#: the slow tier (make test runs it, make test-fast does not)
pytestmark = pytest.mark.slow

#: the viewport (CSS pixels)
WIDTH, HEIGHT = 1280, 900
#: Chromium flags that work headless as root, with every network route closed
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND", "--hide-scrollbars",
         f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=20000"]

PROBE = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(
  e.message || ("failed to load " + ((e.target && (e.target.src || e.target.href)) || "?"))), true);
for (const level of ["error", "warn"]) {
  const orig = console[level];
  console[level] = (...a) => { window.__errors.push(level + ": " + a.join(" ")); orig.apply(console, a); };
}
window.addEventListener("load", () => {
  const box = e => { const r = e.getBoundingClientRect(); return [r.width, r.height]; };
  const out = {
    errors: window.__errors,
    images: [...document.images].map(i => [i.naturalWidth, i.naturalHeight, i.complete]),
    maths: [...document.querySelectorAll("math")].map(box),
    fractions: [...document.querySelectorAll("mfrac")].map(f =>
      f.children[0].getBoundingClientRect().bottom <= f.children[1].getBoundingClientRect().top + 1),
    height: document.documentElement.scrollHeight,
    sections: [...document.querySelectorAll("section")].map(s => [s.id, s.getBoundingClientRect().height]),
  };
  const pre = document.createElement("pre");
  pre.id = "probe-result";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""

#: shows only the Hopf section, for its screenshot
ONLY_HOPF = "<style>header, nav, footer, main > section:not(#hopf) { display: none; }</style>"


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None


def _run(binary: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    profile.mkdir(parents=True, exist_ok=True)
    return subprocess.run([binary, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True,
                          text=True, timeout=180, check=False)


@pytest.fixture(scope="module")
def browser():
    binary = _chromium()
    if binary is None:
        pytest.skip("chromium not found: install Debian's chromium package (sh tools/ensure_chromium.sh as root)")
    return binary


@pytest.fixture(scope="module")
def probed(browser, quick_report, tmp_path_factory):
    """What the probe saw, Chromium's stderr and the time the load took."""
    work = tmp_path_factory.mktemp("browser")
    page = (quick_report[0] / "index.html").read_text(encoding="utf-8")
    copy = quick_report[0] / "probe.html"  # beside index.html, so relative links resolve alike
    copy.write_text(page.replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    t0 = time.perf_counter()
    res = _run(browser, work / "profile", "--enable-logging=stderr", "--v=0", "--dump-dom", copy.as_uri())
    seconds = time.perf_counter() - t0
    copy.unlink()
    m = re.search(r'<pre id="probe-result">(.*?)</pre>', res.stdout, flags=re.S)
    assert m, f"the probe wrote nothing (exit {res.returncode}): {res.stderr[-2000:]}"
    import html
    return json.loads(html.unescape(m.group(1))), res.stderr, seconds, page


def test_no_console_errors(probed):
    data, stderr, _s, _page = probed
    assert data["errors"] == []
    console = [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]
    assert console == []


def test_every_image_decoded(probed):
    data, _e, _s, page = probed
    assert len(data["images"]) == page.count("<img ") > 0
    assert all(w > 0 and h > 0 and done for w, h, done in data["images"])


def test_mathml_laid_out(probed):
    data, _e, _s, page = probed
    assert len(data["maths"]) == page.count("<math ") > 0
    assert all(w > 0 and h > 0 for w, h in data["maths"])
    # laid out as mathematics, not as a line of text: each numerator above its denominator
    assert len(data["fractions"]) == page.count("<mfrac>") and all(data["fractions"])


def test_page_height_plausible(probed):
    data, _e, _s, _page = probed
    images_px = sum(h * min(1.0, 0.78 * WIDTH / w) for w, h, _d in data["images"])  # shrunk to the column
    assert images_px < data["height"] < 150 * HEIGHT
    assert all(h > 100 for _id, h in data["sections"]), data["sections"]


def _screenshot(browser, html_text: str, dest: Path, work: Path, height: int = HEIGHT) -> Path:
    src = dest.with_suffix(".html")
    src.write_text(html_text, encoding="utf-8")
    res = _run(browser, work, f"--window-size={WIDTH},{height}", f"--screenshot={dest}", src.as_uri())
    src.unlink()
    assert dest.is_file(), res.stderr[-2000:]
    return dest


def _not_blank(png: Path) -> float:
    import matplotlib.image as mpimg
    return float(mpimg.imread(png)[..., :3].std())


def test_screenshots(browser, quick_report, tmp_path_factory):
    out = quick_report[0]
    work = tmp_path_factory.mktemp("shots")
    page = (out / "index.html").read_text(encoding="utf-8")
    first = _screenshot(browser, page, out / "screenshot_first_screen.png", work / "p1")
    hopf = _screenshot(browser, page.replace("</head>", ONLY_HOPF + "</head>", 1), out / "screenshot_hopf.png",
                       work / "p2", height=3 * HEIGHT)
    for png in (first, hopf):
        assert _not_blank(png) > 0.05, f"{png.name} is blank"
    keep = os.environ.get("GRANFRIC_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        for png in (first, hopf):
            shutil.copy(png, Path(keep) / png.name)

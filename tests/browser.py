"""Open a page in headless Chromium and read back what loaded: no CDP library needed.

A copy of the page, beside it (so its relative links hold), gets a script that records
errors and console errors from the start, waits for the page and every video's metadata,
and writes a JSON verdict into the DOM; ``chromium --dump-dom`` prints that DOM.
"""

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: Where Debian's package ``chromium`` puts the browser.
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--mute-audio",
    "--allow-file-access-from-files",
    "--autoplay-policy=no-user-gesture-required",
)

HOOKS = """<script>
window.__errors = [];
window.addEventListener("error", (e) => {
  const t = e.target;
  const what = t && t !== window ? "failed to load " + (t.currentSrc || t.src) : e.message;
  window.__errors.push(String(what));
}, true);
const consoleError = console.error;
console.error = (...args) => {
  window.__errors.push(args.map(String).join(" "));
  consoleError(...args);
};
</script>"""

CHECK = """<script>
(async () => {
  await new Promise((ok) =>
    document.readyState === "complete" ? ok() : addEventListener("load", ok));
  const videos = [...document.querySelectorAll("video")];
  // a video resolves on its metadata, its error, or after 30 s of (virtual) time
  await Promise.all(videos.map((v) => v.readyState >= 1 || v.error ? null : new Promise((ok) => {
    v.addEventListener("loadedmetadata", ok); v.addEventListener("error", ok);
    setTimeout(ok, 30000);
  })));
  const verdict = {
    images: [...document.images].map((i) => ({src: i.getAttribute("src"), width: i.naturalWidth})),
    videos: videos.map((v) => ({src: v.getAttribute("src"), readyState: v.readyState,
                                duration: v.duration, error: v.error ? v.error.code : null})),
    errors: window.__errors,
  };
  const out = document.createElement("pre");
  out.id = "verdict";
  out.textContent = JSON.stringify(verdict);
  document.body.appendChild(out);
})();
</script>"""


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        return subprocess.run(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
            capture_output=True,
            text=True,
            timeout=timeout,
        )


def check_page(page: Path, timeout: float = 120.0) -> dict:
    """The verdict on ``page``: each image's natural width, each video's state, the errors."""
    html = page.read_text()
    html = html.replace("<head>", "<head>\n" + HOOKS, 1).replace("</body>", CHECK + "</body>", 1)
    page = page.resolve()
    probe = page.with_name(f".{page.stem}-check.html")
    probe.write_text(html)
    try:
        res = _run(["--virtual-time-budget=60000", "--dump-dom", probe.as_uri()], timeout)
    finally:
        probe.unlink()
    found = re.search(r'<pre id="verdict">(.*?)</pre>', res.stdout, re.S)
    assert found, f"no verdict from chromium (exit {res.returncode}): {res.stderr[-2000:]}"
    text = found.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">")
    return json.loads(text.replace("&amp;", "&"))


def screenshot(page: Path, out: Path, size: tuple[int, int] = (1100, 1800)) -> None:
    """Save a PNG screenshot of ``page`` at ``size`` (width, height) pixels to ``out``."""
    out = out.resolve()
    args = [f"--screenshot={out}", f"--window-size={size[0]},{size[1]}"]
    res = _run([*args, "--virtual-time-budget=20000", page.resolve().as_uri()], 120.0)
    assert out.is_file(), f"no screenshot (exit {res.returncode}): {res.stderr[-2000:]}"

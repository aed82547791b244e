"""``bbmujoco live`` served for real and played in headless Chromium (Debian's package).

The server runs as a subprocess on a free port; Chromium is driven over its DevTools
protocol (plain JSON over a WebSocket, with the ``websockets`` the server uses: no CDP
library). A Python client beside the page watches the state stream, as a second browser
would.
"""

import base64
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import pytest
from browser import CHROMIUM, FLAGS
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from bbmujoco.live.server import WATCHING
from bbmujoco.live.session import TRANSFER
from bbmujoco.simulation.run import Run

NO_CHROMIUM = "no Chromium at /usr/bin/chromium (Debian: apt-get install -y chromium)"
pytestmark = pytest.mark.slow

ADDRESS = re.compile(r"open http://([\d.]+):(\d+)/")


def start_server(*args: str) -> tuple[subprocess.Popen, str, int]:
    """``bbmujoco live --port 0 ARGS`` started; its process, host and port once it serves."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "bbmujoco", "live", "--port", "0", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()  # "designing ..." lines, then the address once it listens
    while line.startswith("designing"):
        line = proc.stdout.readline()
    found = ADDRESS.search(line)
    if found is None:
        proc.kill()
        raise AssertionError(f"no address from live: {line!r} {proc.stderr.read()[-2000:]}")
    return proc, found.group(1), int(found.group(2))


#: How long a Ctrl-C'd server may take to stop, s (it stops in about 1 s alone; in a full
#: parallel run two took over 60 s, not yet explained: issue 23's note).
STOP_WAIT = 180


def stop_server(proc: subprocess.Popen) -> tuple[str, str]:
    """Ctrl-C the server as a user would; its stdout and stderr."""
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=STOP_WAIT)
    except subprocess.TimeoutExpired:  # fail, but leave no server behind
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(
            f"live did not stop within {STOP_WAIT} s of Ctrl-C: {err[-2000:]}"
        ) from None
    assert proc.returncode == 0, err[-2000:]
    return out, err


def listening_addresses(port: int) -> list[str]:
    """The local addresses of the sockets listening on ``port`` (from /proc/net/tcp, tcp6)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for row in Path(table).read_text().splitlines()[1:]:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if int(hex_port, 16) == port and state == "0A":  # LISTEN
                found.append(address)
    return found


class Chromium:
    """Headless Chromium driven over the DevTools protocol, one page."""

    def __init__(self) -> None:
        self._profile = tempfile.TemporaryDirectory(prefix="chromium-live-")
        self.proc = subprocess.Popen(
            [
                CHROMIUM,
                *FLAGS,
                f"--user-data-dir={self._profile.name}",
                "--remote-debugging-port=0",
                "--window-size=1400,1100",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port_file = Path(self._profile.name) / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not (port_file.is_file() and port_file.read_text().count("\n") >= 1):
            assert time.monotonic() < deadline, "Chromium did not open its DevTools port"
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        from urllib.request import urlopen

        with urlopen(f"http://127.0.0.1:{port}/json/list") as listing:
            pages = [t for t in json.load(listing) if t["type"] == "page"]
        self._stack = ExitStack()
        url = pages[0]["webSocketDebuggerUrl"]
        self.ws = self._stack.enter_context(connect(url, max_size=None))
        self._id = 0
        self.events: list[dict] = []
        for domain in ("Runtime", "Log", "Page"):
            self.call(f"{domain}.enable")

    def call(self, method: str, **params: object) -> dict:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv(timeout=60))
            if message.get("id") == self._id:
                assert "error" not in message, message
                return message["result"]
            self.events.append(message)

    def js(self, expression: str) -> object:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        assert "exceptionDetails" not in result, result
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 30.0) -> object:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.js(expression)
            if value:
                return value
            time.sleep(0.05)
        raise AssertionError(f"not true within {timeout} s: {expression}")

    def console_errors(self) -> list[str]:
        self.js("0")  # collect the events sent meanwhile
        errors = []
        for event in self.events:
            method, params = event.get("method"), event.get("params", {})
            if method == "Runtime.consoleAPICalled" and params["type"] == "error":
                errors.append(" ".join(str(a.get("value")) for a in params["args"]))
            elif method == "Runtime.exceptionThrown":
                errors.append(params["exceptionDetails"].get("text", "exception"))
            elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
                errors.append(params["entry"]["text"])
        return errors

    def close(self) -> None:
        self._stack.close()
        self.proc.terminate()
        self.proc.wait(timeout=30)
        self._profile.cleanup()


class Watcher:
    """A second page's view of the server, from Python: every state message it streams.

    A thread reads the stream as it comes (a reader that falls behind would see the past).
    """

    def __init__(self, host: str, port: int) -> None:
        self._stack = ExitStack()
        self.ws = self._stack.enter_context(connect(f"ws://{host}:{port}/ws", max_size=None))
        self.hello = json.loads(self.ws.recv(timeout=30))
        self.samples: list[list[float]] = []
        self.errors: list[str] = []
        self.status: dict | None = None
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for message in self.ws:
                if isinstance(message, bytes):
                    continue
                message = json.loads(message)
                if message["type"] == "state":
                    self.samples += message["samples"]
                    self.status = message["status"]
                elif message["type"] == "error":
                    self.errors.append(message["message"])
        except ConnectionClosed:
            pass

    def read(self, seconds: float) -> None:
        """Let the stream run for ``seconds``."""
        time.sleep(seconds)

    def close(self) -> None:
        self._stack.close()


PAGE_DRAWN = """(() => {
  const live = window.__live, img = document.getElementById("view");
  const chart = document.getElementById("chart"), g = chart.getContext("2d");
  const pixels = g.getImageData(0, 0, chart.width, chart.height).data;
  const [r, gr, b] = live.hello.colours.r;
  let traced = 0;  // pixels of the ball's trace colour in the chart
  for (let i = 0; i < pixels.length; i += 4) {
    if (pixels[i] === r && pixels[i + 1] === gr && pixels[i + 2] === b) traced++;
  }
  return live.frames > 2 && img.naturalWidth > 0 && live.samples.length > 100 && traced > 50;
})()"""


def status(chrome: Chromium) -> dict:
    return chrome.js("window.__live.status")


@pytest.mark.skipif(not Path(CHROMIUM).is_file(), reason=NO_CHROMIUM)
def test_the_machine_plays_live_in_chromium(tmp_path):
    recorded = tmp_path / "played.npz"
    proc, host, port = start_server("--record", str(recorded))
    chrome = None
    try:
        assert host == "127.0.0.1"
        assert listening_addresses(port) == ["0100007F"]  # 127.0.0.1 only, no other interface
        chrome = Chromium()
        chrome.call("Page.navigate", url=f"http://{host}:{port}/")
        chrome.wait_for("window.__live && window.__live.role === 'control'")
        # the 3-D view and the chart draw
        chrome.wait_for(PAGE_DRAWN)
        shot = chrome.call("Page.captureScreenshot", format="png")["data"]
        (tmp_path / "live.png").write_bytes(base64.b64decode(shot))
        print(f"screenshot: {tmp_path / 'live.png'}")

        watcher = Watcher(host, port)  # a second browser: it watches, it may not control
        assert watcher.hello["role"] == "watch"
        watcher.ws.send(json.dumps({"type": "reference", "r": 0.2}))
        watcher.read(0.3)
        assert watcher.errors == [WATCHING]

        # the slider from 0.5 to 0.7 m; the controller switched to tvlqr mid-move
        chrome.js("(() => { const s = document.getElementById('reference'); s.value = '0.5';"
                  " s.dispatchEvent(new Event('input')); })()")
        chrome.wait_for("window.__live.status.r_ref === 0.5")
        watcher.read(1.0)
        chrome.js("(() => { const s = document.getElementById('reference'); s.value = '0.7';"
                  " s.dispatchEvent(new Event('input')); })()")
        moved = chrome.wait_for("window.__live.status.r_ref === 0.7 && window.__live.status.t")
        watcher.read(1.0)
        chrome.js("(() => { const c = document.getElementById('controller'); c.value = 'tvlqr';"
                  " c.dispatchEvent(new Event('change')); })()")
        chrome.wait_for("window.__live.status.controller === 'tvlqr'")
        settled, deadline = None, time.monotonic() + 30
        while settled is None and time.monotonic() < deadline:
            watcher.read(0.2)
            near = [s for s in watcher.samples if s[0] > moved and abs(s[2] - 0.7) < 0.01]
            settled = near[0][0] - moved if near else None
        assert settled is not None, "the ball did not reach 0.7 m within 1 cm"
        watcher.read(1.5)
        switched = status(chrome)["switched_at"]
        shot = chrome.call("Page.captureScreenshot", format="png")["data"]
        (tmp_path / "live-moved.png").write_bytes(base64.b64decode(shot))  # the move charted
        print(f"settled within 1 cm of 0.7 m {settled:.2f} s after the move")

        # no jump in V at the switch beyond the controllers' own steps
        t = np.array([s[0] for s in watcher.samples])
        u = np.array([s[4] for s in watcher.samples])
        gaps = np.flatnonzero(~np.isclose(np.diff(t), 0.01))
        assert gaps.size == 0, [t[i : i + 2] for i in gaps[:5]]  # every period, in order
        steps = np.abs(np.diff(u))
        at = int(np.searchsorted(t, switched))
        n = round(TRANSFER / 0.01)
        assert at > 50 and at + n + 50 < t.size
        own = max(steps[at - 50 : at - 1].max(), steps[at + n : at + n + 50].max())
        assert steps[at - 1 : at + n].max() <= own, (steps[at - 1 : at + n].max(), own)

        # bad messages: each refused with an error on the page, nothing changes, pace kept
        before, wall = status(chrome), time.monotonic()
        bad = [
            ('{"type": "reference", "r": 1.5}', "on the beam"),
            ('{"type": "reference", "r": NaN}', "finite"),
            ('{"type": "controller", "name": "pid"}', "unknown controller"),
            ('{"type": "controller", "name": "lqg", "estimator": "true"}', "Kalman estimate"),
            ("this is not JSON", "malformed"),
        ]
        for text, says in bad:
            chrome.js(f"window.__live.socket.send({json.dumps(text)})")
            shown = chrome.wait_for(
                f"document.getElementById('error').textContent.includes({json.dumps(says)})"
                " && document.getElementById('error').textContent"
            )
            assert says in shown
        watcher.read(1.0)
        after, wall = status(chrome), time.monotonic() - wall
        assert after["r_ref"] == 0.7 and after["controller"] == "tvlqr" and not after["paused"]
        paced = (after["periods"] - before["periods"]) * 0.01 / wall
        assert 0.85 < paced < 1.1, paced  # the loop kept to the wall clock meanwhile
        assert chrome.js("window.__live.errors.length") == len(bad)

        # a nudge, the noise and the speed from the page
        chrome.js("document.getElementById('nudge-right').click()")
        for select, value, key in (("noise", "0.01", "noise"), ("speed", "2", "speed")):
            chrome.js(f"(() => {{ const c = document.getElementById('{select}');"
                      f" c.value = '{value}'; c.dispatchEvent(new Event('change')); }})()")
            chrome.wait_for(f"window.__live.status.{key} === {value}")
        fast, wall = status(chrome)["periods"], time.monotonic()
        watcher.read(1.0)
        fast, wall = status(chrome)["periods"] - fast, time.monotonic() - wall
        assert 1.6 < fast * 0.01 / wall < 2.2, fast * 0.01 / wall  # twice real time
        chrome.js("(() => { const c = document.getElementById('speed'); c.value = '1';"
                  " c.dispatchEvent(new Event('change')); })()")
        chrome.wait_for("window.__live.status.speed === 1")
        # the record button stops the recording and writes it
        chrome.js("document.getElementById('record').click()")
        chrome.wait_for("document.getElementById('info').textContent.startsWith('recorded')")
        played = watcher.samples[:]
        watcher.close()
        # pause, run again, reset
        chrome.js("document.getElementById('pause').click()")
        chrome.wait_for("window.__live.status.paused")
        periods = status(chrome)["periods"]
        time.sleep(0.5)
        assert status(chrome)["periods"] == periods
        chrome.js("document.getElementById('pause').click()")
        chrome.wait_for(f"window.__live.status.periods > {periods + 20}")
        chrome.js("document.getElementById('reset').click()")
        chrome.wait_for("window.__live.status.t < 1 && window.__live.status.r_ref === 0.5")
        assert chrome.console_errors() == []
        final = status(chrome)
        print(
            f"late {final['late']} of {final['periods']} periods, worst lag "
            f"{1e3 * final['worst_lag']:.1f} ms, real-time factor {final['real_time_factor']:.3f}"
        )
    finally:
        if chrome is not None:
            chrome.close()
        out, _ = stop_server(proc)

    # what ran is the recording, sample for sample; animate replays it
    run = Run.load(recorded)
    index = np.round(np.array([s[0] for s in played]) / 0.01).astype(int)
    played = [s for s, i in zip(played, index, strict=True) if i < run.t.size]
    index = index[index < run.t.size]
    assert run.t[-1] > 8.0 and index.size > 800  # the move and the bad messages, recorded
    assert np.array_equal(run.x[index, 2], [s[2] for s in played])
    assert np.array_equal(run.u[index], [s[4] for s in played])
    events = [e[1] for e in run.meta["events"]]
    assert events.count("controller") == 2  # lqr, then tvlqr
    assert "nudge" in events and run.meta["noise"] == 0.01
    video = tmp_path / "played.mp4"
    env = {**os.environ}
    res = subprocess.run(
        [sys.executable, "-m", "bbmujoco", "animate", str(recorded), "--out", str(video),
         "--size", "320x240", "--fps", "5"],
        capture_output=True, text=True, env=env, timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert video.stat().st_size > 1000
    assert f"{round(run.t[-1] * 5)} frames" in res.stdout


def test_another_interface_only_with_host_and_a_warning():
    proc, host, port = start_server("--host", "0.0.0.0")
    try:
        assert listening_addresses(port) == ["00000000"]
    finally:
        _, err = stop_server(proc)
    assert "warning: listening on 0.0.0.0" in err

"""The HTML report in a real browser: headless Chromium renders it from disk, no network.

Skips (with the reason) only when no Chromium binary can be found; `.ci/run` installs
Debian's `chromium` package when it is missing.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gaitlab.io.atomic import save_figure, write_json
from gaitlab.report import build_report


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def _make_stage(folder: Path) -> None:
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    t = np.linspace(0, 100, 101)
    ax.plot(t, 1.5 * np.sin(2 * np.pi * t / 100), label="ankle moment")
    ax.set_xlabel("gait cycle (%)")
    ax.set_ylabel("moment (N·m/kg)")
    ax.legend()
    save_figure(fig, folder / "moment.png")
    plt.close(fig)
    write_json(folder / "results.json", {
        "checks": [{"name": "peak ankle moment", "measured": 1.49, "published": 1.6, "unit": "N·m/kg",
                    "tolerance": 0.15, "pass": True, "source": "Winter 2009"}],
        "warnings": ["marker <img src=x onerror=alert(1)> had 3 gaps"],
        "figures": [{"file": "moment.png", "caption": "Ankle moment over the gait cycle"}],
    })


def page_requests(netlog: Path) -> list[str]:
    """External URLs the *page* asked for (Chromium's own background calls have no origin)."""
    text = netlog.read_text(errors="replace").rstrip()
    if not text.endswith("}"):
        text = text.rstrip(",") + "]}"  # a net log cut at exit lacks its closing brackets
    log = json.loads(text)
    start_job = log["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    out = []
    for e in log["events"]:
        p = e.get("params", {})
        if e["type"] == start_job and p.get("initiator") != "not an origin":
            url = p.get("url", "")
            if url.startswith(("http:", "https:", "ws:", "wss:", "ftp:")):
                out.append(url)
    return out


def render(exe: str, page: Path, tmp: Path) -> tuple[Path, Path, str]:
    shot, netlog = tmp / f"{page.stem}.png", tmp / f"{page.stem}.net.json"
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-default-apps", "--hide-scrollbars", f"--user-data-dir={tmp / ('profile-' + page.stem)}",
           "--window-size=1200,900", f"--screenshot={shot}", f"--log-net-log={netlog}",
           "--net-log-capture-mode=Everything", page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    return shot, netlog, proc.stderr


def test_report_renders_offline(tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium binary on PATH (Debian package 'chromium'; .ci/run installs it)")
    _make_stage(tmp_path / "id")
    html = build_report({"id": tmp_path / "id"}, "browser test", {"inputs": {}})
    report = tmp_path / "report.html"
    report.write_text(html, encoding="utf-8")
    shot, netlog, err = render(exe, report, tmp_path)
    assert shot.is_file(), f"no screenshot; chromium said: {err[-2000:]}"
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[0] > 100 and img.shape[1] > 100
    # not blank: real contrast (header bar, text, figure) in the rendered page
    assert float(np.std(img[..., :3])) > 0.05
    assert len(np.unique((img[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50
    assert netlog.is_file(), "chromium wrote no net log"
    assert page_requests(netlog) == []
    # negative control: the same check does see a page that fetches an external image
    bad = tmp_path / "bad.html"
    bad.write_text('<html><body><h1>x</h1><img src="http://example.invalid/a.png"></body></html>')
    _, bad_log, _ = render(exe, bad, tmp_path)
    assert page_requests(bad_log) == ["http://example.invalid/a.png"]

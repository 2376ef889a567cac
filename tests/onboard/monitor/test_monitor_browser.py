"""The monitor's page in a real headless browser (Debian's chromium and
chromium-driver, driven by selenium), watching a running six-boat swarm on the
bus: every boat shows within 2 s of loading, a hold pressed on the page (and
confirmed) takes every boat's thrust to zero within 1 s of sim time, a resume
restarts the formation, which converges; then the finished run's replay, with
its time slider, shows the hold where it was."""
from __future__ import annotations

import bisect
import json
import shutil
import subprocess
import sys
import time
import urllib.request

import pytest

from rf_harness import REPO, free_port_block, free_tcp_port, read_jsonl, start_swarm, stop, wait_until

pytestmark = pytest.mark.timeout(420)
BOATS = (1, 2, 3, 4, 5, 6)


def _browser(tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if not chromium or not driver_path:
        pytest.fail("the monitor's browser test needs Debian's chromium and its driver: "
                    "apt-get install -y chromium chromium-driver", pytrace=False)
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.fail("the monitor's browser test needs selenium (the [test] extra): pip install selenium",
                    pytrace=False)
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--no-first-run", "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'chromium'}",
                 "--window-size=1400,1000"):
        options.add_argument(flag)
    return webdriver.Chrome(options=options, service=Service(executable_path=driver_path))


def _monitor(*args) -> tuple[subprocess.Popen, str]:
    port = free_tcp_port()
    process = subprocess.Popen([sys.executable, "-m", "onboard.cli", "monitor", *args,
                                "--listen", f"127.0.0.1:{port}"], cwd=REPO,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}/"
    wait_until(lambda: _view(url) is not None or process.poll() is not None, 20, "the monitor serving")
    assert process.poll() is None, process.stdout.read()
    return process, url


def _view(url, t=None):
    try:
        with urllib.request.urlopen(url + "api/view" + ("" if t is None else f"?t={t}"), timeout=2) as r:
            return json.loads(r.read())
    except OSError:
        return None


def _tiles(driver):
    return {int(tile.get_attribute("id").split("-")[1]): tile
            for tile in driver.find_elements("css selector", "#tiles .tile")}


def _press(driver, button_id) -> float:
    """Click a command button and confirm it; the wall time of the confirmation."""
    driver.find_element("id", button_id).click()
    dialog = driver.find_element("id", "confirm")
    wait_until(dialog.is_displayed, 2, "the confirmation dialog")
    assert "every boat" in driver.find_element("id", "confirm-text").text
    driver.find_element("id", "confirm-yes").click()
    return time.time()


def _sim_time_at(out, wall_s: float) -> float:
    """The simulation's time at a wall instant, from boat 1's tick stamps (both)."""
    ticks = [r for r in read_jsonl(out / "boat-1.jsonl") if r.get("type") == "tick"]
    walls = [r["wall_s"] for r in ticks]
    k = bisect.bisect_left(walls, wall_s)
    assert 0 < k < len(ticks), "the press is outside the run"
    a, b = ticks[k - 1], ticks[k]
    return a["t_s"] + (wall_s - a["wall_s"]) / max(b["wall_s"] - a["wall_s"], 1e-6) * (b["t_s"] - a["t_s"])


def test_the_page_watches_holds_and_resumes_a_six_boat_swarm_and_replays_it(tmp_path):
    driver = _browser(tmp_path)
    out = tmp_path / "run"
    swarm = start_swarm("raft-2x3", out, free_port_block(len(BOATS)), "--rf", "--speed", "3")
    monitor = None
    try:
        wait_until(lambda: (out / "shore-rf.yaml").exists(), 60, "the swarm's shore-rf.yaml")
        monitor, url = _monitor("--rf-config", str(out / "shore-rf.yaml"))
        wait_until(lambda: (v := _view(url)) and len(v["boats"]) == 6 and all(b["in_control"] for b in v["boats"]),
                   60, "six boats in control on the bus")

        loaded = time.monotonic()
        driver.get(url)
        wait_until(lambda: len(_tiles(driver)) == 6, 2.0, "six boat tiles within 2 s")
        assert time.monotonic() - loaded <= 2.0
        wait_until(lambda: len(driver.find_elements("css selector", "#map .boat")) == 6, 2.0, "six boats on the map")
        wait_until(lambda: (_view(url)["boats"][0]["t_s"] or 0) > 6.0, 30, "the swarm under way")

        pressed = _press(driver, "cmd-hold")
        wait_until(lambda: all(t.get_attribute("data-held") == "true" and t.get_attribute("data-throttle") == "0"
                               for t in _tiles(driver).values()), 5, "every tile held, throttle 0")
        # the boat's log is flushed at least every second: wait for a tick past the press
        wait_until(lambda: any(r.get("type") == "tick" and r["wall_s"] > pressed
                               for r in read_jsonl(out / "boat-1.jsonl")[-50:]), 10, "boat 1's log past the press")
        hold_t = _sim_time_at(out, pressed)
        wait_until(lambda: any(r.get("t", 0) >= hold_t + 2.0 for r in read_jsonl(out / "sim.jsonl")[-20:]),
                   20, "the simulator two seconds past the hold")
        steps = [r for r in read_jsonl(out / "sim.jsonl") if "thrusters" in r and hold_t + 1.0 <= r["t"] <= hold_t + 2.0]
        assert {r["boat"] for r in steps} == set(BOATS)
        assert all(abs(c) < 1e-3 for r in steps for c in r["thrusters"]), [r for r in steps if any(r["thrusters"])][:3]
        before = [r for r in read_jsonl(out / "sim.jsonl") if "thrusters" in r and hold_t - 1.0 <= r["t"] < hold_t]
        assert any(abs(c) > 0.05 for r in before for c in r["thrusters"])     # they were driving

        _press(driver, "cmd-resume")
        wait_until(lambda: all(t.get_attribute("data-held") == "false" for t in _tiles(driver).values()), 5,
                   "every tile resumed")
        text = lambda: driver.find_element("id", "error-now").text
        wait_until(lambda: text()[:1].isdigit() and float(text().split()[0]) < 0.3, 150,
                   "the page's formation error below 0.3 m")
        assert swarm.wait(timeout=150) == 0
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["converged"] is True and metrics["e_f_final_m"] < 0.1, metrics
    finally:
        if monitor is not None:
            stop(monitor)
        stop(swarm)

    replay, url = _monitor("--replay", str(out))
    try:
        driver.get(url)
        wait_until(lambda: len(_tiles(driver)) == 6, 5, "six tiles in the replay")
        slider = driver.find_element("id", "slider")
        assert slider.is_displayed() and not driver.find_element("id", "controls").is_displayed()
        driver.execute_script("arguments[0].value = arguments[1];"
                              "arguments[0].dispatchEvent(new Event('input'));", slider, hold_t + 1.0)
        wait_until(lambda: all(t.get_attribute("data-held") == "true" for t in _tiles(driver).values()), 5,
                   "the replay shows the hold")
        assert len(driver.find_element("id", "error-line").get_attribute("points").split()) > 50
        driver.save_screenshot(str(tmp_path / "replay.png"))
    finally:
        stop(replay)
        driver.quit()

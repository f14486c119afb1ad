"""``bamax view``: the HTML page, checked in a real headless Chromium (the system's package).

CI installs Chromium with apt (.ci/run) and Playwright with the dev extra; there this test
must run, so a missing browser fails it instead of skipping (CI=true).
"""

import io
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from bamax.runner import run_method
from bamax.viz.viewer import backtrack_moves, page_data, render_page
from bamax.world.episode_file import check_episode, episode_record, rebuilt_maps, save_episode


def expect(locator):
    from playwright.sync_api import expect as playwright_expect

    return playwright_expect(locator)


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def browser():
    path = _chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if path is None or sync_playwright is None:
        missing = "chromium (apt-get install chromium)" if path is None else "playwright (the dev extra)"
        if os.environ.get("CI") == "true":
            pytest.fail(f"the viewer test needs {missing}; .ci/run installs it")
        pytest.skip(f"needs {missing}")
    with sync_playwright() as p:
        chromium = p.chromium.launch(executable_path=path, args=["--no-sandbox"])
        yield chromium
        chromium.close()


def _episode_file(tmp_path, method="collab-dfs", size=7, agents=3, seed=4):
    world = run_method(method, size, size, [seed], agents, record=True)
    record = episode_record(world, 0, method)
    path = tmp_path / "episode.json"
    save_episode(record, path)
    return path, record


def test_backtrack_trips_match_the_episode_metric():
    for method in ("collab-dfs", "nearest-frontier", "bfs"):
        world = run_method(method, 8, 8, [2], 3, record=True)
        cells = np.stack([h[0] for h in world.history])
        flags, trips = backtrack_moves(cells)
        metrics = world.metrics(0)
        assert flags.sum() == metrics["backtrack_moves"]
        assert trips.max() == metrics["backtracks"]


def test_page_is_self_contained(tmp_path):
    _, record = _episode_file(tmp_path)
    page = render_page(record)
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "") and "https://" not in page
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", page)
    blob = re.search(r'<script id="episode-data" type="application/json">(.*?)</script>', page, re.S).group(1)
    assert json.loads(blob.replace("<\\/", "</")) == {**page_data(record), "fps": 8}


def test_view_cli_and_playback_in_headless_chromium(tmp_path, browser):
    episode, record = _episode_file(tmp_path)
    out = tmp_path / "view.html"
    run = subprocess.run(
        [sys.executable, "-m", "bamax.cli", "view", str(episode), "--out", str(out), "--fps", "32"],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    steps, cells = record["steps"], record["maze"]["rows"] * record["maze"]["cols"]

    page = browser.new_page()
    problems = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.on("request", lambda r: problems.append(f"network request {r.url}") if not r.url.startswith("file:") else None)
    page.goto(out.as_uri())
    assert page.inner_text("#step-label") == f"step 0 / {steps}"
    page.click("#play")
    # Locator assertions poll from Playwright's own world: the page's CSP forbids eval.
    expect(page.locator("#step-label")).not_to_have_text(f"step 0 / {steps}", timeout=5000)
    assert page.inner_text("#play") == "Pause"
    # Played to the end, the counter shows the last step and full coverage.
    expect(page.locator("#step-label")).to_have_text(f"step {steps} / {steps}", timeout=30000)
    assert page.inner_text("#coverage-label") == f"explored {cells} / {cells} (100%)"
    assert page.inner_text("#trips-label") == f"backtrack trips {record['metrics']['backtracks']}"
    # The slider moves the picture back.
    page.eval_on_selector("#step", "s => { s.value = '1'; s.dispatchEvent(new Event('input')); }")
    assert page.inner_text("#step-label") == f"step 1 / {steps}"
    page.eval_on_selector("#step", f"s => {{ s.value = '{steps}'; s.dispatchEvent(new Event('input')); }}")
    shot = page.locator("#maze").screenshot()
    page.close()
    assert problems == []

    import imageio.v3 as iio

    image = iio.imread(io.BytesIO(shot))[..., :3].reshape(-1, 3)
    colours = {tuple(c) for c in image[:: max(1, len(image) // 20000)]}
    assert len(colours) > 10 and image.std() > 20  # a drawn maze, not a blank page
    for colour in ("#faf4de",) + tuple(page_data(record)["colours"]):  # explored cells and every agent
        rgb = tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))
        assert (np.abs(image.astype(int) - rgb).sum(1) <= 6).sum() > 20, colour


def test_view_bad_input(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "bamax-episode/1"}))
    for args in (
        [str(bad), "--out", str(tmp_path / "v.html")],
        [str(tmp_path / "missing.json"), "--out", str(tmp_path / "v.html")],
        [str(bad), "--out", str(tmp_path)],
        [str(bad)],
    ):
        run = subprocess.run([sys.executable, "-m", "bamax.cli", "view", *args], capture_output=True, text=True)
        assert run.returncode == 2 and run.stderr.count("\n") == 1 and run.stderr.startswith("error: "), run.stderr
    assert not (tmp_path / "v.html").exists()


def test_view_of_a_shaped_maze_counts_only_the_cells_that_exist(tmp_path, browser):
    episode, view = tmp_path / "ring.json", tmp_path / "ring.html"
    for argv in (
        [
            "episode",
            "--size",
            "9",
            "--shape",
            "ring",
            "--seed",
            "2",
            "--method",
            "nearest-frontier",
            "--out",
            str(episode),
        ],
        ["view", str(episode), "--out", str(view), "--fps", "60"],
    ):
        run = subprocess.run([sys.executable, "-m", "bamax.cli", *argv], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
    record = json.loads(episode.read_text())
    cells = int(np.sum(record["maze"]["mask"]))
    assert cells < 81
    page = browser.new_page()
    page.goto(view.as_uri())
    page.click("#play")
    steps = record["steps"]
    expect(page.locator("#step-label")).to_have_text(f"step {steps} / {steps}", timeout=30000)
    assert page.inner_text("#coverage-label") == f"explored {cells} / {cells} (100%)"
    page.close()


HOSTILE = "</script><script>alert(1)</script><img src=x onerror=alert(2)>{{TITLE}}/*EPISODE_DATA*/null{{CSP}}\u2028"


def _watch(page) -> list[str]:
    """Everything a hostile page must not do: dialogs, requests beyond its own file, errors."""
    problems: list[str] = []

    def on_dialog(dialog):
        problems.append(f"dialog {dialog.message}")
        dialog.dismiss()

    page.on("dialog", on_dialog)
    page.on("console", lambda m: problems.append(f"console {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error {e}"))
    page.on("request", lambda r: None if r.url.startswith("file:") else problems.append(f"request {r.url}"))
    # Chromium reports a request its CSP blocked as requested, then failed with "csp": it never left.
    page.on("requestfailed", lambda r: problems.remove(f"request {r.url}") if r.failure == "csp" else None)
    return problems


def test_a_hostile_episode_runs_no_script_and_still_renders(tmp_path, browser):
    """The method name is the file's free text: markup, a script end tag, template markers."""
    episode, record = _episode_file(tmp_path, size=5, agents=2)
    record["method"] = HOSTILE
    episode.write_text(json.dumps(record))
    out = tmp_path / "hostile.html"
    run = subprocess.run(
        [sys.executable, "-m", "bamax.cli", "view", str(episode), "--out", str(out)], capture_output=True
    )
    assert run.returncode == 0, run.stderr
    page = browser.new_page()
    problems = _watch(page)
    page.goto(out.as_uri())
    title = f"bamax: {HOSTILE} on 5x5, 2 agents"
    assert page.inner_text("h1") == title and page.title() == title  # shown as text, markers not expanded
    assert page.inner_text("#step-label") == f"step 0 / {record['steps']}"
    assert page.evaluate("() => document.querySelectorAll('script').length") == 2  # data and the page's own
    page.close()
    assert problems == []


def test_the_pages_policy_blocks_injected_script(tmp_path, browser):
    """The CSP is what stops a script that got into the page; without it the same page alerts
    (so the dialog check above can fail)."""
    _, record = _episode_file(tmp_path, size=5, agents=2)
    page_text = render_page(record)
    csp = re.search(r'<meta http-equiv="Content-Security-Policy" content="([^"]+)">', page_text).group(1)
    assert "default-src &#x27;none&#x27;" in csp and "connect-src &#x27;none&#x27;" in csp
    injected = page_text.replace("<body>", "<body><script>alert('ran')</script><img src='http://example.invalid/x'>")
    results = {}
    for name, text in (("with", injected), ("without", re.sub(r"<meta http-equiv=[^>]+>", "", injected))):
        path = tmp_path / f"{name}.html"
        path.write_text(text)
        page = browser.new_page()
        problems = _watch(page)
        page.goto(path.as_uri())
        page.wait_for_timeout(300)  # let the image request end (blocked or failed)
        page.close()
        results[name] = problems
    assert not any(p.startswith(("dialog", "request")) for p in results["with"]), results["with"]
    assert any(p.startswith("dialog") for p in results["without"]), results["without"]
    assert any(p.startswith("request") for p in results["without"]), results["without"]


def test_script_data_cannot_close_its_element():
    from bamax.viz.viewer import script_json

    text = script_json({"s": "</script><!--\u2028\u2029&"})
    assert not re.search(r"[<>&\u2028\u2029]", text)
    assert json.loads(text) == {"s": "</script><!--\u2028\u2029&"}


# -- a finite communication range: each agent's own map ----------------------------------------
def _ranged_record(comm_range=1, method="nearest-frontier", size=7, agents=3, seed=4):
    world = run_method(method, size, size, [seed], agents, record=True, comm_range=comm_range)
    return world, episode_record(world, 0, method)


def test_a_ranged_page_carries_each_agents_map_as_the_checker_rebuilds_it():
    world, record = _ranged_record()
    check_episode(record)
    data = page_data(record)
    assert data["comm_range"] == 1 and data["merge_groups"] == record["merge_groups"]
    first = np.array(data["maps"])
    steps, cols = record["steps"], world.cols
    assert first.shape == (3, world.num_cells) and first.min() == 0 and first.max() <= steps + 1
    positions = [[tuple(p) for p in step] for step in record["positions"]]
    for t, (maps, _) in enumerate(rebuilt_maps(positions, record["merge_groups"])):
        for i, cells in enumerate(maps):
            assert {divmod(int(c), cols) for c in np.flatnonzero(first[i] <= t)} == cells, (t, i)
    np.testing.assert_array_equal(first <= steps, world.known[0])  # and the world's own maps at the end
    assert (first[np.arange(3), world.starts[0]] == 0).all()  # each map starts with its agent's cell
    page = render_page(record)
    assert '<select id="map">' in page and 'id="map-choice" hidden' in page  # shown by the page's script
    blob = re.search(r'<script id="episode-data" type="application/json">(.*?)</script>', page, re.S).group(1)
    assert json.loads(blob)["maps"] == data["maps"]
    assert "maps" not in page_data(episode_record(run_method("nearest-frontier", 7, 7, [4], 3, record=True), 0, "x"))


def test_the_map_selector_shades_what_one_agent_does_not_know(tmp_path, browser):
    world, record = _ranged_record()
    episode, out = tmp_path / "ranged.json", tmp_path / "ranged.html"
    save_episode(record, episode)
    run = subprocess.run(
        [sys.executable, "-m", "bamax.cli", "view", str(episode), "--out", str(out)], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    data = page_data(record)
    first, explored = np.array(data["maps"]), np.array(data["cells"])
    shared = np.array([min([t for t, row in enumerate(explored) if c in row] or [len(explored)]) for c in range(49)])
    # The step and agent with the most explored cells missing from the agent's map: what to shade.
    missing = np.array([[((shared <= t) & (first[i] > t)).sum() for i in range(3)] for t in range(len(explored))])
    step, agent = map(int, np.unravel_index(missing.argmax(), missing.shape))
    assert missing[step, agent] >= 3

    page = browser.new_page()
    problems = _watch(page)
    page.goto(out.as_uri())
    assert page.locator("#map-choice").is_visible()
    assert page.locator("#map option").all_inner_texts() == ["shared"] + [f"agent {i}" for i in range(3)]
    page.eval_on_selector("#step", f"s => {{ s.value = '{step}'; s.dispatchEvent(new Event('input')); }}")
    shared_shot = page.locator("#maze").screenshot()
    page.select_option("#map", str(agent))
    known = int((first[agent] <= step).sum())
    others = [i for g in record["merge_groups"][step] if agent in g for i in g if i != agent]
    merged = ", ".join(map(str, others)) or "nobody"
    expected = f"agent {agent}'s map {known} / 49 cells, merged at step {step} with {merged}"
    assert page.inner_text("#map-label") == expected
    agent_shot = page.locator("#maze").screenshot()
    page.close()
    assert problems == []

    import imageio.v3 as iio

    def pixels(shot, colour):
        image = iio.imread(io.BytesIO(shot))[..., :3].reshape(-1, 3).astype(int)
        rgb = tuple(int(colour[i : i + 2], 16) for i in (1, 3, 5))
        return int((np.abs(image - rgb).sum(1) <= 6).sum())

    assert pixels(shared_shot, "#cdbf94") == 0 and pixels(agent_shot, "#cdbf94") > 20  # the shaded cells
    assert pixels(agent_shot, "#faf4de") < pixels(shared_shot, "#faf4de")


def test_a_shared_map_page_has_no_map_selector(tmp_path, browser):
    episode, _ = _episode_file(tmp_path)
    out = tmp_path / "view.html"
    run = subprocess.run(
        [sys.executable, "-m", "bamax.cli", "view", str(episode), "--out", str(out)], capture_output=True
    )
    assert run.returncode == 0, run.stderr
    page = browser.new_page()
    page.goto(out.as_uri())
    assert not page.locator("#map-choice").is_visible() and not page.locator("#map-label").is_visible()
    page.close()

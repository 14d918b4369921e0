"""Every shipped report, rendered in headless Chromium: no console errors, every image loaded,
nothing wider than the window, and text a person would show (no JSON quoting, no `null`, no
raw Markdown, no -0.00)."""

import re
import subprocess

import pytest

from conftest import CONFIGS, program

# each command that writes a report, and the reports it writes
COMMANDS = {
    "fig5": (["reproduce", "fig5"], ["report.html", "fused/report.html"]),
    "fig7": (["reproduce", "fig7"], ["report.html"]),
    "ros2": (["run", str(CONFIGS / "scenarios/ros2.toml")], ["report.html"]),
    "p2p": (["run", str(CONFIGS / "scenarios/p2p.toml")], ["report.html"]),
    "intercept": (["run", str(CONFIGS / "scenarios/intercept.toml")], ["report.html"]),
    "batch": (
        ["batch", str(CONFIGS / "scenarios/fig5.toml"), "--vary", "body.mass_kg=uniform:18:24", "--vary", "friction.mu_t=list:0.3,0.45"]
        + ["--runs", "12", "--seed", "1"],
        ["report.html"],
    ),
    "plan": (["plan", str(CONFIGS / "scenarios/p2p.toml")], ["report.html"]),
    "launch": (["run", str(CONFIGS / "scenarios/launch_open_loop.toml")], ["report.html"]),
    "robustness": (["study", "robustness", str(CONFIGS / "scenarios/fig5.toml")], ["report.html"]),
    # identify's report needs a log: the experiment, run, then identified ({prev} is the
    # previous step's output folder)
    "identify": (
        [
            ["experiment", "sysid", str(CONFIGS / "robots/paper.toml"), "--room-m", "2"],
            ["run", "{prev}/sysid.toml"],
            ["identify", "{prev}/measurements.csv", "--robot", str(CONFIGS / "robots/paper.toml"), "--fix", "body.mass_kg=20"],
        ],
        ["report.html"],
    ),
}

CHECK = """
const w = window.innerWidth;
const imgs = [...document.images].map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0, Math.round(i.getBoundingClientRect().right)]);
const wide = [...document.querySelectorAll('body *')].filter(e => e.getBoundingClientRect().right > w + 1).slice(0, 5).map(e => e.tagName + ' ' + (e.textContent || '').slice(0, 40));
const svgs = [...document.querySelectorAll('svg')].length;
return {width: w, scroll: document.documentElement.scrollWidth, imgs: imgs, svgs: svgs, wide: wide, text: document.body.innerText};
"""


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = {}
    for name, (args, reports) in COMMANDS.items():
        steps = args if isinstance(args[0], list) else [args]
        prev = None
        for k, step in enumerate(steps):
            d = tmp_path_factory.mktemp(f"{name}{k}") / "out"
            step = [a.replace("{prev}", str(prev)) for a in step]
            r = subprocess.run([str(program()), *step, "--out", str(d)], capture_output=True, text=True)
            assert r.returncode == 0, f"{name}: {r.stderr}"
            prev = d
        out[name] = [prev / rep for rep in reports]
    return out


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_report_renders_cleanly_in_chromium(browser, written, name):
    for report in written[name]:
        assert report.is_file(), report
        browser.get(report.as_uri())
        logs = [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
        assert not logs, f"{report}: console: {logs}"
        page = browser.execute_script(CHECK)
        broken = [src for src, ok, _ in page["imgs"] if not ok]
        assert not broken, f"{report}: images that did not load: {broken}"
        assert page["imgs"] or page["svgs"], f"{report}: no figures"
        assert page["scroll"] <= page["width"] + 1, f"{report}: {page['scroll']} px wide in a {page['width']} px window: {page['wide']}"
        text = page["text"]
        for bad, why in [(r"\bnull\b", "a JSON null"), (r"`", "raw Markdown"), (r"-0\.0+\b(?!\d)", "a negative zero"), (r'"[a-z_]+":', "a JSON key")]:
            m = re.search(bad, text)
            assert not m, f"{report}: {why}: …{text[max(0, m.start() - 60) : m.end() + 60]}…"

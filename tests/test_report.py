"""``synth run --report`` and ``synth report``: the HTML and Markdown report of a design.

The HTML page is opened in headless Chromium: its screenshot must not be blank,
every embedded image must decode, and the page must log no error.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import SEED_FORCE, read_json, run_cli

SECTIONS = (
    "Problem",
    "Design",
    "Bode: T against G_d",
    "Bode: Q, and H(s) against H(z)",
    "Nyquist",
    "Robust phase condition (3.55)",
    "Step response",
    "Sampled loop",
    "Contact simulation",
)
FIGURES = ("bode", "bode-q", "bode-h", "nyquist", "ratio", "step", "walls", "contact")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    code, stdout, stderr = run_cli("run", SEED_FORCE, "--out", out, "--report", "--json", "--starts", "1")
    assert code == 0, stderr
    return out, json.loads(stdout)


@pytest.fixture(scope="module")
def chromium():
    exe = shutil.which("chromium")  # installed by .ci/run (Debian's package); tests install nothing
    if exe is None:
        pytest.skip("chromium is not installed (.ci/run installs Debian's package)")
    return exe


def _browser(exe, tmp_path, url, *extra):
    args = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--enable-logging=stderr",
        "--v=0",
        *extra,
        url,
    ]
    return subprocess.run(args, capture_output=True, text=True, timeout=180)


def _console_errors(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if "CONSOLE" in ln and re.search(r"error|uncaught", ln, re.I)]


def _dom_state(exe, tmp_path, url):
    """(data-images, data-errors, console errors) of the page after load."""
    res = _browser(exe, tmp_path, url, "--dump-dom")
    body = re.search(r"<body[^>]*>", res.stdout)
    assert body, res.stderr[-2000:]
    tag = body.group(0)
    images = re.search(r'data-images="([^"]*)"', tag)
    errors = re.search(r'data-errors="([^"]*)"', tag)
    return (images.group(1) if images else None), (errors.group(1) if errors else None), _console_errors(res.stderr)


# ---- the files --------------------------------------------------------------------------------


@pytest.mark.slow
def test_run_report_json_lists_the_files(run_dir):
    out, summary = run_dir
    assert summary["status"] == "verified"
    for name in ("controller.json", "report.html", "report.md", *(f"report-{f}.png" for f in FIGURES)):
        assert str(out / name) in summary["files"]
        assert (out / name).stat().st_size > 0


@pytest.mark.slow
def test_html_is_self_contained_with_every_section(run_dir):
    out, _ = run_dir
    page = (out / "report.html").read_text()
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", page), "external resource"
    assert "http://" not in page and "https://" not in page
    heads = re.findall(r"<h2>(.*?)</h2>", page)
    assert [h.replace("&amp;", "&") for h in heads] == list(SECTIONS)
    imgs = re.findall(r'data-name="([^"]+)" src="data:image/png;base64,([^"]+)"', page)
    assert [n for n, _ in imgs] == list(FIGURES)
    for name, data in imgs:
        png = base64.b64decode(data)
        assert png == (out / f"report-{name}.png").read_bytes()
        assert png.startswith(b"\x89PNG\r\n\x1a\n")


@pytest.mark.slow
def test_markdown_references_the_png_files(run_dir):
    out, _ = run_dir
    md = (out / "report.md").read_text()
    refs = re.findall(r"!\[[^\]]*\]\((report-[a-z-]+\.png)\)", md)
    assert refs == [f"report-{f}.png" for f in FIGURES]
    assert all((out / r).exists() for r in refs)
    assert [h[3:] for h in md.splitlines() if h.startswith("## ")] == list(SECTIONS)


@pytest.mark.slow
def test_design_table_carries_the_certified_numbers(run_dir):
    """The design row shows the controller file's J, worst ratio and status; the hand design is beside it."""
    out, _ = run_dir
    data = read_json(out / "controller.json")
    md = (out / "report.md").read_text()
    row = next(ln for ln in md.splitlines() if ln.startswith("| design |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[2]) == pytest.approx(data["objective"]["value"], rel=1e-3)
    assert float(cells[3].split()[0]) == pytest.approx(data["robustness"]["max_ratio"], rel=1e-3)
    assert cells[-1] == "verified"
    hand = next(ln for ln in md.splitlines() if ln.startswith("| hand design |"))
    assert "0.01 s + 1" in hand and "0.1 s + 1" in hand


@pytest.mark.slow
def test_sampled_section_states_the_wall_range(run_dir):
    from synth.criteria.sampled_loop import check_sampled
    from synth.model.plant import plant_of
    from synth.verify import read_controller

    out, _ = run_dir
    problem, design, _ = read_controller(str(out / "controller.json"))
    expected = check_sampled(plant_of(problem), design, problem.runtime).summary()
    assert f"| design | {expected} |" in (out / "report.md").read_text()


@pytest.mark.slow
def test_report_command_writes_into_out(run_dir, tmp_path):
    out, _ = run_dir
    code, stdout, stderr = run_cli("report", out / "controller.json", "--out", tmp_path / "rep", "--quiet")
    assert code == 0 and stdout == "" and stderr == ""
    assert (tmp_path / "rep" / "report.html").read_text().count("data:image/png;base64,") == len(FIGURES)


def test_report_command_rejects_a_malformed_file(tmp_path):
    bad = tmp_path / "controller.json"
    bad.write_text("{not json")
    code, _, err = run_cli("report", bad)
    assert code == 2 and err.startswith("synth: error:") and err.count("\n") == 1


# ---- in the browser ------------------------------------------------------------------------------


@pytest.mark.slow
def test_html_renders_in_chromium(run_dir, chromium, tmp_path):
    out, _ = run_dir
    url = (out / "report.html").resolve().as_uri()
    shot = tmp_path / "shot.png"
    res = _browser(chromium, tmp_path, url, f"--screenshot={shot}", "--window-size=1200,3000")
    assert res.returncode == 0 and shot.exists(), res.stderr[-2000:]
    import matplotlib.image as mpimg

    pixels = mpimg.imread(str(shot))[..., :3]
    assert pixels.shape[:2] == (3000, 1200)
    assert float(np.var(pixels)) > 1e-3, "blank screenshot"
    assert float(np.mean(pixels < 0.5)) > 0.01, "no dark pixels: no text or figures drawn"
    assert _console_errors(res.stderr) == []
    images, errors, console = _dom_state(chromium, tmp_path, url)
    assert images == f"{len(FIGURES)}/{len(FIGURES)}"
    assert errors is None and console == []


@pytest.mark.slow
def test_chromium_check_detects_a_broken_page(run_dir, chromium, tmp_path):
    """The same checks flag a page whose script fails and whose image does not decode."""
    out, _ = run_dir
    page = (out / "report.html").read_text()
    page = page.replace("</body>", "<script>undefinedFunction();</script></body>", 1)
    page = page.replace("data:image/png;base64,", "data:image/png;base64,AAAA", 1)
    broken = tmp_path / "broken.html"
    broken.write_text(page)
    images, errors, console = _dom_state(chromium, tmp_path, broken.resolve().as_uri())
    assert images == f"{len(FIGURES) - 1}/{len(FIGURES)}"
    assert errors and "undefinedFunction" in errors


@pytest.mark.slow
def test_walls_axis_is_logarithmic_and_nyquist_marks_the_lost_walls(seed_problem, seed_result):
    from synth.criteria.sampled_loop import check_sampled
    from synth.model.plant import plant_of
    from synth.report.figures import wall_marks, walls_figure

    rep = check_sampled(plant_of(seed_problem), seed_result.design, seed_problem.runtime)
    fig = walls_figure([("design", rep)], seed_problem.runtime.wall_range)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    assert ax.get_xlim() == pytest.approx(seed_problem.runtime.wall_range, rel=1e-12)
    assert "log10" not in ax.get_xlabel()
    marks = wall_marks(rep)
    edges = sorted({k for pair in rep.unstable_walls for k in pair})
    assert [k for k, _ in marks] == edges
    assert all(x == -1.0 / k for k, x in marks)
    assert rep.unstable_walls, "the seed design at 1 ms loses stiff walls; the marks must show them"


@pytest.mark.slow
def test_report_text_names_the_marked_walls(run_dir):
    out, _ = run_dir
    md = (out / "report.md").read_text(encoding="utf-8")
    data = read_json(out / "controller.json")
    lost = data["sampled"]["unstable_walls"]
    if lost:
        assert "Marked -1/k_e at the edges of the walls the sampled loop loses" in md
        assert f"k_e = {lost[0]['min']:.4g} N/m" in md
    else:
        assert "Marked -1/k_e" not in md

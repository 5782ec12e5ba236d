"""The report: rounded numbers with units, readable cells, per-experiment deviations from comments only,
one self-contained report.html with contents and claims summary, rendered by headless Chromium."""

import html as htmllib
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from nanoctl.experiments.report import collect_deviations, experiment_modules, format_value, write_report


@pytest.mark.parametrize("value, key, shown", [
    (11827.062624349532, "", "11827"),  # 5 digits before the point: no exponent, no decimals
    (1.457870720879381, "", "1.458"),
    (3.0333333333333337, "settle_time_s", "3.033 s"),
    (2.5e-7, "error_m", "2.5e-7 m"),
    (0.05, "tol_rad", "0.05 rad"),
    (1.235e8, "", "1.235e+8"),
    (float("nan"), "", "n/a"),
    (None, "", "n/a"),
    (True, "", "yes"),
    (7, "frames_px", "7 px"),
    ({"Eq. (32)": True, "Eq. (35)": False}, "", "Eq. (32) = yes; Eq. (35) = no"),
    ({"rmse_nm": 0.123456789, "n": 3}, "", "rmse = 0.1235 nm; n = 3"),
    ("ratio 1.4578707208 and 2.1", "", "ratio 1.458 and 2.1"),
], ids=lambda v: str(v)[:20])
def test_cells_are_rounded_with_units(value, key, shown):
    assert format_value(value, key) == shown


def test_deviation_scanner_reads_comments_only(tmp_path):
    devs = collect_deviations()
    assert not any(f.endswith("experiments/report.py") for f, _, _ in devs)  # its own pattern never matches
    for f, ln, text in devs:  # every hit is a real comment line of that file
        line = (Path(__file__).resolve().parents[2] / "src" / f).read_text().splitlines()[ln - 1]
        assert re.search(r"#\s*Deviation:", line), (f, ln)
        assert text


@pytest.mark.parametrize("name", ["pendulum", "two_link", "pickup", "drift", "pushing", "pushing_rl"])
def test_experiment_modules_skip_the_package_itself(name):
    # sim/trajectory.py does `from nanoctl import __version__`: the package module `nanoctl` has no path
    # below the package folder and is the API, not science (it once raised ValueError in write_report)
    mods = experiment_modules(name)
    assert mods[0] == f"nanoctl.experiments.{name}"
    assert "nanoctl" not in mods


def test_deviations_are_per_experiment():
    pend = {f for f, _, _ in collect_deviations(experiment_modules("pendulum"))}
    drift = {f for f, _, _ in collect_deviations(experiment_modules("drift"))}
    assert any("control/adaptive_critic.py" in f for f in pend)
    assert not any("control/adaptive_critic.py" in f for f in drift)
    assert any(f.startswith("nanoctl/drift/") for f in drift) and not any(f.startswith("nanoctl/drift/") for f in pend)


@pytest.fixture(scope="module")
def two_link_report(tmp_path_factory):
    from nanoctl.cli.main import main

    out = tmp_path_factory.mktemp("rep") / "r"
    assert main(["reproduce", "two_link", "--quick", "--out", str(out), "--quiet"]) in (0, 1)
    return out


def test_report_html_is_self_contained_with_contents_and_summary(two_link_report):
    text = (two_link_report / "report.html").read_text()
    assert "src='two_link/" not in text and text.count("src='data:image/png;base64,") >= 2
    s = json.loads((two_link_report / "two_link" / "summary.json").read_text())
    n, hold = len(s["claims"]), sum(c["holds"] is True for c in s["claims"])
    body = htmllib.unescape(re.sub(r"<[^>]+>", " ", text))
    first = body.split("Contents")[0]
    assert f"{n} claims of the papers: {hold} hold" in first  # the claims summary comes first
    assert "<nav><h2>Contents</h2>" in text and "href='#claims'" in text and "id='two_link'" in text
    assert not re.search(r"\d\.\d{7,}", body)  # no unrounded floats anywhere
    assert "Departures from the paper in the code two_link runs" in text
    md = (two_link_report / "report.md").read_text()
    assert not re.search(r"\d\.\d{7,}", md) and '{"' not in md  # readable cells, not raw JSON


def test_report_lists_every_experiment_in_the_folder(two_link_report, tmp_path):
    out = tmp_path / "r"
    shutil.copytree(two_link_report, out)
    s = json.loads((out / "two_link" / "summary.json").read_text())
    other = {**s, "experiment": "pendulum", "title": "earlier", "figures": [], "tables": []}
    (out / "pendulum").mkdir()
    (out / "pendulum" / "summary.json").write_text(json.dumps(other))
    from nanoctl.cli.main import _present_summaries

    write_report(out, _present_summaries(out, [s]))
    md = (out / "report.md").read_text()
    assert "## pendulum: earlier" in md and "## two_link" in md and "from an earlier run" in md


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


_CHECK = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images].map(i => i.complete && i.naturalWidth > 0 && i.naturalHeight > 0);
  const tables = [...document.querySelectorAll('table')].map(t => {
    const head = t.querySelectorAll('thead th').length, rows = [...t.querySelectorAll('tbody tr')];
    return t.offsetHeight > 0 && t.offsetWidth > 0 && rows.every(r => r.children.length === head);
  });
  const links = [...document.querySelectorAll('nav a')].map(a => !!document.getElementById(a.hash.slice(1)));
  document.body.setAttribute('data-check', JSON.stringify({imgs, tables, links}));
});</script>"""


def test_report_renders_in_headless_chromium(two_link_report, tmp_path):
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is missing in CI (.ci/run installs Debian's chromium package)")
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    page = tmp_path / "alone" / "report.html"  # moved away from its figures: must still render whole
    page.parent.mkdir()
    page.write_text((two_link_report / "report.html").read_text().replace("</body>", _CHECK + "</body>"))
    res = subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
                          "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    m = re.search(r'data-check="([^"]*)"', res.stdout)
    assert m, res.stderr[-2000:]
    check = json.loads(htmllib.unescape(m.group(1)))
    assert len(check["imgs"]) >= 2 and all(check["imgs"]), check
    assert len(check["tables"]) >= 3 and all(check["tables"]), check
    assert check["links"] and all(check["links"]), check

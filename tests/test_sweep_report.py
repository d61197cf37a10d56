"""The HTML report of a study (orchestrator.study.report), read as a page and looked at in a browser.

The table is made here (no simulation): two controllers, a payload grid, an inertia factor
drawn three times, a diverged case and a failed one whose reason is hostile HTML. The report
must hold every case, escape every text, embed its figures as decodable PNGs, and render in
headless Chromium into a page that is not blank.
"""

import base64
import html.parser
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

from orchestrator.study.report import write_report
from orchestrator.study.runner import value_columns
from orchestrator.study.spec import read_study
from orchestrator.study.table import Table

HOSTILE = "<script>alert('x')</script> & \"quotes\""


@pytest.fixture
def study_dir(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(textwrap.dedent("""
        [study]
        name = "report_test"
        title = "Payload and inertia"
        description = "A made-up table: RMSE grows with the payload and with the inertia factor."
        experiments = ["pd.ssd", "pdff.ssd"]
        seed = 1
        samples = 3
        [parameters."delta.m_load"]
        values = [0.0, 1.0, 2.0]
        [parameters."joint.J_L"]
        uniform = [0.8, 1.2]
        factor = true
        [metrics]
        peak = ["controller.tau_*"]
        [[metrics.saturation]]
        columns = "controller.tau_*"
        limit = 12.0
    """))
    study = read_study(path)
    out = tmp_path / "out"
    table = Table(out / "results.csv", value_columns(study))
    rng = np.random.default_rng(0)
    case = 0
    for e, exp in enumerate(("pd", "pdff")):
        for p, m in enumerate((0.0, 1.0, 2.0)):
            for s in range(3):
                f = 0.8 + 0.4 * rng.random()
                rmse = (1 + e) * (0.1 + 0.05 * m) * f
                row = {"case": case, "case_id": f"{case:016x}", "experiment": exp, "point": p, "sample": s,
                       "delta.m_load": m, "joint.J_L": 1000 * f, "joint.J_L factor": f,
                       "status": "ok", "diverged": False, "reason": "", "notes": "", "stopped_at [s]": 1.0,
                       "elapsed_s [s]": 0.5, "worker": "host:1",
                       "rmse joint 1 [deg]": rmse, "rmse_deg [deg]": rmse, "peak_deg [deg]": 2 * rmse,
                       "rmse_mm [mm]": 3 * rmse, "peak controller.tau_1 [N.m]": 5 + m,
                       "saturated controller.tau_1 [s]": 0.1 * m}
                if exp == "pd" and m == 2.0 and s == 0:
                    row.update(status="failed", diverged=True, reason="output is nan, not a finite number")
                if exp == "pdff" and m == 2.0 and s == 2:
                    row.update(status="failed", diverged=False, reason=HOSTILE)
                table.add(row["case_id"], row)
                case += 1
    table.write()
    return study, out


class Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.rows, self.scripts, self.text = [], 0, 0, []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src", ""))
        elif tag == "tr":
            self.rows += 1
        elif tag == "script":
            self.scripts += 1

    def handle_data(self, data):
        self.text.append(data)


def test_the_report_holds_every_case_escaped_with_embedded_figures(study_dir):
    study, out = study_dir
    path = write_report(out, study)
    page = Page()
    page.feed(path.read_text())
    assert page.scripts == 0  # the hostile reason is text, not a script
    text = "".join(page.text)
    assert HOSTILE in text  # shown as written
    assert "output is nan, not a finite number" in text
    # figures: RMSE against the payload, the spread under the inertia factor, the failures, the
    # peak torque and the time at the limit; each a PNG that decodes
    assert len(page.images) == 5
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1])
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    # the per-experiment summary (2 rows), the failed cases (2), the whole table (18), each with a header
    assert page.rows >= (1 + 2) + (1 + 2) + (1 + 18)
    assert "RMSE against delta.m_load per experiment" in text
    assert "Spread under the joint.J_L perturbation" in text


def test_the_summary_gives_the_spread_over_ok_cases(study_dir):
    study, out = study_dir
    page = Page()
    page.feed(write_report(out, study).read_text())
    text = " ".join(page.text)
    assert "rmse_deg median [deg]" in text and "rmse_deg std [deg]" in text


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_the_report_renders_in_a_headless_browser(study_dir, tmp_path):
    browser = chromium()
    if browser is None:
        pytest.skip("no headless browser installed (Debian: apt-get install -y chromium): the screenshot "
                    "of the report cannot be taken")
    import matplotlib.image

    study, out = study_dir
    report = write_report(out, study)
    shot = tmp_path / "report.png"
    # The background-networking flags keep Chromium from calling out: these machines have no
    # network, and its refused connections slow every start.
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--disable-quic", "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,2600",
                    f"--screenshot={shot}", report.as_uri()],
                   check=True, capture_output=True, timeout=120)
    img = matplotlib.image.imread(shot)
    assert img.shape[0] == 2600 and img.shape[1] == 1280
    # not a blank page: the figures and tables put dark pixels on a good part of it (a blank
    # or error page has almost none). Measured on this report: about 6 % of the pixels are
    # darker than mid-grey; a tenth of that is the bound.
    gray = img[..., :3].mean(axis=2)
    assert (gray < 0.5).mean() > 0.006
    # and colour: the lines and boxes of the figures (a text-only page would be grey)
    saturation = img[..., :3].max(axis=2) - img[..., :3].min(axis=2)
    assert (saturation > 0.3).mean() > 0.001

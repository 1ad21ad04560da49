"""``haor report``: PNG files and the self-contained HTML page, rendered in headless Chromium.

The Chromium test needs Debian's ``chromium`` package (``.ci/run`` installs it); it is
skipped, with the reason, only when no Chromium binary is found.
"""

from __future__ import annotations

import base64
import html
import io
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from helpers import flight_dataset, ishigami_study
from workbench.report import figures as plots
from workbench.cli import main
from workbench.report.html import write_report

DESCRIPTION = "Which input drives <b>y</b> & why?"


@pytest.fixture(scope="module")
def sobol_archive(make_archive):
    ds = make_archive(ishigami_study(
        "sobol", 64, "second_order = true\nnum_resamples = 100\n", name="report-sobol",
        description=DESCRIPTION), "report_sobol")
    return ds


@pytest.fixture(scope="module")
def mc_archive(make_archive):
    return make_archive(ishigami_study(
        "montecarlo", 256, "thresholds = { y = [5.0] }\n"), "report_mc")


@pytest.fixture(scope="module")
def report(sobol_archive, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    page = write_report(sobol_archive, out)
    return page


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs = []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.srcs.append(dict(attrs).get("src") or "")


def images(text: str) -> list[str]:
    parser = _Images()
    parser.feed(text)
    return parser.srcs


def decode_png(data: bytes) -> np.ndarray:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return mpimg.imread(io.BytesIO(data), format="png")


def test_report_files_and_page(sobol_archive, report):
    out = report.parent
    assert report.name == "report.html"
    pngs = sorted(p.stem for p in out.glob("*.png"))
    assert pngs == sorted(n for n, _ in plots.applicable(sobol_archive))
    assert set(pngs) == {"sobol_indices", "second_order", "convergence", "distributions"}
    text = report.read_text(encoding="utf-8")
    srcs = images(text)
    assert len(srcs) == len(pngs) == text.count("<img ")
    for src, name in zip(srcs, [n for n, _ in plots.applicable(sobol_archive)]):
        data = base64.b64decode(src.removeprefix("data:image/png;base64,"))
        assert data == (out / f"{name}.png").read_bytes()  # embedded exactly
        img = decode_png(data)
        assert img.shape[0] > 100 and img.shape[1] > 100 and float(img.std()) > 0
    # the study text, escaped, and its description
    assert html.escape(sobol_archive.attrs["study_text"], quote=True) in text
    assert "Which input drives &lt;b&gt;y&lt;/b&gt; &amp; why?" in text
    assert "<b>y</b>" not in text
    # self-contained: no external resources, no scripts
    assert not re.search(r"""(src|href)=["'](?!data:|#)""", text)
    assert "<script" not in text
    # status counts, provenance and the index tables with intervals
    n = sobol_archive.sizes["sample"]
    assert f'<td class="num">0</td><td>ok</td><td class="num">{n}</td>' in text
    assert f"<td>salib_version</td><td>{sobol_archive.attrs['salib_version']}</td>" in text
    s1 = float(sobol_archive.S1.sel(output="y", parameter="x1"))
    c1 = float(sobol_archive.S1_conf.sel(output="y", parameter="x1"))
    assert f"[{s1 - c1:.4g}, {s1 + c1:.4g}]" in text
    assert "x1 x x3" in text  # second-order pairs
    assert "<pre>study report-sobol" in text  # the text summary of `haor show`


def test_report_cli(mc_archive, tmp_path, capsys):
    from workbench.archive import write_archive

    nc = write_archive(mc_archive, tmp_path / "a.nc")
    assert main(["report", str(nc), "-o", str(tmp_path / "rep")]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'rep' / 'report.html'}"
    assert [p.name for p in (tmp_path / "rep").glob("*.png")] == ["distributions.png"]
    assert main(["report", str(nc)]) == 0  # default folder: beside the archive
    assert (tmp_path / "a" / "report.html").exists()
    assert main(["report", str(tmp_path / "missing.nc")]) == 2


def test_report_montecarlo_and_flight_table(mc_archive, tmp_path):
    mc = mc_archive
    text = write_report(mc, tmp_path / "mc").read_text()
    p = float(mc.exceedance_probability.sel(output="y", threshold=0))
    lo = float(mc.exceedance_low.sel(output="y", threshold=0))
    assert "P(y &gt; 5)" in text and f"{p:.4g}" in text and f"[{lo:.4g}, " in text
    assert len(images(text)) == 1
    # a bare table Dataset (no provenance attributes at all)
    table = flight_dataset()
    text = write_report(table, tmp_path / "ft").read_text()
    assert len(images(text)) == 1 and (tmp_path / "ft" / "flight_table.png").exists()
    cell = table.sustainable_mach.sel(atmosphere="tropical", altitude_km=20.0).values
    assert f"{cell[1]:.3g} [{cell[0]:.3g}, {cell[2]:.3g}]" in text


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "/usr/bin/chromium"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _run_chromium(binary: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = [binary, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


@pytest.mark.slow
def test_report_renders_in_headless_chromium(report, tmp_path):
    binary = _chromium()
    if binary is None:
        pytest.skip("no Chromium binary (Debian package 'chromium'; .ci/run installs it)")
    url = report.resolve().as_uri()
    n_png = len(list(report.parent.glob("*.png")))

    shot = tmp_path / "page.png"
    res = _run_chromium(binary, tmp_path / "profile", f"--screenshot={shot}",
                        "--window-size=1200,3000", url)
    assert shot.exists(), f"no screenshot: {res.returncode}\n{res.stderr[-2000:]}"
    img = mpimg.imread(shot)
    assert img.shape[:2] == (3000, 1200) and float(img.std()) > 0
    # the figures were drawn: the page's own text and tables are black and grey (a few
    # blue links, ~3e3 pixels); the coloured bars and bands cover ~1e5 pixels
    rgb = (img[..., :3] * 255).astype(int)
    saturated = (rgb.max(axis=-1) - rgb.min(axis=-1)) > 60
    assert saturated.sum() > 20000

    res = _run_chromium(binary, tmp_path / "profile", "--dump-dom", url)
    assert res.returncode == 0, res.stderr[-2000:]
    dom = res.stdout
    assert "HAOR workbench study report-sobol" in dom
    srcs = images(dom)
    assert len(srcs) == n_png
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        data = base64.b64decode(src.removeprefix("data:image/png;base64,"))
        assert float(decode_png(data).std()) > 0


SWEEP = """\
[study]
name = "small-flight-table"
method = "sweep"
samples = 16
seed = 2
outputs = ["sustainable_mach"]
quantiles = [0.05, 0.5, 0.95]
[model]
thrust = "paper"
[sweep]
atmosphere = ["tropical", "us-standard"]
altitude_km = [25.0, 30.0, 35.0]
[parameters.drag_coefficient]
distribution = "loguniform"
low = 0.001
high = 0.4
"""


def test_report_of_a_sweep_archive(make_archive, tmp_path):
    ds = make_archive(SWEEP, "sweep")
    assert [n for n, _ in plots.applicable(ds)] == ["flight_table"]
    text = write_report(ds, tmp_path).read_text()
    assert len(images(text)) == 1
    q = ds.quantile_value.sel(output="sustainable_mach", atmosphere="tropical",
                              altitude_km=30.0).values
    assert f"{q[1]:.3g} [{q[0]:.3g}, {q[2]:.3g}]" in text
    assert "atmosphere \\ altitude_km" in text


def test_a_failing_figure_is_reported_not_fatal(mc_archive, tmp_path, monkeypatch):
    def broken(ds):
        raise ValueError("no <data>")

    monkeypatch.setattr(plots, "applicable", lambda ds: [("distributions", plots.distributions),
                                                         ("broken", broken)])
    with pytest.warns(RuntimeWarning, match="figure 'broken' failed: no <data>"):
        text = write_report(mc_archive, tmp_path).read_text()
    assert len(images(text)) == 1
    assert "not drawn (ValueError: no &lt;data&gt;)" in text
    assert not (tmp_path / "broken.png").exists()

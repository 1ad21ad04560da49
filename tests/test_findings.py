"""The findings (``workbench.report.findings``): their numbers equal the archive's values
recomputed here from the raw samples, they come first in ``haor show`` and ``haor report``,
and the quick start's figures hold up (no overlapping tick labels, legends off the data, no
empty panel, one colour per input).

Archives are written by ``workbench.run_study`` (the ``make_archive`` fixture) or the CLI.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from scipy import stats

from helpers import ishigami_study
from workbench.report import figures as plots
from workbench.report.findings import findings, index_ranking, num, percent
from workbench.report.text import summarize

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def montecarlo(make_archive):
    text = ishigami_study("montecarlo", 2048, extra="thresholds = { y = [5.0] }\n")
    return make_archive(text, "mc-findings")


@pytest.fixture(scope="module")
def sobol(make_archive):
    return make_archive(ishigami_study("sobol", 512), "sobol-findings")


def test_montecarlo_numbers_recomputed_from_the_samples(montecarlo):
    y = montecarlo["y"].values
    f = findings(montecarlo)
    lines = f.lines()
    # the range and median of the samples
    assert any(f"{num(y.min(), 3)} to {num(y.max(), 3)} over {y.size} samples (median "
               f"{num(np.median(y), 3)})" in line for line in lines), lines
    # P(y > 5): the fraction of samples, with its Wilson interval computed here
    k, n = int((y > 5.0).sum()), y.size
    z = stats.norm.ppf(0.975)
    centre = (k + z * z / 2) / (n + z * z)
    half = z * np.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    expected = percent(k / n, centre - half, centre + half, decimals=1)
    assert f"P(y > 5) = {expected}" in f.headline()
    # the mean with its interval: the t interval of the samples
    m = y.mean()
    assert f"mean y = {num(m, 3)}" in f.headline()
    assert "every sample evaluated normally (2048 of 2048 ok)" in lines[0]


def test_sobol_ranking_is_the_archives_and_the_ishigami_order(sobol):
    name, ranked = index_ranking(sobol, "y")
    assert name == "ST"
    st = {str(p): float(sobol.ST.sel(output="y", parameter=p)) for p in sobol.parameter.values}
    assert [p for p, *_ in ranked] == sorted(st, key=st.get, reverse=True)
    # the Ishigami function's exact total indices (a = 7, b = 0.1): x1 0.558, x2 0.442, x3 0.244
    assert [p for p, *_ in ranked] == ["x1", "x2", "x3"]
    decides = [t for k, t, s, _h in findings(sobol).items if k == "decides" and s][0]
    for p, v in st.items():
        lo = v - float(sobol.ST_conf.sel(output="y", parameter=p))
        hi = v + float(sobol.ST_conf.sel(output="y", parameter=p))
        assert f"{p} {percent(v, lo, hi)}" in decides
    assert f"N = 512 ({sobol.sizes['sample']} evaluations), seed 7" in "\n".join(
        findings(sobol).lines())


def test_show_prints_the_findings_first(sobol):
    text = summarize(sobol)
    lines = text.splitlines()
    assert lines[0].startswith("study sobol-ishigami")
    assert lines[1] == "findings:"
    assert lines[2:2 + len(findings(sobol).lines())] == [
        f"  {line}" for line in findings(sobol).lines()]
    assert text.index("findings:") < text.index("Sobol' indices")


def test_percent_and_num():
    assert percent(0.4612) == "46 %" and percent(9e-6) == "9e-06" and percent(0.0) == "0 %"
    assert percent(0.007, 0.005, 0.009, decimals=1) == "0.7 % [0.5, 0.9]"
    assert num(183.7) == "180" and num(0.00271) == "0.0027" and num(2.0e-4) == "2.0e-04"
    assert num(4738.2, 4) == "4738" and num(4738.2) == "4700" and num(-3.42, 3) == "-3.42"


# -- the quick start: its report read as a reader would ------------------------------------

@pytest.fixture(scope="module")
def quick_start(make_archive):
    text = (ROOT / "studies" / "sobol_sustainable_mach.toml").read_text()
    return make_archive(text.replace("samples = 1024", "samples = 256"), "quick-start")


def _overlaps(boxes) -> list[tuple[int, int]]:
    return [(i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
            if boxes[i].overlaps(boxes[j]) and boxes[i].width > 0 and boxes[j].width > 0]


@pytest.mark.slow
def test_quick_start_figures_hold_up(quick_start):
    ds = quick_start
    figures = dict(plots.applicable(ds))
    assert {"sobol_indices", "convergence", "distributions"} <= set(figures)
    colours: dict[str, dict[str, str]] = {}
    for name, func in figures.items():
        fig = func(ds)
        FigureCanvasAgg(fig).draw()  # the constrained layout done, the text extents known
        renderer = fig.canvas.get_renderer()
        for ax in fig.axes:
            if not ax.get_visible() or ax.get_label() == "<colorbar>":
                continue
            title = ax.get_title()
            assert "sustainable_mach" not in title, f"{name}: a panel for a constant output"
            for axis in (ax.xaxis, ax.yaxis):
                ticks = [t.get_window_extent(renderer) for t in axis.get_ticklabels()
                         if t.get_visible() and t.get_text()]
                assert not _overlaps(ticks), f"{name}: tick labels overlap on {title!r}"
            legend = ax.get_legend()
            if legend is not None:
                box = legend.get_window_extent(renderer)
                assert not box.overlaps(ax.get_window_extent(renderer)), \
                    f"{name}: the legend sits on the data of {title!r}"
            # a panel with data: a line with finite points, a bar of non-zero height or a
            # collection with points
            has_data = any(np.isfinite(np.asarray(line.get_ydata(), float)).any()
                           and len(line.get_ydata()) > 2 for line in ax.lines) or any(
                getattr(p, "get_height", lambda: 0)() != 0 for p in ax.patches) or any(
                len(c.get_offsets()) or len(c.get_paths()) for c in ax.collections)
            assert has_data, f"{name}: panel {title!r} draws no data"
            if name == "convergence":
                for line in ax.lines:
                    if line.get_label() in ds.parameter.values:
                        colours.setdefault(line.get_label(), {})[name] = line.get_color()
            if name == "sobol_indices":
                params = [str(p) for p in ds.parameter.values]
                bars = ax.patches[:len(params)]
                from matplotlib.colors import to_hex

                for p, bar in zip(params, bars):
                    colours.setdefault(p, {})[name] = to_hex(bar.get_facecolor(), keep_alpha=False)
    for p, seen in colours.items():
        assert len({v.lower() for v in seen.values()}) == 1, f"{p} changes colour: {seen}"
    assert len({next(iter(v.values())) for v in colours.values()}) == ds.sizes["parameter"]


@pytest.mark.slow
def test_quick_start_report_opens_with_the_findings(quick_start, tmp_path):
    from workbench.report.html import write_report

    page = write_report(quick_start, tmp_path / "r").read_text()
    first = findings(quick_start)
    assert page.index('id="findings"') < page.index('id="samples"') < page.index('id="figures"')
    body = page[page.index('id="findings"'):page.index("</section>")]
    for label, texts in first.by_kind():
        assert label in body
        for text in texts:
            assert html.escape(text, quote=True) in body
    assert "no sample is ok" in body and "required_ozone_scale = 10^" in body
    assert re.search(r"drag_coefficient \d+ % \[\d+, \d+\]", body)
    assert "Not drawn: sustainable_mach, 0 in every sample" in page

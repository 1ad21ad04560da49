"""Text for people: an output with nothing to analyse is one line in ``haor show``, the run's
summary and the HTML report, not a table of NaN."""

import textwrap

import numpy as np
import pytest

import workbench
from helpers import haor_study
from workbench.report.text import summarize
from workbench.report.tables import render_html, sections

STEADY = haor_study("constant-output", "sobol", 16,
                    ["sustainable_mach", "log10(required_ozone_scale)"])


def test_a_constant_output_is_one_line_everywhere():
    ds = workbench.run_study(workbench.parse_study(STEADY))
    assert (ds["sustainable_mach"].values == 0).all()  # real ozone: nothing flies
    assert np.isnan(ds["S1"].sel(output="sustainable_mach")).all()  # the archive keeps NaN
    text = summarize(ds)
    # its table section (the findings above say the same in their "main numbers")
    part = text.split("\nsustainable_mach:\n", 1)[1].split("log10(required_ozone_scale):")[0]
    assert part.strip() == ("0 in every sample (64 of 64): a constant output, so its indices "
                            "are undefined (NaN in the archive)")
    # the other output keeps its tables
    assert "Sobol' indices" in text.split("log10(required_ozone_scale):", 1)[1]
    html = render_html(sections(ds))
    assert "0 in every sample (64 of 64)" in html


def test_an_output_that_failed_in_every_sample_is_one_line(monkeypatch):
    def model(x, k):
        return {"y": np.sin(k * x), "broken": np.full_like(x, np.nan)}

    workbench.register_model("broken-output", model, inputs={"x": (0.0, 3.0), "k": (1.0, 4.0)},
                             outputs=["y", "broken"])
    try:
        study = workbench.parse_study(textwrap.dedent("""\
            [study]
            name = "broken"
            method = "montecarlo"
            samples = 64
            outputs = ["y", "broken"]
            on_failure = "drop"
            [model]
            name = "broken-output"
            [parameters.x]
            distribution = "uniform"
            low = 0.0
            high = 3.0
            [parameters.k]
            distribution = "uniform"
            low = 1.0
            high = 4.0
            """))
        with pytest.warns(UserWarning, match="no usable samples"):
            ds = workbench.run_study(study)
    finally:
        workbench.models.unregister_model("broken-output")
    text = summarize(ds)
    assert ("broken:\n  no finite value in any of the 64 samples (every sample failed): no "
            "statistics and no indices") in text
    assert "nan" not in text.split("broken:", 1)[1]
    assert "nan" not in text.split("\nbroken:\n", 1)[0]  # nor in the findings

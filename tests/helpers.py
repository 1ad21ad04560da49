"""Pieces of study files and small Datasets shared by the tests (plain functions: test files
build module-level study texts from them; the fixtures are in conftest.py)."""

import textwrap

#: The two uncertain inputs of the small HAOR studies (drag coefficient and efficiency).
DRAG_AND_EFFICIENCY = {"drag_coefficient": (0.1, 0.4), "efficiency": (0.5, 0.95)}


def uniform(**ranges) -> str:
    """``[parameters.<name>]`` tables of uniform distributions: ``name=(low, high)``."""
    return "".join(f'[parameters.{k}]\ndistribution = "uniform"\nlow = {lo}\nhigh = {hi}\n'
                   for k, (lo, hi) in ranges.items())


def y_study(method: str, samples: int, model: str, **ranges) -> str:
    """A study of the output ``y`` of a model (``model``: the ``[model]`` lines)."""
    return (f'[study]\nname = "y"\nmethod = "{method}"\nsamples = {samples}\n'
            f'outputs = ["y"]\n[model]\n{model}\n' + uniform(**ranges))


def haor_study(name: str, method: str, samples: int, outputs, seed: int = 1,
               **ranges) -> str:
    """A HAOR study of ``outputs`` over uniform inputs (default: drag and efficiency)."""
    listed = ", ".join(f'"{o}"' for o in outputs)
    return (f'[study]\nname = "{name}"\nmethod = "{method}"\nsamples = {samples}\n'
            f'seed = {seed}\noutputs = [{listed}]\n' + uniform(**(ranges or DRAG_AND_EFFICIENCY)))


def study_issues(text: str) -> dict[str, str]:
    """The issues a study text is refused with, as ``{key path: message}``."""
    import pytest

    from workbench.study import StudyError, parse_study

    with pytest.raises(StudyError) as err:
        parse_study(text)
    return {i.path: i.message for i in err.value.issues}


PI = "3.14159"
ISHIGAMI = "".join(f"""
[parameters.x{i}]
distribution = "uniform"
low = -{PI}
high = {PI}
""" for i in (1, 2, 3))


def ishigami_study(method: str, samples: int, extra: str = "", name: str | None = None,
                   description: str = "Ishigami check") -> str:
    """A study of the Ishigami function's output ``y`` (seed 7); ``extra``: more [study] keys."""
    return textwrap.dedent(f"""\
        [study]
        name = "{name or method + '-ishigami'}"
        description = "{description}"
        method = "{method}"
        samples = {samples}
        seed = 7
        outputs = ["y"]
        """) + textwrap.dedent(extra) + '[model]\nname = "ishigami"\n' + ISHIGAMI


ATMOSPHERES = ["tropical", "midlatitude-summer", "subarctic-winter"]
ALTITUDES = [20.0, 25.0, 30.0, 35.0]


def flight_dataset(quantiles=True):
    """A synthetic flight table: sustainable Mach by atmosphere and altitude, with its
    5/50/95 % quantiles (``quantiles=True``) or the median alone."""
    import numpy as np
    import xarray as xr

    rng = np.random.default_rng(4)
    median = rng.uniform(0.05, 0.25, (3, 4))
    coords = {"atmosphere": ATMOSPHERES,
              "altitude_km": ("altitude_km", ALTITUDES, {"units": "km",
                                                         "long_name": "flight altitude"})}
    attrs = {"units": "1", "long_name": "sustainable Mach number"}
    if not quantiles:
        return xr.Dataset({"sustainable_mach": (("atmosphere", "altitude_km"), median, attrs)},
                          coords=coords)
    data = np.stack([0.3 * median, median, 3 * median], axis=-1)
    return xr.Dataset(
        {"sustainable_mach": (("atmosphere", "altitude_km", "quantile"), data, attrs)},
        coords={**coords, "quantile": [0.05, 0.5, 0.95]})


def interrupt_after(monkeypatch, k):
    """Ctrl-C after ``k`` chunks have been evaluated (``executor.evaluate_rows`` patched)."""
    from workbench.run.execution import executor

    real = executor.evaluate_rows
    calls = {"n": 0}

    def flaky(*args, **kwargs):
        if calls["n"] >= k:
            raise KeyboardInterrupt
        calls["n"] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(executor, "evaluate_rows", flaky)
    return calls

"""Fuzzing the shipped study files (issue 13): whatever a mutation does to a study file
(types, keys, values, nesting, sizes, encodings), ``validate`` and ``run`` either succeed or
raise the study error (:class:`~workbench.study.StudyError`; a run may also stop with
:class:`~workbench.methods.FailedSamplesError`, the documented "samples failed, choose a
failure policy"), never anything else.

Runs use tiny sizes: the shipped files' samples are first made small for their method, and a
valid mutant is run only when it is cheap (steady outputs, a few thousand evaluations).
"""

import json
import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import workbench
from workbench.methods import FailedSamplesError
from workbench.study import StudyError, load_study, parse_study

STUDIES = sorted((Path(__file__).resolve().parent.parent / "studies").glob("*.toml"))

#: Small samples per method, valid for the shipped files (FAST needs N > 4 M^2 = 64).
SMALL = {"sobol": 16, "fast": 80, "morris": 6, "pce": 64, "montecarlo": 32, "sweep": 8}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}"
                               for k, x in v.items()) + "}"
    raise TypeError(type(v))  # pragma: no cover


def to_toml(doc: dict) -> str:
    """TOML text of a parsed document (sections as tables, the rest inline)."""
    lines = []
    for key, value in doc.items():
        if not isinstance(value, dict):
            lines.append(f"{json.dumps(str(key))} = {_toml_value(value)}")
    for key, value in doc.items():
        if isinstance(value, dict):
            lines.append(f"[{json.dumps(str(key))}]")
            for k, v in value.items():
                lines.append(f"{json.dumps(str(k))} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def _small(doc: dict) -> dict:
    study = doc.get("study", {})
    method = study.get("method")
    if "samples" in study and method in SMALL:
        study["samples"] = SMALL[study.get("sweep_method", method) if method == "sweep"
                                 else method]
    study.pop("num_resamples", None)
    return doc


BASES = {p.name: _small(tomllib.loads(p.read_text())) for p in STUDIES}

scalars = st.one_of(
    st.booleans(),
    st.integers(-2, 2), st.integers(-2**63, 2**63 - 1), st.sampled_from([2**40, 2**62, 0]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -0.0, 1e-300]),
    st.text(max_size=12), st.sampled_from(["uniform", "normal", "sobol", "pce", "haor",
                                           "sustainable_mach", "log10(thrust)", "x" * 300]),
)
values = st.recursive(scalars,
                      lambda inner: st.one_of(st.lists(inner, max_size=4),
                                              st.dictionaries(st.text(max_size=8), inner,
                                                              max_size=3)),
                      max_leaves=8)


def _paths(doc, prefix=()):
    for k, v in doc.items():
        yield prefix + (k,)
        if isinstance(v, dict):
            yield from _paths(v, prefix + (k,))


@st.composite
def mutants(draw):
    name = draw(st.sampled_from(sorted(BASES)))
    doc = json.loads(json.dumps(BASES[name], allow_nan=True))
    for _ in range(draw(st.integers(0, 2))):
        paths = list(_paths(doc))
        kind = draw(st.sampled_from(["delete", "replace", "add", "nest", "size", "rename",
                                     "perturb", "perturb", "perturb"]))
        if not paths:
            kind = "add"
        path = draw(st.sampled_from(paths)) if paths else ()
        holder = doc
        for part in path[:-1]:
            holder = holder[part]
        key = path[-1] if path else None
        if kind == "delete":
            del holder[key]
        elif kind == "replace":
            holder[key] = draw(values)
        elif kind == "add":
            target = holder if draw(st.booleans()) else doc
            target[draw(st.sampled_from(["samples", "seed", "chunk_size", "workers", "order",
                                         "low", "high", "extra", "distribution", "mean"]))] = \
                draw(values)
        elif kind == "nest":
            holder[key] = draw(st.sampled_from([[holder[key]], {"x": holder[key]}]))
        elif kind == "perturb":  # the same type, another value: often still valid
            v = holder[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if isinstance(v, int):
                holder[key] = draw(st.integers(0, 2 * v + 8))
            else:
                holder[key] = v * draw(st.sampled_from([0.5, 0.9, 1.1, 2.0, -1.0, 0.0]))
        elif kind == "size":
            holder[key] = draw(st.sampled_from([0, -1, 1, 2, 3, 2**31, 2**40, 10**18]))
        else:
            holder[draw(st.text(min_size=1, max_size=10))] = holder.pop(key)
    text = to_toml(doc)
    if draw(st.integers(0, 9)) == 0:  # encodings: a stray byte or character somewhere
        raw = text.encode()
        at = draw(st.integers(0, len(raw)))
        raw = raw[:at] + draw(st.sampled_from([b"\xff", b"\x00", "é".encode(), b"\xc3",
                                               "\u2028".encode()])) + raw[at:]
        return name, raw
    return name, text.encode()


def _cheap(study) -> bool:
    model = study.model_object()
    dims = any(model.outputs()[o].dims for o in study.store)
    slow = any(model.outputs()[o.name].group == "trajectory" for o in study.outputs) \
        if study.model == "haor" else False
    return not dims and not slow and study.n_evaluations() <= 4096


@pytest.mark.slow
@settings(max_examples=50, deadline=None, suppress_health_check=list(HealthCheck))
@given(mutants())
def test_mutated_study_files_validate_and_run_or_raise_the_study_error(tmp_path_factory,
                                                                       mutant):
    name, raw = mutant
    path = tmp_path_factory.mktemp("fuzz") / name
    path.write_bytes(raw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            study = load_study(path)
        except StudyError:
            event("invalid")
            return
        if not _cheap(study):
            event("valid, not run (expensive)")
            return
        try:
            workbench.run_study(study, output=path.with_suffix(".nc"))
            event("valid, ran")
        except (StudyError, FailedSamplesError):
            event("valid, run refused")


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.name)
def test_the_serialiser_round_trips_the_shipped_studies(path):
    doc = tomllib.loads(path.read_text())
    assert tomllib.loads(to_toml(doc)) == doc
    assert parse_study(to_toml(doc)).hash() == load_study(path).hash()


# ---------------------------------------------------------------------------------------
# user models' outputs (issue 30): whatever a function returns for an output, a run either
# archives exactly one real value per row or says, in one line naming the model and the
# output, what is wrong; never broadcast, truncated or a traceback.
# ---------------------------------------------------------------------------------------

#: How a fuzzed function builds an output for a block of ``n`` rows.
OUTPUT_KINDS = st.one_of(
    st.tuples(st.just("rows"), st.sampled_from(["float64", "float32", "int64", "int8",
                                                 "bool", "complex128", "U3", "object"])),
    st.tuples(st.just("length"), st.integers(-3, 3)),  # n + k values
    st.tuples(st.just("scalar"), st.floats(allow_nan=True, allow_infinity=True)),
    st.tuples(st.just("wide"), st.integers(1, 3)),
    st.tuples(st.just("nan_rows"), st.floats(0.0, 1.0)),
    st.tuples(st.just("none"), st.none()),
)


def _fuzzed_output(kind, n, x):
    tag, arg = kind
    if tag == "rows":
        return (x * 10).astype(arg) if arg != "object" else np.array(list(x), dtype=object)
    if tag == "length":
        return np.resize(x, max(n + arg, 0))
    if tag == "scalar":
        return arg
    if tag == "wide":
        return np.stack([x] * arg, axis=1) if arg > 1 else x[:, None]
    if tag == "nan_rows":
        return np.where(x < arg, np.nan, x)
    return None


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(OUTPUT_KINDS)
def test_fuzzed_user_model_outputs_are_archived_exactly_or_refused_in_one_line(kind):
    from workbench.models import register_model, unregister_model

    def model(x, z):
        return {"y": _fuzzed_output(kind, len(x), x)}

    register_model("fuzzy", model, {"x": (0.0, 1.0), "z": (0.0, 1.0)}, ["y"])
    text = ('[study]\nname = "fz"\nmethod = "montecarlo"\nsamples = 32\noutputs = ["y"]\n'
            'on_failure = "drop"\n[model]\nname = "fuzzy"\n[parameters.x]\n'
            'distribution = "uniform"\nlow = 0.0\nhigh = 1.0\n[parameters.z]\n'
            'distribution = "uniform"\nlow = 0.0\nhigh = 1.0\n')
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                ds = workbench.run_study(parse_study(text))
            except FailedSamplesError:
                event("every sample failed")
                return
            except ValueError as exc:
                message = str(exc)
                assert "\n" not in message and "model 'fuzzy'" in message, message
                assert "'y'" in message or "raised" in message, message
                event(f"refused: {kind[0]}")
                return
        x = ds["inputs"].sel(parameter="x").values
        expected = np.asarray(_fuzzed_output(kind, len(x), x), dtype=float)
        assert expected.shape == x.shape  # only one value per row is ever archived
        y = ds["y"].values
        assert np.array_equal(y[np.isfinite(expected)], expected[np.isfinite(expected)])
        event(f"archived: {kind[0]}")
    finally:
        unregister_model("fuzzy")

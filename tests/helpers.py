"""Pieces of study files shared by the tests."""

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


def study_issues(text: str) -> dict[str, str]:
    """The issues a study text is refused with, as ``{key path: message}``."""
    import pytest

    from workbench.study import StudyError, parse_study

    with pytest.raises(StudyError) as err:
        parse_study(text)
    return {i.path: i.message for i in err.value.issues}

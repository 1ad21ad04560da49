"""Models: what a study evaluates (``[model] name = "..."``).

Every model is an instance of :class:`~workbench.models.base.Model`: it declares its inputs,
outputs and settings and evaluates a block of rows to output arrays plus per-sample status.
Three are built in: ``"haor"`` (the physics core, the default), ``"ishigami"`` and
``"sobol-g"`` (analytic verification functions). Users add their own

* from a script or notebook, with :func:`register_model`::

      def wave(x, k):
          return {"y": np.sin(k * x)}

      workbench.register_model("wave", wave, inputs={"x": (0, 3.14), "k": (1, 4)},
                               outputs=["y"])

* or from an installed package, with an entry point in its ``pyproject.toml``::

      [project.entry-points."workbench.models"]
      wave = "mypackage.models:wave_model"    # a Model, a Model subclass or a factory

A study names a model; the name is looked up among the registered models and then among
the entry points *of that name*. It is never read as a module path: a study file cannot
make the workbench import a module or run code that is not installed as a model.
"""

from __future__ import annotations

from importlib.metadata import entry_points

from workbench.models.base import Model, function_status
from workbench.models.function import FunctionModel, Ishigami, SobolG
from workbench.models.haor import HaorModel
from workbench.registry import suggest

__all__ = ["Model", "FunctionModel", "register_model", "unregister_model", "get_model",
           "model_names", "function_status", "ENTRY_POINT_GROUP", "DEFAULT_MODEL"]

#: The entry-point group of models installed by packages.
ENTRY_POINT_GROUP = "workbench.models"

#: The model of a study without ``[model] name``.
DEFAULT_MODEL = "haor"

_BUILT_IN: dict[str, Model] = {m.name: m for m in (HaorModel(), Ishigami(), SobolG())}
_REGISTERED: dict[str, Model] = {}


def register_model(name, function=None, inputs=None, outputs=None, *, description: str = "",
                   version: str = "1", replace: bool = True) -> Model:
    """Make a vectorised function (or a :class:`Model`) available to studies by name.

    Parameters
    ----------
    name : str
        The name a study gives in ``[model] name = "..."``.
    function : callable or Model
        ``function(**columns) -> dict[str, ndarray]``: one 1-D array per input in, one 1-D
        array per output out. Or a ready :class:`Model` (then ``inputs``/``outputs`` are not
        given).
    inputs : dict
        Input name -> valid ``(low, high)`` range or a registry
        :class:`~workbench.registry.Input`.
    outputs : iterable of str or Output
    description : str
        One line (default: the first line of the function's docstring).
    version : str
        Enters the checkpoint hash; change it when the function's numbers change.
    replace : bool
        Replace a model registered earlier under this name (a built-in cannot be replaced).

    Returns
    -------
    Model
        The registered model (a :class:`FunctionModel` for a function).

    Raises
    ------
    ValueError
        A built-in name, an existing name with ``replace=False``, or bad declarations.

    Examples
    --------
    >>> import numpy as np, workbench
    >>> def wave(x, k):
    ...     return {"y": np.sin(k * x)}
    >>> m = workbench.register_model("wave", wave, {"x": (0, 3), "k": (1, 4)}, ["y"])
    >>> sorted(m.inputs())
    ['k', 'x']
    """
    name = str(name)
    if name in _BUILT_IN:
        raise ValueError(f"{name!r} is a built-in model and cannot be replaced")
    if name in _REGISTERED and not replace:
        raise ValueError(f"a model {name!r} is already registered")
    if isinstance(function, Model):
        if inputs is not None or outputs is not None:
            raise ValueError("give inputs and outputs only with a function, not with a Model")
        model = function
        if model.name != name:
            raise ValueError(f"the model is named {model.name!r}, not {name!r}")
    else:
        if inputs is None or outputs is None:
            raise ValueError(f"model {name!r}: give its inputs and outputs")
        model = FunctionModel(name, function, inputs, outputs, description=description,
                              version=version)
    _REGISTERED[name] = model
    return model


def unregister_model(name: str) -> None:
    """Forget a model registered with :func:`register_model` (no error if unknown)."""
    _REGISTERED.pop(name, None)


def _entry_points():
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def model_names() -> tuple[str, ...]:
    """Return the names of every available model: built in, registered, installed."""
    return tuple(dict.fromkeys([*_BUILT_IN, *_REGISTERED, *_entry_points()]))


def _load(ep) -> Model:
    obj = ep.load()
    if isinstance(obj, type) and issubclass(obj, Model):
        obj = obj()
    elif not isinstance(obj, Model) and callable(obj):
        obj = obj()
    if not isinstance(obj, Model):
        raise TypeError(f"entry point {ep.name!r} ({ep.value}) of group {ENTRY_POINT_GROUP!r} "
                        f"gives {type(obj).__name__}, not a workbench Model")
    if obj.name != ep.name:
        raise ValueError(f"entry point {ep.name!r} gives a model named {obj.name!r}")
    return obj


def get_model(name: str) -> Model:
    """Return the model of a name: built in, registered, or an installed entry point.

    Parameters
    ----------
    name : str or Model
        A model's name (a Model is returned as it is).

    Raises
    ------
    ValueError
        No model has this name; the nearest is suggested.
    """
    if isinstance(name, Model):
        return name
    for table in (_BUILT_IN, _REGISTERED):
        if name in table:
            return table[name]
    ep = _entry_points().get(name)
    if ep is not None:
        model = _REGISTERED[name] = _load(ep)
        return model
    names = model_names()
    raise ValueError(f"unknown model {name!r}{suggest(str(name), names)}; models: "
                     f"{', '.join(names)}")

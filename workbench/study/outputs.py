"""Analysed outputs as a study names them: ``"name"`` or ``"log10(name)"``."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

from workbench.archive.names import variable_name
from workbench.messages import suggest

__all__ = ["OutputSpec", "is_transform_call"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_CALL = re.compile(r"(?P<fn>[A-Za-z_][A-Za-z0-9_]*)\((?P<arg>.*)\)")
_TRANSFORMS = ("log10",)


@dataclass(frozen=True)
class OutputSpec:
    """One analysed output: a model output ``name``, a ``transform`` applied to its values
    before the analysis, and the ``label`` as written in the study.

    Examples
    --------
    >>> OutputSpec.parse("log10(thrust_to_drag)")
    OutputSpec(name='thrust_to_drag', transform='log10', label='log10(thrust_to_drag)')
    >>> OutputSpec.parse("sustainable_mach").transform
    'identity'
    """

    name: str
    transform: Literal["identity", "log10"] = "identity"
    label: str = ""

    def __post_init__(self) -> None:
        if not self.label:
            label = self.name if self.transform == "identity" else f"{self.transform}({self.name})"
            object.__setattr__(self, "label", label)

    @classmethod
    def parse(cls, text: str) -> "OutputSpec":
        """Parse ``"name"`` or ``"log10(name)"`` (no registry check); ValueError for anything
        else (an unknown transform, spaces inside the parentheses)."""
        if _IDENT.fullmatch(text):
            return cls(text, "identity", text)
        call = _CALL.fullmatch(text)
        if call is None:
            raise ValueError(f"{text!r} is not an output name or log10(name)")
        fn, arg = call["fn"], call["arg"]
        if fn not in _TRANSFORMS:
            raise ValueError(f"unknown transform {fn!r} in {text!r}{suggest(fn, _TRANSFORMS)}: "
                             "only log10(name) is supported")
        if not _IDENT.fullmatch(arg):
            tidy = f"{fn}({arg.strip()})" if _IDENT.fullmatch(arg.strip()) else f"{fn}(name)"
            raise ValueError(f"{text!r} is not an output name or log10(name); write {tidy!r}")
        return cls(arg, "log10", text)

    @property
    def variable(self) -> str:
        """The archive variable name (``log10(thrust_to_drag)`` -> ``log10_thrust_to_drag``),
        also its key in the resolved ``thresholds`` and ``fill_value`` tables."""
        return variable_name(self.label)

    def apply(self, values):
        """Return the transform of an array of output values (``log10``: NaN, a failed sample,
        for non-positive values, without a warning)."""
        v = np.asarray(values, dtype=float)
        if self.transform == "identity":
            return v
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), np.nan)


def is_transform_call(text: str) -> bool:
    """Return True for text shaped like a transform call, ``fn(arg)``."""
    return _CALL.fullmatch(text) is not None

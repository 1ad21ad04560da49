"""The HAOR model in one place: its inputs, outputs and presets (:mod:`.registry`) and its
evaluator (:mod:`.evaluate`: ``evaluate(outputs, **inputs) -> xarray.Dataset``), over the
physics (:mod:`workbench.physics`) and the atmosphere (:mod:`workbench.atmosphere`). The
model protocol's adapter is :class:`workbench.models.haor.HaorModel`."""

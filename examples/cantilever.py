"""A user's own model: the tip deflection and root stress of a cantilever beam.

A rectangular cantilever of length ``L`` [m], width ``b`` [m] and height ``h`` [m], made of
a material of Young's modulus ``E`` [GPa], carries a point load ``P`` [kN] at its tip.
Euler-Bernoulli beam theory gives (e.g. Gere and Goodno, *Mechanics of Materials*, sec. 9.3)

.. math::

    I = \\frac{b h^3}{12}, \\qquad
    \\delta = \\frac{P L^3}{3 E I}, \\qquad
    \\sigma = \\frac{P L\\, h / 2}{I}

(second moment of area, tip deflection, bending stress at the root). The function below is
vectorised (whole arrays in, whole arrays out) and declares its inputs and outputs, which is
all the workbench needs. Use it from a script or notebook::

    import workbench
    from cantilever import register
    register()                              # now a study can say [model] name = "cantilever"
    ds = workbench.run_study("cantilever.toml")

or install it as a package with an entry point in its ``pyproject.toml``::

    [project.entry-points."workbench.models"]
    cantilever = "cantilever:MODEL"

and run ``haor run cantilever.toml`` from any folder.
"""


from workbench.models import FunctionModel
from workbench.specs import Input, Output

__all__ = ["cantilever", "INPUTS", "OUTPUTS", "MODEL", "register"]


def cantilever(P, L, E, b, h):
    """Tip deflection [mm] and root bending stress [MPa] of a cantilever with a tip load.

    Parameters
    ----------
    P : ndarray
        Tip load [kN].
    L : ndarray
        Length [m].
    E : ndarray
        Young's modulus [GPa].
    b, h : ndarray
        Width and height of the rectangular section [m].

    Returns
    -------
    dict
        ``deflection_mm`` and ``stress_mpa``, arrays of the inputs' shape.
    """
    inertia = b * h**3 / 12.0                                   # m^4
    deflection = P * 1e3 * L**3 / (3.0 * E * 1e9 * inertia)     # m
    stress = P * 1e3 * L * (h / 2.0) / inertia                  # Pa
    return {"deflection_mm": deflection * 1e3, "stress_mpa": stress * 1e-6}


#: Inputs with their units and valid ranges (a plain ``(low, high)`` would do as well).
INPUTS = {
    "P": Input("P", "kN", None, "tip load", low=0.0, high=100.0, low_open=True),
    "L": Input("L", "m", None, "beam length", low=0.1, high=10.0),
    "E": Input("E", "GPa", None, "Young's modulus", low=1.0, high=400.0),
    "b": Input("b", "m", None, "section width", low=0.01, high=1.0),
    "h": Input("h", "m", None, "section height", low=0.01, high=1.0),
}

#: Outputs with units and long names (plain names would do as well).
OUTPUTS = [
    Output("deflection_mm", "mm", "tip deflection", "P L^3 / (3 E I)"),
    Output("stress_mpa", "MPa", "root bending stress", "P L (h/2) / I"),
]

#: The model as an object (what an entry point names).
MODEL = FunctionModel("cantilever", cantilever, INPUTS, OUTPUTS,
                      description="cantilever beam with a tip load (examples/cantilever.py)")


def register():
    """Register the model as ``"cantilever"`` (:func:`workbench.register_model`).

    Returns
    -------
    workbench.models.Model
    """
    import workbench

    return workbench.register_model("cantilever", cantilever, INPUTS, OUTPUTS,
                                    description=MODEL.description)

"""The notebooks in ``notebooks/`` run end to end, and are stored without outputs.

Each notebook is executed in a fresh ``python3`` kernel with nbclient (as ``jupyter nbconvert
--execute`` would); its last cell ``assert``s the notebook's key number (01: eq. 23 = 2239 m/s;
02: the drag coefficient dominates and PCE agrees with Sobol'; 03: a lightly damped phugoid;
04: the best cell of the flight table is tropical at 30-35 km, below Mach 1). The kernel
imports the workbench from this source tree (the repository root is put first on its
``PYTHONPATH``), so the notebooks test the same code as the rest of the suite.
"""

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

from workbench.haor import registry  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
NAMES = ["01_paper_reproduction", "02_sensitivity_sustainable_mach", "03_trajectory_damping",
         "04_flight_table"]
NEEDS_TRAJECTORIES = {"03_trajectory_damping"}


def _read(name):
    return nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)


def test_every_notebook_is_listed():
    assert sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb")) == sorted(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_notebook_is_stored_without_outputs(name):
    nb = _read(name)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, name
    for cell in code:
        assert cell.execution_count is None and cell.outputs == [], (name, cell.source[:60])
    assert any(c.cell_type == "markdown" and "$" in c.source for c in nb.cells), \
        f"{name}: the physics should be explained with equations"
    assert "assert" in code[-1].source, f"{name}: the last cell should assert a key number"


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_notebook_executes(name):
    if name in NEEDS_TRAJECTORIES and "trajectory_damping" not in registry.OUTPUTS:
        pytest.skip("needs the trajectory engine: 'trajectory_damping' is not in "
                    "workbench.haor.registry.OUTPUTS yet")
    nb = _read(name)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    client.execute(env=env)  # raises CellExecutionError (with the traceback) on any error
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors

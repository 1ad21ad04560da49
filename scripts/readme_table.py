"""The README's "Shipped studies" table, produced from the studies' own archives.

    python scripts/readme_table.py              # run every shipped study, print the table
    python scripts/readme_table.py --write      # ... and put it into README.md
    python scripts/readme_table.py --check      # exit 1 if README.md's table is out of date
    python scripts/readme_table.py --archives DIR   # read DIR/<study name>.nc, do not run

Every number in the "what it finds" column is read from an archive written by ``run_study``
(the real pipeline, the shipped study file as it is) and printed at the precision shown;
``tests/test_readme.py`` runs the studies afresh and fails when the README's table differs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- studies-table:start -->", "<!-- studies-table:end -->"


def _st(ds, output, parameter):
    return float(ds.ST.sel(output=output, parameter=parameter))


def _pct(x):
    return f"{100 * x:.0f} %"


def _paper_eq23(ds):
    m = ds.sustainable_mach.values
    return (f"Mach {m.mean():.1f} +- {m.std(ddof=1):.1f}; C_x takes "
            f"{_pct(_st(ds, 'sustainable_mach', 'drag_coefficient'))} of the variance")


def _margins(ds, method_note):
    scale = ds.log10_required_ozone_scale.values
    td = ds.log10_max_thrust_to_drag.values
    out = "log10_required_ozone_scale"
    shares = ", ".join(f"{label} {_pct(_st(ds, out, p))}" for label, p in (
        ("drag", "drag_coefficient"), ("ozone", "ozone_scale"), ("efficiency", "efficiency"),
        ("k", "induced_drag_factor"), ("mass", "mass_kg")))
    grounded = int((ds.sustainable_mach.values == 0).sum())
    return (f"no sample flies ({grounded} of {scale.size} have no level-flight equilibrium); "
            f"it would need "
            f"10^{scale.min():.1f}-10^{scale.max():.1f} x the real ozone, best T/D "
            f"10^{td.min():.1f}-10^{td.max():.1f}; {shares}; C_L,max ~0{method_note(ds)}")


def _sobol_margins(ds):
    return _margins(ds, lambda d: "")


def _pce_margins(ds):
    q2 = float(ds.pce_q2.sel(output="log10_required_ozone_scale"))
    return _margins(ds, lambda d: f"; cross-validated Q2 = {q2:.4f}")


def _atmosphere_choice(ds):
    out = "log10_required_ozone_scale"
    scale = ds[out].values
    shares = ", ".join(f"{label} {_pct(_st(ds, out, p))}" for label, p in (
        ("profile", "atmosphere"), ("drag", "drag_coefficient"), ("efficiency", "efficiency")))
    return (f"over the six AFGL profiles it would need 10^{scale.min():.1f}-10^{scale.max():.1f} "
            f"x the real ozone; ST: {shares}")


def _ramjet_cycle(ds):
    negative = bool((ds.thrust.values < 0).all())
    return (f"net thrust < 0 in {'every' if negative else 'not every'} sample; the inlet "
            f"recovery takes {_pct(_st(ds, 'thrust', 'inlet_recovery'))} of its variance, ozone "
            f"{_st(ds, 'thrust', 'ozone_scale'):.0e}; in T/D the drag coefficient "
            f"{_pct(_st(ds, 'thrust_to_drag', 'drag_coefficient'))}")


def _morris(ds):
    mu = ds.mu_star.sel(output="thrust")
    ranked = [str(p) for p in mu.sortby(mu, ascending=False).parameter.values]
    return (f"mu* of the thrust: {ranked[0]} {float(mu.sel(parameter=ranked[0])):.2f} N, "
            f"{ranked[1]} {float(mu.sel(parameter=ranked[1])):.2f} N; ozone "
            f"{float(mu.sel(parameter='ozone_scale')):.3f} N")


def _viability(ds):
    sel = dict(output="sustainable_mach")
    values = ds.threshold_value.sel(sel).values.tolist()
    p, lo, hi = (ds[v].sel(sel) for v in ("exceedance_probability", "exceedance_low",
                                           "exceedance_high"))
    at = lambda a, t: float(a.isel(threshold=values.index(t)))  # noqa: E731
    return (f"P(Mach > 5) = {100 * at(p, 5.0):.1f} % [{100 * at(lo, 5.0):.1f}, "
            f"{100 * at(hi, 5.0):.1f}] %; P(Mach > 1) = {_pct(at(p, 1.0))} (the paper's "
            f"idealised body); the paper's Fig. 4 with a band")


def _flight_table(ds):
    median = ds.sustainable_mach.median("sample")
    best = median.where(median == median.max(), drop=True)
    atm, alt = str(best.atmosphere.values[0]), float(best.altitude_km.values[0])
    above_one = int((ds.sustainable_mach.values > 1.0).sum())
    return (f"best median Mach {float(median.max()):.2f} ({atm}, {alt:g} km), 95th percentile "
            f"{float(ds.sustainable_mach.quantile(0.95, 'sample').max()):.2f}, with the paper's "
            f"idealised body and C_x down to 0.001; {above_one} samples reach Mach 1")


def _fig3(ds):
    import workbench

    lin = workbench.evaluate(["phugoid_period_s", "phugoid_damping"], preset="paper")
    med = {k: float(np.nanmedian(ds[k].values)) for k in (
        "trajectory_damping", "oscillation_period_s", "min_altitude_km", "max_altitude_km",
        "max_load_factor_g")}
    return (f"a large nonlinear oscillation, not the linear phugoid: median zeta "
            f"{med['trajectory_damping']:.4f}, period {med['oscillation_period_s']:.0f} s, "
            f"{med['min_altitude_km']:.0f}-{med['max_altitude_km']:.0f} km, pull-ups of "
            f"{med['max_load_factor_g']:.0f} g (linear phugoid at the equilibrium: "
            f"{float(lin.phugoid_period_s[0]):.0f} s, zeta {float(lin.phugoid_damping[0]):.1e})")


def _real_ozone_trajectory(ds):
    out = "trajectory_damping"
    return (f"drag decides (ST {_pct(_st(ds, out, 'drag_coefficient'))} of the damping); "
            f"ozone's index {_st(ds, out, 'ozone_scale'):.0e}; Sobol' indices along time")


def _rare_event(ds):
    import json

    from scipy import stats

    x = {str(p): float(ds.design_point.sel(parameter=p)) for p in ds.parameter.values}
    share = {str(p): float(ds.importance_factor.sel(parameter=p)) for p in ds.parameter.values}
    beta_form = json.loads(ds.attrs["reliability_details"])["form_reliability_index"]
    form = stats.norm.logsf(beta_form) / np.log(10)
    return (f"P(the real ozone suffices) = {float(ds.probability):.1e} "
            f"[{float(ds.probability_low):.1e}, {float(ds.probability_high):.1e}] (beta = "
            f"{float(ds.reliability_index):.1f}; FORM alone 10^{form:.1f}); what must be true "
            f"for it to fly: C_D0 = {x['drag_coefficient']:.1g} (median 0.25), efficiency "
            f"{x['efficiency']:.2f}, {x['ozone_scale']:.0f} x the ozone, k = "
            f"{x['induced_drag_factor']:.1g}, {x['mass_kg']:.0f} kg; importance: drag "
            f"{_pct(share['drag_coefficient'])}, ozone {_pct(share['ozone_scale'])}, k "
            f"{_pct(share['induced_drag_factor'])}")


#: (study file, question, finding from its archive), in the README's order.
STUDIES = [
    ("paper_eq23.toml", "how robust is eq. 23 to the paper's own inputs?", _paper_eq23),
    ("sobol_sustainable_mach.toml",
     "which real-data inputs decide how far from flying it is? (the quick-start job)",
     _sobol_margins),
    ("pce_sustainable_mach.toml", "the same with a PCE surrogate (512 runs)", _pce_margins),
    ("sobol_atmosphere_choice.toml", "does the choice of atmosphere profile matter?",
     _atmosphere_choice),
    ("sobol_ramjet_cycle.toml", "real ramjet cycle: ozone or inlet?", _ramjet_cycle),
    ("morris_screening.toml", "which ramjet-cycle inputs matter at all?", _morris),
    ("montecarlo_viability.toml", "P(Mach > 5) from the paper's assumptions to real ones",
     _viability),
    ("flight_table.toml", "where and when on the globe does it do best?", _flight_table),
    ("trajectory_paper_fig3.toml", "the paper's Fig. 3 trajectory: what is the wave?", _fig3),
    ("trajectory_real_ozone.toml", "the same vehicle in the real atmosphere",
     _real_ozone_trajectory),
    ("viability_rare_event.toml",
     "how likely is level flight under realistic priors, and what must be true for it?",
     _rare_event),
]


def run_studies(folder: Path) -> dict[str, Path]:
    """Run every shipped study into ``folder``; {study file: archive path}."""
    import workbench

    paths = {}
    for name, _q, _f in STUDIES:
        study = workbench.load_study(ROOT / "studies" / name)
        paths[name] = Path(folder) / f"{study.name}.nc"
        workbench.run_study(study, output=paths[name], overwrite=True)  # regenerated
    return paths


def archives_in(folder: Path) -> dict[str, Path]:
    """{study file: DIR/<study name>.nc} for archives that already exist."""
    import workbench

    return {name: Path(folder) / f"{workbench.load_study(ROOT / 'studies' / name).name}.nc"
            for name, _q, _f in STUDIES}


def table(paths: dict[str, Path]) -> str:
    """The markdown table, every finding read from its archive."""
    import workbench

    rows = ["| study | question | what it finds (`haor run` then `haor show`) |",
            "|---|---|---|"]
    for name, question, finding in STUDIES:
        ds = workbench.open_archive(paths[name])
        try:
            rows.append(f"| `{name}` | {question} | {finding(ds)} |")
        finally:
            ds.close()
    return "\n".join(rows)


def replace_block(text: str, block: str) -> str:
    """``text`` with the part between the table markers replaced by ``block``."""
    head, rest = text.split(START, 1)
    _old, tail = rest.split(END, 1)
    return f"{head}{START}\n{block}\n{END}{tail}"


def current_block(text: str) -> str:
    """The table between the markers of the README ``text``."""
    return text.split(START, 1)[1].split(END, 1)[0].strip("\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--archives", type=Path, help="read existing archives from here")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--write", action="store_true", help="update README.md")
    mode.add_argument("--check", action="store_true", help="exit 1 if README.md differs")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="haor-readme-") as tmp:
        paths = archives_in(args.archives) if args.archives else run_studies(Path(tmp))
        block = table(paths)
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    if args.check:
        if current_block(text) != block:
            print("README.md's studies table is out of date; run "
                  "`python scripts/readme_table.py --write`", file=sys.stderr)
            return 1
        return 0
    if args.write:
        readme.write_text(replace_block(text, block), encoding="utf-8")
    print(block)
    return 0


if __name__ == "__main__":
    sys.exit(main())

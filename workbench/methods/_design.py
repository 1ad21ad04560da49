"""The :class:`Design` carried from a sampler to its analyser, and shared helpers.

The design travels with the samples, so an analyser can never be handed outputs in an
order or a layout that the sampler did not produce (SALib issues #172 and #397).
"""

from __future__ import annotations

import copy
import functools
import json
import numbers
import warnings
import zlib
from dataclasses import dataclass
from typing import Annotated, Any, Callable, Mapping

import numpy as np
import xarray as xr
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .distributions import Problem, unknown_name_message

__all__ = ["Design"]


class Design:
    """A sampled experimental design, fully determined by ``(problem, n, seed, options)``.

    A design holds its rows (read-only ``unit`` and ``values`` arrays) or generates any
    block of rows on demand (:meth:`generated`), bit for bit the same whatever the blocks.

    Parameters
    ----------
    method : str
        Name of the method that made it.
    problem : Problem
        The uncertain inputs.
    unit, values : numpy.ndarray, shape (n_samples, d)
        Points in the unit cube (quantiles of the inputs) and ``problem.transform(unit)``.
    seed, n : int
        Seed of the sampler and the user's N (its meaning is the method's).
    options : dict
        Resolved method options (defaults filled in).
    group : numpy.ndarray of int, shape (n_samples,)
        Group of every row for ``on_failure="drop"`` (default: the row itself).
    """

    def __init__(self, method: str, problem: Problem, unit=None, values=None, seed: int = 0,
                 n: int = 0, options: Mapping | None = None, group=None, generator=None,
                 n_samples: int = 0, group_size: int = 1) -> None:
        self.method, self.problem, self.seed, self.n = method, problem, seed, n
        self.options = dict(options or {})
        self._generator, self._group_size = generator, int(group_size)
        if generator is not None:  # rows generated on demand (:meth:`generated`)
            self._unit = self._values = self._group = None
            self._n_samples = int(n_samples)
            return
        unit = np.asarray(unit, dtype=float).view()
        values = np.asarray(values, dtype=float).view()
        d = problem.num_vars
        if unit.ndim != 2 or unit.shape[1] != d or values.shape != unit.shape:
            raise ValueError(f"design arrays must have shape (n_samples, {d}); got unit "
                             f"{unit.shape}, values {values.shape}")
        group = np.arange(unit.shape[0]) if group is None else np.asarray(group, dtype=np.int64).view()
        if group.shape != (unit.shape[0],):
            raise ValueError(f"group must have shape ({unit.shape[0]},); got {group.shape}")
        for arr in (unit, values, group):
            arr.setflags(write=False)
        self._unit, self._values, self._group = unit, values, group
        self._n_samples = int(unit.shape[0])

    @classmethod
    def generated(cls, method: str, problem: Problem, generator: Callable[[int, int], np.ndarray], *,
                  n_samples: int, seed: int, n: int, options: Mapping, group_size: int = 1) -> "Design":
        """A design of ``n_samples`` rows generated block by block.

        ``generator(start, stop)`` gives the unit-cube rows ``start .. stop - 1`` (picklable,
        the same rows whatever the blocks); row ``i`` is in failure group
        ``i // group_size``; the other arguments as for :class:`Design`.
        """
        return cls(method, problem, seed=seed, n=n, options=options, generator=generator,
                   n_samples=n_samples, group_size=group_size)

    def __reduce__(self):  # through the constructor: read-only arrays again, generators lazy
        return (Design, (self.method, self.problem, self._unit, self._values, self.seed, self.n,
                         self.options, self._group, self._generator, self._n_samples,
                         self._group_size))

    @property
    def generated_rows(self) -> bool:
        """bool: whether the rows are generated on demand instead of held."""
        return self._generator is not None

    @property
    def n_samples(self) -> int:
        """int: number of model evaluations (rows)."""
        return self._n_samples

    def unit_rows(self, start: int, stop: int) -> np.ndarray:
        """Unit-cube points of rows ``start .. stop - 1``, shape ``(stop - start, d)``."""
        start, stop = max(0, int(start)), min(self._n_samples, int(stop))
        if self._generator is None:
            return self._unit[start:stop]
        return _read_only(np.asarray(self._generator(start, stop), dtype=float))

    def value_rows(self, start: int, stop: int) -> np.ndarray:
        """Input values of rows ``start .. stop - 1``, ``problem.transform(unit_rows(...))``."""
        start, stop = max(0, int(start)), min(self._n_samples, int(stop))
        if self._generator is None:
            return self._values[start:stop]
        if self.problem.dependence is None and hasattr(self._generator, "value_rows"):
            # a generator whose rows repeat points maps each point once (SaltelliRows)
            return _read_only(self._generator.value_rows(self.problem.transform, start, stop))
        return _read_only(self.problem.transform(self.unit_rows(start, stop)))

    @property
    def unit(self) -> np.ndarray:
        """numpy.ndarray (n_samples, d): all unit-cube points (built on each access if generated)."""
        return self._unit if self._generator is None else self.unit_rows(0, self._n_samples)

    @property
    def values(self) -> np.ndarray:
        """numpy.ndarray (n_samples, d): all input values (built on each access if generated)."""
        return self._values if self._generator is None else self.value_rows(0, self._n_samples)

    @property
    def group(self) -> np.ndarray:
        """numpy.ndarray of int (n_samples,): the failure group of every row."""
        if self._generator is None:
            return self._group
        return _read_only(np.arange(self._n_samples, dtype=np.int64) // self._group_size)

    @property
    def names(self) -> tuple[str, ...]:
        """tuple of str: parameter names (columns)."""
        return self.problem.names

    def prefix(self, n_rows: int, n: int) -> "Design":
        """Return the design of the first ``n_rows`` rows (whole groups), whose N is ``n``."""
        if self._generator is not None:
            return Design.generated(self.method, self.problem, self._generator,
                                    n_samples=n_rows, seed=self.seed, n=n,
                                    options=self.options, group_size=self._group_size)
        return Design(self.method, self.problem, self._unit[:n_rows], self._values[:n_rows],
                      self.seed, n, self.options, self._group[:n_rows])

    def inputs(self) -> dict[str, np.ndarray]:
        """Return the input values as ``{name: array (n_samples,)}`` for ``model(**inputs)``."""
        values = self.values  # built once (a generated design builds it on each access)
        return {name: values[:, j] for j, name in enumerate(self.problem.names)}

    def attrs(self) -> dict[str, Any]:
        """Return flat, NetCDF-safe metadata of the design: ``method``, ``N``, ``seed``,
        ``num_vars``, ``n_samples``, ``parameters`` (comma-separated), ``distribution_<name>``
        and every resolved option (:func:`netcdf_attr`)."""
        out: dict[str, Any] = dict(method=self.method, N=int(self.n), seed=int(self.seed),
                                   num_vars=int(self.problem.num_vars), n_samples=self.n_samples,
                                   parameters=",".join(self.problem.names))
        out.update({f"distribution_{p.name}": str(p) for p in self.problem.parameters})
        out.update(self.problem.attrs())
        out.update({key: netcdf_attr(value) for key, value in self.options.items()})
        return out


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def netcdf_attr(value: Any) -> Any:
    """Return ``value`` in a form NetCDF attributes accept: booleans as 0/1, ``None`` as
    ``"none"``, lists as float arrays, mappings as JSON strings."""
    if value is None:
        return "none"
    if isinstance(value, (bool, np.bool_, numbers.Integral)):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return json.dumps({str(k): v for k, v in value.items()}, sort_keys=True,
                          default=lambda v: v.tolist())
    if isinstance(value, (list, tuple, np.ndarray)):
        return np.asarray(value, dtype=float)
    return str(value)


def check_problem(problem: object) -> Problem:
    """Return ``problem`` if it is a :class:`Problem`, else raise ``TypeError``."""
    if not isinstance(problem, Problem):
        raise TypeError(f"problem must be a workbench.methods.Problem, got {type(problem).__name__}")
    return problem


def check_int(name: str, value: object, minimum: int, method: str) -> int:
    """Return ``value`` as an ``int >= minimum`` or raise ``ValueError``."""
    integral = isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
    if not (integral or isinstance(value, float) and value.is_integer()):
        raise ValueError(f"{method}: {name} must be an integer, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{method}: {name} must be >= {minimum}, got {value}")
    return value


def check_seed(seed: object, method: str) -> int:
    """Return ``seed`` as a non-negative ``int`` or raise ``ValueError``."""
    return check_int("seed", seed, 0, method)


#: A finite float and probabilities, shared by the method options.
Finite = Annotated[float, Field(allow_inf_nan=False)]
ConfLevel = Annotated[Finite, Field(gt=0, lt=1)]
Resamples = Annotated[int, Field(ge=2)]


class MethodOptions(BaseModel):
    """Base of every method's options (one pydantic model per method): validated strictly
    by the study schema, leniently by :func:`resolve_options` (numpy numbers are fine)."""

    model_config = ConfigDict(extra="forbid")

    @classmethod
    def defaults(cls) -> dict[str, object]:
        """Return ``{option: default}`` in declaration order (the method's ``OPTIONS``)."""
        return {name: field.default for name, field in cls.model_fields.items()}


def resolve_options(method: str, options_cls: type[MethodOptions],
                    options: Mapping[str, object]) -> dict:
    """Return ``options`` validated by ``options_cls`` with the defaults filled in, in
    declaration order; ``ValueError`` naming ``method`` and the option (an unknown one: with
    the nearest valid name)."""
    defaults = options_cls.defaults()
    unknown = [k for k in options if k not in defaults]
    if unknown:
        raise ValueError(f"{method}: {unknown_name_message('option', unknown[0], defaults)}")
    try:
        key = (method, options_cls, json.dumps({**defaults, **options}, sort_keys=True,
                                                default=repr))
    except (TypeError, ValueError):  # not JSON-able keys: validate, uncached
        key = None
    if key is not None and key in _RESOLVED:  # validated once (the study's boundary)
        return copy.deepcopy(_RESOLVED[key])
    try:
        resolved = options_cls.model_validate(dict(options)).model_dump()
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(k) for k in err["loc"])
        message = (err.get("ctx") or {}).get("message", err["msg"])
        raise ValueError(f"{method}: {where}: {message} (got {err.get('input')!r})") from None
    if key is not None:
        if len(_RESOLVED) >= 256:
            _RESOLVED.pop(next(iter(_RESOLVED)))
        _RESOLVED[key] = copy.deepcopy(resolved)
    return resolved


#: Options already validated, by (method, options model, the options as canonical JSON):
#: what a study's validation resolved is not validated again by the sampler, the cost
#: estimate or the analysis (scikit-learn's ``_fit_context`` does the same with a flag).
_RESOLVED: dict = {}


def sobol_points_arguments(method: str, options_cls, problem, n, seed, options, what: str):
    """Return ``(problem, resolved options, n, seed)`` of a sampler of scrambled Sobol'
    points, checked, warning when ``n`` is not a power of 2 (``what`` names N)."""
    problem = check_problem(problem)
    o = resolve_options(method, options_cls, options)
    n = check_int("N", n, 2, method)
    seed = check_seed(seed, method)
    warn_not_power_of_two(method, n, what)
    return problem, o, n, seed


def check_design(design: object, method: str) -> Design:
    """Return ``design`` if it was made by ``method``'s sampler, else raise."""
    if not isinstance(design, Design):
        raise TypeError(f"{method}.analyse needs the Design returned by {method}.sample, "
                        f"got {type(design).__name__}")
    if design.method != method:
        raise ValueError(f"{method}.analyse was given a {design.method!r} design; analyse it with "
                         f"workbench.methods.{design.method}.analyse")
    return design


def derived_seed(seed: int, tag: str) -> int:
    """Return a seed derived from ``(seed, tag)``, never 0 (SALib reads 0 as "no seed")."""
    state = np.random.SeedSequence([int(seed), zlib.crc32(tag.encode())]).generate_state(1)[0]
    return int(state) | 1


def warn_not_power_of_two(method: str, n: int, what: str) -> None:
    """Warn when a Sobol'-sequence size is not a power of 2."""
    if n & (n - 1):
        lo = 1 << (n.bit_length() - 1)
        warnings.warn(f"{method}: N={n} {what} is not a power of 2; scrambled Sobol' points keep "
                      f"their balance (and convergence rate) only for N = 2^k, e.g. N={lo} or "
                      f"N={2 * lo}", UserWarning, stacklevel=3)


SOBOL_BITS = 30  # scipy.stats.qmc.Sobol's default: points are integers / 2^30

#: Dimensions of the shipped direction numbers: a Saltelli design of up to 1023 inputs
#: (2d columns; the study schema's limit is 1000 inputs).
SHIPPED_DIMENSIONS = 2048
_TABLE_BITS = 10  # gray(k) is looked up 10 bits at a time (three tables of 1024 rows)


@functools.lru_cache(maxsize=8)
def _direction_numbers(d: int) -> np.ndarray | None:
    """Return the Sobol' direction numbers ``v[j, b]`` (dimension j, bit b, scaled to
    ``SOBOL_BITS`` bits), or None when the data are not found.

    The primitive polynomials and initial numbers are Joe & Kuo's D(6) set
    (``new-joe-kuo-6.21201``; S. Joe and F. Y. Kuo, SIAM J. Sci. Comput. 30, 2635, 2008), for
    the first :data:`SHIPPED_DIMENSIONS` dimensions, shipped with the workbench
    (``sobol_direction_numbers.npz``, the table scipy's ``qmc.Sobol`` uses; beyond them
    scipy's engine is called). The remaining numbers follow Bratley & Fox's recurrence (ACM
    TOMS 14, 88, 1988, Sec. 2): ``m_k = 2 a_1 m_{k-1} ^ 4 a_2 m_{k-2} ^ ... ^ 2^s m_{k-s} ^
    m_{k-s}``, then ``v[j, b] = m_b 2^(bits-1-b)``."""
    if d > SHIPPED_DIMENSIONS:
        return None
    from pathlib import Path

    with np.load(Path(__file__).with_name("sobol_direction_numbers.npz")) as data:
        poly, vinit = data["poly"][:d].astype(np.int64), data["vinit"][:d].astype(np.int64)
    if len(poly) < d:
        return None
    v = np.zeros((d, SOBOL_BITS), np.int64)
    v[0] = 1
    for j in range(1, d):
        s = int(poly[j]).bit_length() - 1
        v[j, :s] = vinit[j, :s]
        for b in range(s, SOBOL_BITS):
            m = v[j, b - s] ^ (v[j, b - s] << s)
            for k in range(1, s):
                if (poly[j] >> (s - k)) & 1:
                    m ^= v[j, b - k] << k
            v[j, b] = m
    v <<= np.arange(SOBOL_BITS - 1, -1, -1)
    v.flags.writeable = False  # cached: shared by every call
    return v


def _scrambled(v: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Return Matousek's linear matrix scramble and digital shift of the direction numbers
    ``v`` (LMS + shift; J. Matousek, J. Complexity 14, 527, 1998).

    Bit q (from the most significant) of a scrambled number is ``sum_r L[q, r] v_r mod 2``
    with L a random unit lower-triangular bit matrix per dimension; the shift is a random
    integer XOR-ed into every point. The random bits are drawn in scipy's order (the shift's
    ``d x bits``, then the ``d x bits x bits`` matrices), so the points equal
    ``scipy.stats.qmc.Sobol(d, scramble=True, rng=rng)``'s."""
    d, bits = v.shape
    shift = rng.integers(2, size=(d, bits), dtype=np.uint32).astype(np.int64) @ (
        np.int64(1) << np.arange(bits))
    lower = np.tril(rng.integers(2, size=(d, bits, bits), dtype=np.uint32)).astype(np.int64)
    lower[:, np.arange(bits), np.arange(bits)] = 1
    msb_first = np.arange(bits - 1, -1, -1)
    v_bits = (v[:, :, None] >> msb_first) & 1                      # (dim, column, bit q)
    new_bits = np.einsum("dqr,dcr->dcq", lower, v_bits) & 1
    return (new_bits << msb_first).sum(axis=2), shift


def sobol_unit_points(d: int, n: int, seed: int, start: int = 0) -> np.ndarray:
    """Return points ``start .. start + n - 1`` of the scrambled Sobol' sequence of
    ``scipy.stats.qmc.Sobol(d, scramble=True, seed=seed)``, bit for bit.

    Point k is ``(shift ^ XOR of the scrambled v[:, b] over the bits b of gray(k)) / 2^30``
    with ``gray(k) = k ^ (k >> 1)`` (Antonov & Saleev's Gray-code order, the order scipy
    draws them in), so any block is computed at once: three tables of the XORs over 10 bits
    of gray(k) each, three gathers. Computed with numpy, without importing
    ``scipy.stats``; scipy's own engine is used if its data file is missing.
    ``tests/test_methods.py`` compares the two."""
    if start + n > 2 ** SOBOL_BITS:
        raise ValueError(f"at most 2**{SOBOL_BITS} distinct Sobol' points can be generated; "
                         f"points {start} to {start + n - 1} were asked for")
    scrambled = _xor_tables(d, seed) if d else None
    if scrambled is None:               # scipy's engine (and its error for d > 21201)
        from scipy.stats import qmc

        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*balance properties of Sobol.*")
            engine = qmc.Sobol(d, scramble=True, seed=seed)
            if start:
                engine.fast_forward(start)
            return engine.random(n)
    tables, shift = scrambled
    gray = np.arange(start, start + n, dtype=np.int64)
    gray ^= gray >> 1
    points = np.broadcast_to(shift, (n, d)).copy()
    for b, table in zip(range(0, SOBOL_BITS, _TABLE_BITS), tables):
        points ^= table[(gray >> b) & ((1 << _TABLE_BITS) - 1)]
    return points * (1.0 / 2 ** SOBOL_BITS)


@functools.lru_cache(maxsize=64)
def _xor_tables(d: int, seed: int) -> tuple[tuple[np.ndarray, ...], np.ndarray] | None:
    """The scrambled sequence of ``(d, seed)`` as XOR tables: for each group of
    ``_TABLE_BITS`` bits of gray(k), ``t[g] = XOR of the scrambled v[:, b]`` over the set
    bits b of g, built by doubling (``t[2^b + g] = t[g] ^ v[:, b]``); and the shift. None
    without the direction numbers."""
    v = _direction_numbers(d)
    if v is None:
        return None
    sv, shift = _scrambled(v, np.random.default_rng(seed))
    tables = []
    for b in range(0, SOBOL_BITS, _TABLE_BITS):
        table = np.zeros((1, d), np.uint32)
        for column in sv[:, b:b + _TABLE_BITS].T.astype(np.uint32):
            table = np.concatenate([table, table ^ column])
        table.flags.writeable = False
        tables.append(table)
    return tuple(tables), shift.astype(np.uint32)


@dataclass(frozen=True)
class SobolRows:
    """Rows of a scrambled Sobol' sequence, generated by block (a :meth:`Design.generated` source)."""

    d: int
    seed: int

    def __call__(self, start: int, stop: int) -> np.ndarray:
        return sobol_unit_points(self.d, stop - start, self.seed, start)


INDEX = "1"
AS_OUTPUT = "as output"


def base_dataset(design: Design, output_names: list[str]) -> xr.Dataset:
    """Return an empty result Dataset with the ``output`` and ``parameter`` coordinates."""
    names = np.array(design.problem.names, dtype=object)
    ds = xr.Dataset(coords={"output": ("output", np.array(output_names, dtype=object)),
                            "parameter": ("parameter", names)})
    ds["output"].attrs.update(long_name="model output")
    ds["parameter"].attrs.update(long_name="uncertain input parameter")
    ds.attrs.update(design.attrs())
    return ds


def put(ds: xr.Dataset, name: str, dims: tuple[str, ...], data: Any, units: str, long_name: str,
        **attrs: Any) -> None:
    """Add a variable with its ``units`` and ``long_name`` attributes."""
    ds[name] = (dims, np.asarray(data))
    ds[name].attrs.update(units=units, long_name=long_name, **attrs)


def normal_quantile(conf_level: float) -> float:
    """Return :math:`z = \\Phi^{-1}(1/2 + \\gamma/2)` for the confidence level :math:`\\gamma`
    (``scipy.special.ndtri``, the kernel of ``scipy.stats.norm.ppf``)."""
    from scipy.special import ndtri

    return float(ndtri(0.5 + conf_level / 2.0))


def is_constant(y: np.ndarray) -> bool:
    """True when ``y`` has (numerically) zero spread."""
    return y.size == 0 or bool(np.ptp(y) <= 1e-13 * float(np.max(np.abs(y))))


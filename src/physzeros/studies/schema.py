r"""Sweep studies: a small TOML file, parsed and checked once into a frozen :class:`Study`.

A study names a base system, the parameters to vary and how deep to go for
each configuration. :mod:`physzeros.studies.sweep` runs it; this module only reads and
validates, and generates the parameter values of any range of configurations
(deterministically, independent of how the run is chunked).

Reading a study is two steps: :func:`parse_study` (text -> :class:`ParsedStudy`)
is pure: it reads no file and runs no MuJoCo, and checks the syntax, the keys,
the types and the ranges; :func:`resolve_study` (-> :class:`Study`) ties the
names to the base: it compiles an MJCF base, finds the bodies, tendons and
joints a study varies, and checks the ranges against what they set.
:func:`load_study` is both, from a file.

The file format
---------------
::

    name = "close-modes"          # optional, for people
    depth = "analytic"            # "analytic" (linearise + classify) or "validate" (simulate, identify, compare)
    chunk_size = 65536            # optional: configurations per chunk file

    [base]                        # a generated chain (physzeros.algebra.chain.ChainSpec) ...
    masses = [1.0, 50.0, 1.0]     # kg
    k12 = 100.0                   # N/m
    k23 = 100.0
    k13 = 0.0                     # optional
    b = [1.0, 0.0, 0.0]           # actuator weights
    c = [0.0, 0.0, 1.0]           # sensor weights
    timestep = 1e-3               # s, optional (used by "validate")
    integrator = "RK4"            # optional
    # ... or an MJCF file, relative to this file:
    # mjcf = "../../models/close_modes_cnmp_quartet.xml"
    # actuator = "drive"          # optional: needed when the model has several
    # sensor = "pickup"

    [vary]
    combine = "grid"              # "grid" (full product, first parameter slowest) or "zip"
    c1 = { linspace = [-1.0, 1.0, 201] }   # start, stop, number of values
    m2 = { logspace = [1.0, 1000.0, 200] } # geometric: end VALUES (numpy.geomspace), not exponents
    k13 = { values = [0.0, 10.0] }         # an explicit list (a bare list means the same)

    # seeded random samples instead of a grid (all parameters random):
    # [vary]
    # count = 100000
    # seed = 7
    # m2 = { loguniform = [1.0, 1000.0] }
    # c1 = { uniform = [-1.0, 1.0] }

    [validate]                    # optional, for depth = "validate"
    input = "pulse"               # physzeros.physics.signals.INPUT_KINDS
    periods = 2.0                 # record length, periods of the slowest flexible mode (default 2)
    seed = 0                      # configuration i uses seed + i for a random input

Parameters of a chain base: ``m1 m2 m3`` (kg), ``k12 k23 k13`` (N/m), ``b1 b2
b3`` and ``c1 c2 c3`` (actuator and sensor weights). Of an MJCF base: a body's
name (its mass, kg), a tendon's or a joint's name (its stiffness); a name that
is several of these is qualified as ``"body:NAME"``, ``"tendon:NAME"`` or
``"joint:NAME"``.

Damping
-------
A chain base may be damped, in the base or varied (:data:`DAMPING_PARAMETERS`),
in one of two ways, never both:

- ``rayleigh_a`` (1/s) and ``rayleigh_b`` (s): :math:`C = a M + b K` with the
  given a and b (MuJoCo's joint damping :math:`a m_i` plus spring-tendon damping
  :math:`b k`);
- ``zeta``: stiffness-proportional damping, :math:`a = 0`,
  :math:`b = 2\zeta/\omega_1` with :math:`\omega_1` the configuration's first
  flexible (smallest nonzero) undamped frequency, so that the first flexible
  mode has damping ratio exactly zeta and mode i has
  :math:`\zeta\,\omega_i/\omega_1`.

An MJCF base varies a joint's or a tendon's damping (``dof_damping`` of a
hinge or slide joint's dof, ``tendon_damping``; N s/m or N m s/rad) as
``NAME.damping``, qualified as ``"joint:NAME.damping"`` or
``"tendon:NAME.damping"`` when the name is both (TOML: a bare ``j2.damping =
{...}`` is a dotted key, read the same way; a qualified one is quoted). A
damped study's depth "analytic" adds the damped columns (:mod:`physzeros.studies.analytic`);
its depth "validate" simulates, identifies damped and compares with the damped analysis
(:mod:`physzeros.studies.validation_damped`).

Every mistake raises :class:`~physzeros.errors.StudyError` with one line that
names the file, the line and the key (``tomllib`` reports no line numbers for
keys, so the line is found by scanning the text).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from physzeros.algebra.chain import ChainSpec
from physzeros.algebra.integrators import SIMULATED
from physzeros.errors import InputError, ModelError, StudyError
from physzeros.physics.signals import DEFAULT_INPUT, INPUT_KINDS, VALIDATION_PERIODS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "DEPTHS",
    "COMBINES",
    "RANGE_KINDS",
    "CHAIN_PARAMETERS",
    "DAMPING_PARAMETERS",
    "DEFAULT_CHUNK_SIZE",
    "SAMPLE_BLOCK",
    "FORMAT_VERSION",
    "MAX_CONFIGS",
    "PHYSICAL_RANGE",
    "Parameter",
    "RangeSpec",
    "ChainBase",
    "MjcfSource",
    "MjcfBase",
    "ValidateOptions",
    "ParsedStudy",
    "Study",
    "load_study",
    "parse_study",
    "resolve_study",
]

#: How deep a study goes per configuration.
DEPTHS = ("analytic", "validate")
#: How the parameters combine into configurations.
COMBINES = ("grid", "zip", "random")
#: Ways to give a parameter's values (the first three are grids, the last two random).
RANGE_KINDS = ("linspace", "logspace", "values", "uniform", "loguniform")
_GRID_KINDS = ("linspace", "logspace", "values")
_RANDOM_KINDS = ("uniform", "loguniform")
#: Parameters of a chain base: name -> (ChainSpec field, index or None).
CHAIN_PARAMETERS = {
    "m1": ("masses", 0),
    "m2": ("masses", 1),
    "m3": ("masses", 2),
    "k12": ("k12", None),
    "k23": ("k23", None),
    "k13": ("k13", None),
    "b1": ("b", 0),
    "b2": ("b", 1),
    "b3": ("b", 2),
    "c1": ("c", 0),
    "c2": ("c", 1),
    "c3": ("c", 2),
    "rayleigh_a": ("rayleigh_a", None),
    "rayleigh_b": ("rayleigh_b", None),
    "zeta": ("zeta", None),
}
#: The damping parameters of a chain base (also base keys), with their units.
DAMPING_PARAMETERS = {"rayleigh_a": "1/s", "rayleigh_b": "s", "zeta": ""}
#: What an MJCF damping parameter sets, by the kind of the named element.
_MJCF_DAMPING = {"joint": "dof_damping", "tendon": "tendon_damping"}
#: Default configurations per chunk file, by depth: big chunks amortise the
#: per-file cost of the vectorised path; small ones keep a validate run's
#: progress and resume fine-grained.
DEFAULT_CHUNK_SIZE = {"analytic": 65536, "validate": 64}
#: Random samples are drawn in blocks of this many configurations, each block
#: from its own seeded stream, so a configuration's values depend on its seed
#: and its index only, never on the chunk size.
SAMPLE_BLOCK = 65536
#: Bumped whenever the meaning of a study or of its results changes; part of the hash.
FORMAT_VERSION = 2

_TOP_KEYS = ("name", "depth", "chunk_size", "base", "vary", "validate")
_CHAIN_KEYS = ("masses", "k12", "k23", "k13", "b", "c", "timestep", "integrator", "name", "rayleigh_a", "rayleigh_b",
               "zeta")
_MJCF_KEYS = ("mjcf", "actuator", "sensor")
_VARY_KEYS = ("combine", "count", "seed")
_VALIDATE_KEYS = ("input", "periods", "seed")
_MJCF_KINDS = ("body", "tendon", "joint")


# --------------------------------------------------------------------------- lines
class _Source:
    """The study text and a way to find the line of a key in it."""

    _HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")

    def __init__(self, text: str, name: str):
        self.name = name
        self.lines = text.splitlines()
        self.tables: list[str] = []  # the table each line is in
        current = ""
        for line in self.lines:
            m = self._HEADER.match(line)
            if m:
                current = ".".join(_unquote(p) for p in _split_dotted(m.group(1)))
            self.tables.append(current)

    def line_of(self, table: str, key: str | None = None) -> int | None:
        """1-based line of ``key`` in ``table`` (or of the table's header when key is None)."""
        want_header = f"{table}.{key}" if (key is not None and table) else (key if key is not None else table)
        key_re = None
        if key is not None:
            k = re.escape(key)
            key_re = re.compile(rf"^\s*(?:{k}|\"{k}\"|'{k}')\s*[=.]")
        for i, line in enumerate(self.lines):
            m = self._HEADER.match(line)
            if m and ".".join(_unquote(p) for p in _split_dotted(m.group(1))) == want_header:
                return i + 1
            if key_re is not None and self.tables[i] == table and not m and key_re.search(line):
                return i + 1
        if key is not None and table:  # a dotted key at an outer level: vary.m2 = ...
            dotted = re.compile(rf"^\s*{re.escape(table)}\s*\.\s*(?:{re.escape(key)}|\"{re.escape(key)}\")\s*[=.]")
            for i, line in enumerate(self.lines):
                if dotted.search(line):
                    return i + 1
            return self.line_of("", table) if "." not in table else None
        return None

    def error(self, message: str, table: str = "", key: str | None = None) -> StudyError:
        line = self.line_of(table, key) if (table or key) else None
        where = f"{self.name}:{line}" if line else self.name
        what = ".".join(p for p in (table, key) if p)
        return StudyError(f"{where}: {what}: {message}" if what else f"{where}: {message}")


def _split_dotted(s: str) -> list[str]:
    parts, cur, quote = [], "", None
    for ch in s:
        if quote:
            cur += ch
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
            cur += ch
        elif ch == ".":
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    parts.append(cur.strip())
    return parts


def _unquote(s: str) -> str:
    return s[1:-1] if len(s) >= 2 and s[0] == s[-1] and s[0] in "\"'" else s


# --------------------------------------------------------------------------- the types
@dataclass(frozen=True)
class Parameter:
    """One varied parameter.

    Attributes
    ----------
    name : str
        As written in the study (the column name in the results).
    kind : str
        One of :data:`RANGE_KINDS`.
    args : tuple of float
        ``(start, stop, num)`` for linspace/logspace, the values for "values",
        ``(low, high)`` for uniform/loguniform.
    target : str
        What it sets: a ChainSpec field ("masses", "k12", "k23", "k13", "b", "c")
        or an MjModel field ("body_mass", "tendon_stiffness", "jnt_stiffness").
    index : int
        Index into that field (mass/weight index, body/tendon/joint id); -1 for a scalar field.
    unit : str
        "kg", "N/m", "N m/rad" or "" (weights).
    """

    name: str
    kind: str
    args: tuple[float, ...]
    target: str
    index: int
    unit: str

    @property
    def is_random(self) -> bool:
        return self.kind in _RANDOM_KINDS

    @property
    def size(self) -> int:
        """Number of grid values (exact, nothing allocated); 0 for a random parameter."""
        if self.kind in ("linspace", "logspace"):
            return int(self.args[2])
        return len(self.args) if self.kind == "values" else 0

    def grid_values(self) -> np.ndarray:
        """The values of a grid parameter, in order; read-only float64."""
        if self.kind == "linspace":
            v = np.linspace(self.args[0], self.args[1], int(self.args[2]))
        elif self.kind == "logspace":
            v = np.geomspace(self.args[0], self.args[1], int(self.args[2]))
        elif self.kind == "values":
            v = np.array(self.args, dtype=float)
        else:
            raise InputError(f"parameter {self.name!r} is random ({self.kind}): it has no grid values")
        v.flags.writeable = False
        return v

    def bounds(self) -> tuple[float, float]:
        """Smallest and largest value the parameter can take."""
        if self.is_random or self.kind in ("linspace", "logspace"):
            a, b = float(self.args[0]), float(self.args[1])
            return min(a, b), max(a, b)
        v = self.grid_values()
        return float(v.min()), float(v.max())

    def sample(self, seed: int, start: int, stop: int) -> np.ndarray:
        """Random values of configurations ``start .. stop-1`` (uniform / loguniform)."""
        out = np.empty(stop - start)
        lo, hi = self.args
        key = zlib.crc32(self.name.encode())
        b0, b1 = start // SAMPLE_BLOCK, (stop - 1) // SAMPLE_BLOCK if stop > start else -1
        pos = 0
        for block in range(b0, b1 + 1):
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key, block)))
            u = rng.random(SAMPLE_BLOCK)
            a = max(start, block * SAMPLE_BLOCK) - block * SAMPLE_BLOCK
            b = min(stop, (block + 1) * SAMPLE_BLOCK) - block * SAMPLE_BLOCK
            out[pos : pos + b - a] = u[a:b]
            pos += b - a
        if self.kind == "uniform":
            return lo + (hi - lo) * out
        return np.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * out)

    def canonical(self) -> dict:
        return {"name": self.name, "kind": self.kind, "args": [repr(float(a)) for a in self.args]}


@dataclass(frozen=True)
class ChainBase:
    """A generated chain as the base: every configuration is this spec with parameters replaced.

    Attributes
    ----------
    spec : ChainSpec
    rayleigh_a : float, 1/s
        Mass-proportional damping coefficient (0: none).
    rayleigh_b : float, s
        Stiffness-proportional damping coefficient (0: none).
    zeta : float or None
        Damping ratio of the first flexible mode under stiffness-proportional
        damping (module docstring, "Damping"); None when not given.
    """

    spec: ChainSpec
    rayleigh_a: float = 0.0
    rayleigh_b: float = 0.0
    zeta: float | None = None

    @property
    def damped(self) -> bool:
        """The base itself has damping (a, b or zeta nonzero)."""
        return bool(self.rayleigh_a or self.rayleigh_b or self.zeta)

    def canonical(self) -> dict:
        s = self.spec
        damping = {k: repr(float(v)) for k, v in (("rayleigh_a", self.rayleigh_a), ("rayleigh_b", self.rayleigh_b),
                                                   ("zeta", self.zeta)) if v}
        # an undamped base keeps the canonical form (and so the hash) it had before damping existed
        return {**({"damping": damping} if damping else {}),
            "kind": "chain",
            "masses": [repr(x) for x in s.masses],
            "k12": repr(s.k12),
            "k23": repr(s.k23),
            "k13": repr(s.k13),
            "b": [repr(x) for x in s.b],
            "c": [repr(x) for x in s.c],
            "timestep": repr(s.timestep),
            "integrator": s.integrator,
        }


@dataclass(frozen=True)
class MjcfSource:
    """An MJCF base as the study names it, before :func:`resolve_study` compiles it.

    Attributes
    ----------
    mjcf : str
        The path as written, relative to the study file.
    actuator, sensor : str or None
        Names, None when the model has exactly one.
    """

    mjcf: str
    actuator: str | None
    sensor: str | None


@dataclass(frozen=True)
class MjcfBase:
    """An MJCF file as the base, compiled once when the study was resolved.

    Attributes
    ----------
    path : str
        Absolute path of the file.
    model : bytes
        The compiled model (MuJoCo's binary MJB form, ``mj_saveModel``): what
        every configuration starts from, so a run never sees a file, an
        ``<include>``d part or a mesh edited behind its back.
    sha256 : str
        Hash of :attr:`model` (part of the study's hash): it covers every
        included file and asset, and ignores comments and formatting.
    actuator, sensor : str or None
        Names, None when the model has exactly one.
    damped : bool
        The compiled model has joint (dof) or tendon damping.
    """

    path: str
    model: bytes = field(repr=False)
    sha256: str
    actuator: str | None
    sensor: str | None
    damped: bool = False

    def load(self):
        """The compiled base model (``mujoco.MjModel``), a fresh copy on every call."""
        from physzeros.physics.mjcf import load_model_bytes

        return load_model_bytes(self.model)

    def canonical(self) -> dict:
        return {"kind": "mjcf", "model_sha256": self.sha256, "actuator": self.actuator, "sensor": self.sensor}


@dataclass(frozen=True)
class ValidateOptions:
    """The experiment each configuration gets at depth "validate".

    Attributes
    ----------
    input_kind : str
        One of :data:`physzeros.physics.signals.INPUT_KINDS`.
    periods : float
        Record length in periods of the configuration's slowest flexible mode.
    seed : int
        Configuration ``i`` seeds a random input with ``seed + i``.
    """

    input_kind: str = DEFAULT_INPUT
    periods: float = VALIDATION_PERIODS
    seed: int = 0

    def canonical(self) -> dict:
        return {"input": self.input_kind, "periods": repr(float(self.periods)), "seed": self.seed}


@dataclass(frozen=True)
class Study:
    """A parsed, checked sweep study.

    Attributes
    ----------
    name : str
        For people (not part of :attr:`hash`).
    source : str
        Where it was read from ("<string>" when parsed from text).
    base : ChainBase or MjcfBase
    parameters : tuple of Parameter
        In the order of the file; for a grid the first varies slowest.
    combine : str
        One of :data:`COMBINES`.
    count : int
        Number of configurations.
    seed : int
        Seed of the random samples (0 for grids).
    depth : str
        One of :data:`DEPTHS`.
    chunk_size : int
        Configurations per chunk file.
    validate : ValidateOptions
    """

    name: str
    source: str
    base: ChainBase | MjcfBase
    parameters: tuple[Parameter, ...]
    combine: str
    count: int
    seed: int
    depth: str
    chunk_size: int
    validate: ValidateOptions = field(default_factory=ValidateOptions)

    @property
    def damped(self) -> bool:
        """Whether the rows carry damped results: a damped chain base, a varied damping
        parameter, or an MJCF base with joint or tendon damping."""
        if any(p.target in DAMPING_PARAMETERS or p.target in _MJCF_DAMPING.values() for p in self.parameters):
            return True
        if isinstance(self.base, ChainBase):
            return self.base.damped
        return self.base.damped

    @property
    def n_configs(self) -> int:
        """Number of configurations."""
        return self.count

    @property
    def n_chunks(self) -> int:
        """Number of chunks, ``ceil(n_configs / chunk_size)``."""
        return -(-self.count // self.chunk_size)

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape (one axis per parameter) for ``combine == "grid"``, else ``(count,)``."""
        if self.combine == "grid":
            return tuple(p.size for p in self.parameters)
        return (self.count,)

    def chunk_bounds(self, index: int) -> tuple[int, int]:
        """``(start, stop)`` configuration indices of chunk ``index``."""
        if not 0 <= index < self.n_chunks:
            raise InputError(f"chunk index {index} is out of range: the study has {self.n_chunks} chunks")
        start = index * self.chunk_size
        return start, min(start + self.chunk_size, self.count)

    def configurations(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Parameter values of configurations ``start .. stop-1``.

        Returns
        -------
        dict of str -> (stop - start,) float64 ndarray
            One entry per parameter, in the file's order.
        """
        if not 0 <= start <= stop <= self.count:
            raise InputError(f"configurations [{start}, {stop}) are out of range [0, {self.count})")
        idx = np.arange(start, stop, dtype=np.int64)
        out: dict[str, np.ndarray] = {}
        if self.combine == "grid" and self.parameters:
            subs = np.unravel_index(idx, self.shape)
            for p, s in zip(self.parameters, subs):
                out[p.name] = p.grid_values()[s]
        elif self.combine == "zip":
            for p in self.parameters:
                out[p.name] = p.grid_values()[idx]
        else:
            for p in self.parameters:
                out[p.name] = p.sample(self.seed, start, stop)
        return out

    def canonical(self) -> dict:
        """Everything that determines the results, as plain JSON-able data."""
        return {
            "format": FORMAT_VERSION,
            "base": self.base.canonical(),
            "parameters": [p.canonical() for p in self.parameters],
            "combine": self.combine,
            "count": self.count,
            "seed": self.seed,
            "depth": self.depth,
            "chunk_size": self.chunk_size,
            "validate": self.validate.canonical() if self.depth == "validate" else None,
        }

    @property
    def hash(self) -> str:
        """SHA-256 (hex) of :meth:`canonical`: equal for studies that give equal results."""
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


# --------------------------------------------------------------------------- parsing
#: The most configurations a study may have: indices are int64 (numpy), so a larger grid
#: cannot even be addressed; a budget (physzeros.studies.sweep.Budget) refuses far fewer.
MAX_CONFIGS = 2**63 - 1


@dataclass(frozen=True)
class RangeSpec:
    """One ``[vary]`` entry as written: a name and its range, not yet tied to a quantity.

    Attributes
    ----------
    name : str
    kind : str
        One of :data:`RANGE_KINDS`.
    args : tuple
        As in :attr:`Parameter.args` (``num`` of linspace/logspace an exact int).
    """

    name: str
    kind: str
    args: tuple[float, ...]


@dataclass(frozen=True)
class ParsedStudy:
    """A study file checked on its own (syntax, keys, types, ranges, sizes), before
    :func:`resolve_study` ties its names to the base.

    Attributes
    ----------
    name, source, depth, chunk_size, combine, count, seed, validate
        As in :class:`Study`.
    text : str
        The TOML text (messages of the resolving step find their line in it).
    base : ChainBase or MjcfSource
        A chain is complete here; an MJCF base is still the path as written.
    ranges : tuple of RangeSpec
        In the order of the file.
    """

    name: str
    source: str
    text: str = field(repr=False)
    base: ChainBase | MjcfSource
    ranges: tuple[RangeSpec, ...]
    combine: str
    count: int
    seed: int
    depth: str
    chunk_size: int
    validate: ValidateOptions = field(default_factory=ValidateOptions)


def load_study(path: str | os.PathLike) -> Study:
    """Read, parse and resolve the study file at ``path`` (relative MJCF paths from its folder).

    Raises
    ------
    StudyError
        The file is missing or unreadable, not TOML, or any check fails; the
        message is one line with the file, the line and the key.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark is not part of the TOML
    except FileNotFoundError:
        raise StudyError(f"{os.fspath(path)}: study file does not exist: give the path of a .toml study") from None
    except IsADirectoryError:
        raise StudyError(f"{os.fspath(path)}: is a folder: give the path of a .toml study") from None
    except UnicodeDecodeError as exc:
        raise StudyError(
            f"{os.fspath(path)}: cannot read the study file: byte {exc.start} is not UTF-8: save it as UTF-8 text"
        ) from None
    except OSError as exc:
        raise StudyError(f"{os.fspath(path)}: cannot read the study file: {exc.strerror or exc}") from None
    return resolve_study(parse_study(text, source=os.fspath(path)), base_dir=p.resolve().parent)


def parse_study(text: str, *, source: str = "<string>") -> ParsedStudy:
    """Parse and check a study given as TOML text: pure, it reads no file and runs no MuJoCo.

    Parameters
    ----------
    text : str
        The TOML document (see the module docstring).
    source : str
        Name used in messages.

    Returns
    -------
    ParsedStudy
        Give it to :func:`resolve_study` for a runnable :class:`Study`.

    Raises
    ------
    StudyError
    """
    if not isinstance(text, str):
        raise StudyError(f"{source}: a study is TOML text (str), got {type(text).__name__}")
    text = text.removeprefix("\ufeff")
    src = _Source(text, source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = " ".join(str(exc).split())
        m = re.search(r"\(at line (\d+), column \d+\)", msg)
        raise StudyError(f"{source}:{m.group(1)}: not valid TOML: {msg}" if m else f"{source}: not valid TOML: {msg}") from None
    except RecursionError:
        raise StudyError(f"{source}: not valid TOML: arrays or tables nested too deeply to read: a study needs "
                         "no nesting beyond { kind = [numbers] }") from None
    _unknown(src, doc, _TOP_KEYS, "")

    depth = doc.get("depth", "analytic")
    if depth not in DEPTHS:
        raise src.error(f"depth {depth!r} does not exist: choose one of {', '.join(map(repr, DEPTHS))}", "", "depth")
    name = doc.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise src.error(f"must be a string, got {name!r}", "", "name")
    chunk_size = doc.get("chunk_size", DEFAULT_CHUNK_SIZE[depth])
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise src.error(f"must be an integer >= 1, got {chunk_size!r}", "", "chunk_size")

    if "base" not in doc:
        raise src.error(
            "missing [base] table: give a chain (masses, k12, k23, b, c) or mjcf = \"file.xml\" (relative to the study)"
        )
    base_doc = _table(src, doc["base"], "", "base")
    base: ChainBase | MjcfSource
    if "mjcf" in base_doc:
        base = _mjcf_source(src, base_doc)
    else:
        base = _chain_base(src, base_doc)

    vary = _table(src, doc.get("vary", {}), "", "vary")
    ranges, combine, count, seed = _ranges(src, vary)
    validate = _validate_options(src, _table(src, doc.get("validate", {}), "", "validate"))
    return ParsedStudy(name=name, source=source, text=text, base=base, ranges=ranges, combine=combine, count=count,
                       seed=seed, depth=depth, chunk_size=chunk_size, validate=validate)


def resolve_study(parsed: ParsedStudy, *, base_dir: str | os.PathLike = ".") -> Study:
    """Tie a parsed study's names to its base: compile an MJCF base, find the bodies, tendons
    and joints it varies, and check the ranges against what they set.

    Parameters
    ----------
    parsed : ParsedStudy
        From :func:`parse_study`.
    base_dir : path-like
        Folder that a relative ``mjcf`` path is relative to (the study file's).

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        The MJCF file is missing or invalid, a name is unknown or ambiguous, a
        range leaves a mass non-positive or a spring negative.
    """
    if not isinstance(parsed, ParsedStudy):
        raise InputError(f"resolve_study takes the ParsedStudy of parse_study, got {type(parsed).__name__}")
    src = _Source(parsed.text, parsed.source)
    model = None
    base: ChainBase | MjcfBase
    if isinstance(parsed.base, MjcfSource):
        base, model = _mjcf_base(src, parsed.base, Path(base_dir))
    else:
        base = parsed.base
    params: list[Parameter] = []
    for r in parsed.ranges:
        if model is None:
            target, index, unit = _chain_target(src, r.name)
        else:
            target, index, unit = _mjcf_target(src, r.name, model)
        if any(p.target == target and p.index == index for p in params):
            raise src.error("varies the same quantity as another parameter", "vary", r.name)
        params.append(Parameter(name=r.name, kind=r.kind, args=r.args, target=target, index=index, unit=unit))
    _check_ranges(src, params, base, model)
    _check_damping(src, params, base)
    return Study(name=parsed.name, source=parsed.source, base=base, parameters=tuple(params), combine=parsed.combine,
                 count=parsed.count, seed=parsed.seed, depth=parsed.depth, chunk_size=parsed.chunk_size,
                 validate=parsed.validate)


def _check_damping(src: _Source, params: list[Parameter], base) -> None:
    """zeta excludes rayleigh_a/rayleigh_b (base and varied together)."""
    if isinstance(base, ChainBase):
        given = {p.target: ("vary", p.name) for p in params if p.target in DAMPING_PARAMETERS}
        for k in DAMPING_PARAMETERS:
            v = getattr(base, k)
            if (v is not None if k == "zeta" else v) and k not in given:  # a given zeta = 0 still means "zeta"
                given[k] = ("base", k)
        if "zeta" in given and ("rayleigh_a" in given or "rayleigh_b" in given):
            raise src.error("zeta (stiffness-proportional damping) and rayleigh_a/rayleigh_b cannot be combined: "
                            "give one of the two", *given["zeta"])


def _table(src: _Source, value, table: str, key: str) -> dict:
    if not isinstance(value, dict):
        raise src.error(f"must be a table ([{key}]), got {value!r}", table, key)
    return value


def _unknown(src: _Source, d: dict, allowed, table: str, extra: str = "") -> None:
    for k in d:
        if k not in allowed:
            raise src.error(f"unknown key {k!r}: allowed here are {', '.join(allowed)}{extra}", table, k)


def _number(src: _Source, value, table: str, key: str, what: str = "a number") -> float:
    try:
        ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(float(value))
    except OverflowError:  # an integer beyond the largest float
        ok = False
    if not ok:
        shown = f"{value!r}" if not isinstance(value, int) or abs(value) < 10**30 else f"an integer of {len(str(abs(value)))} digits"
        raise src.error(f"must be {what}, got {shown}", table, key)
    return float(value)


def _chain_base(src: _Source, d: dict) -> ChainBase:
    _unknown(src, d, _CHAIN_KEYS + _MJCF_KEYS, "base", " (a chain; or give mjcf = \"file.xml\")")
    for k in ("actuator", "sensor"):
        if k in d:
            raise src.error("only an mjcf base has named actuators and sensors", "base", k)
    for k in ("masses", "k12", "k23", "b", "c"):
        if k not in d:
            raise src.error(
                f"the chain base needs {k!r} (masses, k12, k23, b and c are required; or give mjcf = \"file.xml\")",
                "base",
            )
    kw: dict[str, Any] = {}
    for k in ("masses", "b", "c"):
        v = d[k]
        if not isinstance(v, list) or len(v) != 3:
            raise src.error(f"must be a list of 3 numbers, got {v!r}", "base", k)
        kw[k] = tuple(_number(src, x, "base", k, "a list of 3 finite numbers") for x in v)
    for k in ("k12", "k23", "k13", "timestep"):
        if k in d:
            kw[k] = _number(src, d[k], "base", k)
    if "integrator" in d:
        if d["integrator"] not in SIMULATED:
            raise src.error(f"integrator {d['integrator']!r} is not known: choose one of {', '.join(SIMULATED)}", "base", "integrator")
        kw["integrator"] = d["integrator"]
    if "name" in d:
        kw["name"] = d["name"]
    damping: dict[str, Any] = {}
    for k in DAMPING_PARAMETERS:
        if k in d:
            v = _number(src, d[k], "base", k)
            if v < 0:
                raise src.error(f"damping must be >= 0, got {v!r}: a negative damping feeds energy in", "base", k)
            damping[k] = v
    if "zeta" in damping and ("rayleigh_a" in damping or "rayleigh_b" in damping):
        raise src.error("give zeta (stiffness-proportional) or rayleigh_a/rayleigh_b, not both", "base", "zeta")
    try:
        spec = ChainSpec(**kw)
    except InputError as exc:
        msg = str(exc)
        key = next((k for k in _CHAIN_KEYS if msg.startswith(k) or msg.startswith(f"springs {k}")), None)
        if msg.startswith("springs"):
            key = "k12"
        raise src.error(msg, "base", key) from None
    return ChainBase(spec, **damping)


def _mjcf_source(src: _Source, d: dict) -> MjcfSource:
    _unknown(src, d, _MJCF_KEYS, "base", " (an mjcf base; the chain keys go without mjcf)")
    rel = d["mjcf"]
    if not isinstance(rel, str) or not rel:
        raise src.error(f"must be a path (relative to the study file), got {rel!r}", "base", "mjcf")
    names = {}
    for k in ("actuator", "sensor"):
        v = d.get(k)
        if v is not None and not isinstance(v, str):
            raise src.error(f"must be a name (string), got {v!r}", "base", k)
        names[k] = v
    return MjcfSource(mjcf=rel, actuator=names["actuator"], sensor=names["sensor"])


def _mjcf_base(src: _Source, ref: MjcfSource, base_dir: Path):
    """``(MjcfBase, mujoco.MjModel)``: the file compiled, its selection and linearisation checked."""
    import warnings

    from physzeros.errors import LinearizationWarning
    from physzeros.physics.linearize import linearize
    from physzeros.physics.mjcf import load_model, model_bytes

    path = (base_dir / ref.mjcf).resolve()
    if not path.is_file():
        raise src.error(f"MJCF file {os.fspath(path)!r} does not exist (paths are relative to the study file)", "base", "mjcf")
    try:
        model = load_model(path)  # relative includes and assets resolve from the file
        data = model_bytes(model)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            linearize(model, actuator=ref.actuator, sensor=ref.sensor)
    except ModelError as exc:
        msg = str(exc)
        key = "actuator" if "actuator" in msg and ref.actuator else "sensor" if "sensor" in msg and ref.sensor else "mjcf"
        raise src.error(" ".join(msg.split()), "base", key) from None
    damped = bool(np.any(np.asarray(model.dof_damping) != 0) or np.any(np.asarray(model.tendon_damping) != 0))
    base = MjcfBase(path=os.fspath(path), model=data, sha256=hashlib.sha256(data).hexdigest(), actuator=ref.actuator,
                    sensor=ref.sensor, damped=damped)
    return base, model


def _range(src: _Source, pname: str, spec) -> tuple[str, tuple[float, ...]]:
    table = "vary"
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise src.error(
            f"must be a range such as {{ linspace = [start, stop, num] }}, {{ values = [...] }} "
            f"or {{ uniform = [low, high] }}, got {spec!r}",
            table,
            pname,
        )
    kinds = [k for k in spec if k in RANGE_KINDS]
    other = [k for k in spec if k not in RANGE_KINDS]
    if other:
        raise src.error(f"unknown range {other[0]!r}: choose one of {', '.join(RANGE_KINDS)}", table, pname)
    if len(kinds) != 1:
        raise src.error(f"give exactly one of {', '.join(RANGE_KINDS)}, got {len(kinds)}", table, pname)
    kind = kinds[0]
    v = spec[kind]
    if not isinstance(v, list):
        raise src.error(f"{kind} must be a list, got {v!r}", table, pname)
    if kind in ("linspace", "logspace"):
        if len(v) != 3:
            raise src.error(f"{kind} must be [start, stop, num], got {v!r}", table, pname)
        num = v[2]
        if isinstance(num, bool) or not isinstance(num, int):
            raise src.error(f"{kind}'s num must be an integer, got {num!r}", table, pname)
        if num < 1:
            raise src.error(f"empty range: {kind} {v!r} has num = {num}: give num >= 1", table, pname)
        nums: tuple = tuple(_number(src, x, table, pname, f"{kind} of finite numbers") for x in v[:2]) + (num,)
    else:
        nums = tuple(_number(src, x, table, pname, f"{kind} of finite numbers") for x in v)
    if kind in ("linspace", "logspace"):
        if kind == "logspace" and (nums[0] <= 0 or nums[1] <= 0):
            raise src.error(
                f"logspace {v!r} needs positive end values (it takes the values, like numpy.geomspace, not exponents)",
                table,
                pname,
            )
    elif kind == "values":
        if not nums:
            raise src.error("empty range: values = [] has no value", table, pname)
    else:
        if len(v) != 2:
            raise src.error(f"{kind} must be [low, high], got {v!r}", table, pname)
        if not nums[0] < nums[1]:
            raise src.error(f"empty range: {kind} {v!r} needs low < high", table, pname)
        if kind == "loguniform" and nums[0] <= 0:
            raise src.error(f"loguniform {v!r} needs low > 0", table, pname)
    return kind, nums


def _chain_target(src: _Source, pname: str) -> tuple[str, int, str]:
    if pname not in CHAIN_PARAMETERS:
        raise src.error(
            f"unknown parameter {pname!r}: a chain base has {', '.join(CHAIN_PARAMETERS)}", "vary", pname
        )
    target, index = CHAIN_PARAMETERS[pname]
    unit = {"masses": "kg", "b": "", "c": "", **DAMPING_PARAMETERS}.get(target, "N/m")
    return target, -1 if index is None else index, unit


def _mjcf_damping_target(src: _Source, pname: str, model) -> tuple[str, int, str]:
    """``NAME.damping``, ``joint:NAME.damping`` or ``tendon:NAME.damping``: (field, index, unit)."""
    import mujoco

    qual = pname[: -len(".damping")]
    kinds = {"joint": mujoco.mjtObj.mjOBJ_JOINT, "tendon": mujoco.mjtObj.mjOBJ_TENDON}
    if ":" in qual:
        kind, _, name = qual.partition(":")
        if kind not in kinds:
            raise src.error(f"unknown qualifier {kind!r}: damping belongs to joint:NAME.damping or tendon:NAME.damping",
                            "vary", pname)
        wanted = [kind]
    else:
        name, wanted = qual, list(kinds)
    hits = [(k, i) for k in wanted if (i := mujoco.mj_name2id(model, kinds[k], name)) >= 0]
    if not hits:
        avail = [f"{n}.damping" for k, obj in kinds.items()
                 for n in (mujoco.mj_id2name(model, obj, i) for i in range(model.njnt if k == "joint" else model.ntendon)) if n]
        raise src.error(f"unknown parameter {pname!r}: an MJCF base varies the damping of a named joint or tendon "
                        f"({', '.join(avail) or 'this model names none'})", "vary", pname)
    if len(hits) > 1:
        raise src.error(f"{pname!r} names a joint and a tendon: qualify it as \"joint:{name}.damping\" or "
                        f"\"tendon:{name}.damping\"", "vary", pname)
    kind, i = hits[0]
    if kind == "tendon":
        return _MJCF_DAMPING["tendon"], i, "N s/m"
    jt = int(model.jnt_type[i])
    if jt not in (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE):
        raise src.error(f"joint {name!r} is not a hinge or slide joint: a study varies the damping of one-dof joints "
                        "only", "vary", pname)
    unit = "N s/m" if jt == mujoco.mjtJoint.mjJNT_SLIDE else "N m s/rad"
    return _MJCF_DAMPING["joint"], int(model.jnt_dofadr[i]), unit


def _mjcf_target(src: _Source, pname: str, model) -> tuple[str, int, str]:
    import mujoco

    if pname.endswith(".damping"):
        return _mjcf_damping_target(src, pname, model)

    kinds = {
        "body": (mujoco.mjtObj.mjOBJ_BODY, "body_mass"),
        "tendon": (mujoco.mjtObj.mjOBJ_TENDON, "tendon_stiffness"),
        "joint": (mujoco.mjtObj.mjOBJ_JOINT, "jnt_stiffness"),
    }
    if ":" in pname:
        kind, _, name = pname.partition(":")
        if kind not in kinds:
            raise src.error(f"unknown qualifier {kind!r}: use body:NAME, tendon:NAME or joint:NAME", "vary", pname)
        wanted = [kind]
    else:
        name, wanted = pname, list(kinds)
    hits = []
    for kind in wanted:
        obj, fld = kinds[kind]
        i = mujoco.mj_name2id(model, obj, name)
        if i >= 0 and not (kind == "body" and i == 0):
            hits.append((kind, fld, i))
    if not hits:
        avail = []
        for kind, (obj, _) in kinds.items():
            n = {"body": model.nbody, "tendon": model.ntendon, "joint": model.njnt}[kind]
            avail += [mujoco.mj_id2name(model, obj, i) for i in range(1 if kind == "body" else 0, n)]
        avail = [a for a in avail if a]
        raise src.error(
            f"unknown parameter {pname!r}: an MJCF base varies body masses and tendon/joint stiffnesses by name "
            f"({', '.join(avail)})",
            "vary",
            pname,
        )
    if len(hits) > 1:
        raise src.error(
            f"{pname!r} names a {' and a '.join(h[0] for h in hits)}: qualify it as "
            + " or ".join(f'"{h[0]}:{name}"' for h in hits),
            "vary",
            pname,
        )
    kind, fld, i = hits[0]
    if kind == "joint":
        unit = "N/m" if int(model.jnt_type[i]) == mujoco.mjtJoint.mjJNT_SLIDE else "N m/rad"
    else:
        unit = "kg" if kind == "body" else "N/m"
    return fld, i, unit


def _ranges(src: _Source, vary: dict) -> tuple[tuple[RangeSpec, ...], str, int, int]:
    combine = vary.get("combine")
    if combine is not None and combine not in COMBINES:
        raise src.error(f"combine {combine!r} does not exist: choose one of {', '.join(COMBINES)}", "vary", "combine")
    params = []
    for pname, spec in vary.items():
        if pname in _VARY_KEYS:
            continue
        if isinstance(spec, dict) and list(spec) == ["damping"]:  # NAME.damping = {...}, a TOML dotted key
            pname, spec = f"{pname}.damping", spec["damping"]
        kind, args = _range(src, pname, spec)
        params.append(RangeSpec(name=pname, kind=kind, args=args))

    random = [p for p in params if p.kind in _RANDOM_KINDS]
    grid = [p for p in params if p.kind not in _RANDOM_KINDS]
    if random and grid:
        raise src.error(
            f"mixes random ({random[0].name}: {random[0].kind}) and grid ({grid[0].name}: {grid[0].kind}) "
            "parameters: make them all random or all grids",
            "vary",
            grid[0].name,
        )
    if random:
        if combine not in (None, "random"):
            raise src.error(f"combine = {combine!r} with random parameters: use combine = \"random\" or omit it", "vary", "combine")
        combine = "random"
        for k in ("count", "seed"):
            if k not in vary:
                raise src.error(f"random samples need {k} = ... (an integer) in [vary]", "vary")
            v = vary[k]
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if k == "count" else 0):
                raise src.error(f"must be an integer >= {1 if k == 'count' else 0}, got {v!r}", "vary", k)
        count, seed = vary["count"], vary["seed"]
        if seed >= 2**128:
            raise src.error(f"must be below 2**128, got {seed}", "vary", "seed")
    else:
        combine = combine or "grid"
        if combine == "random":
            raise src.error("combine = \"random\" needs uniform or loguniform parameters", "vary", "combine")
        for k in ("count", "seed"):
            if k in vary:
                raise src.error(f"{k} only applies to random samples (uniform, loguniform)", "vary", k)
        sizes = [len(p.args) if p.kind == "values" else int(p.args[2]) for p in params]
        if combine == "zip":
            if not params:
                raise src.error("combine = \"zip\" needs parameters to vary", "vary", "combine")
            for p, n in zip(params, sizes):
                if n != sizes[0]:
                    raise src.error(
                        f"has {n} values but {params[0].name} has {sizes[0]}: zipped parameters need equal lengths",
                        "vary",
                        p.name,
                    )
            count = sizes[0]
        else:
            count = math.prod(sizes)  # exact: a Python int never overflows
        seed = 0
    if count > MAX_CONFIGS:
        raise src.error(
            f"the study has {count:,} configurations ({count:.3g}), more than a sweep can index (2**63 - 1): "
            "vary fewer values",
            "vary",
        )
    return tuple(params), combine, int(count), int(seed)


#: Masses and stiffnesses a study may set, in magnitude: their squares and products stay
#: within double precision (beyond, the modes overflow to infinities, not numbers).
PHYSICAL_RANGE = (1e-100, 1e100)


def _check_ranges(src: _Source, params: list[Parameter], base, model) -> None:  # noqa: ARG001
    small, large = PHYSICAL_RANGE
    physical = ("masses", "body_mass", "k12", "k23", "k13", "tendon_stiffness", "jnt_stiffness")
    if isinstance(base, ChainBase):
        values = {"masses": base.spec.masses, "k12": (base.spec.k12,), "k23": (base.spec.k23,), "k13": (base.spec.k13,)}
        for key, vals in values.items():
            if any(abs(v) > large or (key == "masses" and abs(v) < small) for v in vals):
                raise src.error(f"{list(vals) if key == 'masses' else vals[0]!r} is outside what physzeros computes in "
                                f"double precision: masses and stiffnesses are {small:g} to {large:g} in magnitude "
                                "(0 allowed for a spring); rescale the units", "base", key)
    for p in params:
        lo, hi = p.bounds()
        if (p.target in DAMPING_PARAMETERS or p.target in _MJCF_DAMPING.values()) and lo < 0:
            raise src.error(f"the damping goes negative inside the range ({p.kind} {list(p.args)} reaches {lo!r}"
                            f"{' ' + p.unit if p.unit else ''}): damping must stay >= 0 (a negative one feeds energy in)",
                            "vary", p.name)
        if p.target in physical and (max(abs(lo), abs(hi)) > large or (p.target in ("masses", "body_mass") and 0 < lo < small)):
            raise src.error(f"the range reaches {hi if abs(hi) > large else lo!r} {p.unit}: masses and stiffnesses are "
                            f"{small:g} to {large:g} in magnitude in double precision (0 allowed for a spring); "
                            "rescale the units", "vary", p.name)
        if p.target in ("masses", "body_mass") and lo <= 0:
            raise src.error(
                f"the mass goes non-positive inside the range ({p.kind} {list(p.args)} reaches {lo!r} kg): "
                "every mass must stay > 0",
                "vary",
                p.name,
            )
        if p.target in ("k12", "k23", "k13", "tendon_stiffness", "jnt_stiffness") and lo < 0:
            raise src.error(
                f"the stiffness goes negative inside the range ({p.kind} {list(p.args)} reaches {lo!r} {p.unit}): "
                "every spring must stay >= 0",
                "vary",
                p.name,
            )
    if isinstance(base, ChainBase):
        lows = {k: getattr(base.spec, k) for k in ("k12", "k23", "k13")}
        for p in params:
            if p.target in lows:
                lows[p.target] = p.bounds()[0]
        if sum(v > 0 for v in lows.values()) < 2:
            zero = next((p.name for p in params if p.target in lows and lows[p.target] <= 0), None)
            raise src.error(
                "the springs can leave a mass unconnected inside the ranges (at least two of k12, k23, k13 "
                f"must stay > 0; lowest values {lows}): keep the range above 0",
                "vary" if zero else "base",
                zero or "k12",
            )


def _validate_options(src: _Source, d: dict) -> ValidateOptions:
    _unknown(src, d, _VALIDATE_KEYS, "validate")
    kind = d.get("input", DEFAULT_INPUT)
    if kind not in INPUT_KINDS:
        raise src.error(f"input {kind!r} is not known: choose one of {', '.join(INPUT_KINDS)}", "validate", "input")
    periods = _number(src, d.get("periods", VALIDATION_PERIODS), "validate", "periods")
    if periods <= 0:
        raise src.error(f"must be > 0, got {periods!r}", "validate", "periods")
    seed = d.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise src.error(f"must be an integer >= 0, got {seed!r}", "validate", "seed")
    return ValidateOptions(input_kind=kind, periods=periods, seed=seed)

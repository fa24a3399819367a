"""Numeric parameters of frozen dataclasses as CasADi symbols.

A closed loop's graph depends on two kinds of settings: its *structure* (the controller class,
the kinematics, the allocation, which adaptive laws are on: strings, booleans, whole numbers)
and its *numbers* (masses, inertias, bandwidths, rates, bounds). The graph is built once per
structure with every number a symbol; a parameter set is then a vector of values, computed in
microseconds. This module splits a parameter dataclass into the two:

- :func:`structure` is a hashable signature of the non-numeric fields (the cache key);
- :func:`values` flattens the numeric fields (floats, and ints that are not bools) into a
  vector, in field order, nested dataclasses included;
- :func:`symbolic` gives a stand-in object whose numeric fields are SX symbols and whose other
  fields are the values themselves; the class's properties and methods run on it, so the code
  that builds the graph reads ``p.Ix`` or ``tuning.kp`` whether it holds numbers or symbols.

A dataclass field's metadata says where its numbers are structure (``STRUCTURE``, the key;
:func:`structural` builds such a field): ``True`` for a whole number that is structure (an
order), or a function of the value whose result joins the structure while the value stays a
parameter (a time constant whose 0 means "no state": ``structural(0.0, lambda tau: tau >
0)``). Everything else numeric is a parameter. (The class attributes ``__structural__`` and
``__structure_extra__`` of 0.1 still work, with a warning, for one release.)

Examples
--------
>>> from quadadrc.model.params import VehicleParams
>>> p = VehicleParams()
>>> names = parameter_names(p, "vehicle")
>>> names[:3], len(names) == len(values(p))
(('vehicle.vehicle_mass', 'vehicle.load_mass', 'vehicle.max_load'), True)
>>> sym, theta = symbolic(p, "vehicle")
>>> theta.numel() == len(names), float(ca.substitute(sym.total_mass, theta, values(p)))
(True, 8.0)
"""

from __future__ import annotations

import dataclasses
import functools
import types
import warnings
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["is_parameter", "parameter_names", "values", "structure", "symbolic", "Symbolic",
           "STRUCTURE", "structural"]

# The field metadata key: True (the field is structure) or a function of the value whose
# result joins the structure (the value stays a parameter).
STRUCTURE = "quadadrc.structure"


def structural(default: Any, decides: Any = True, **kwargs: Any) -> Any:
    """A dataclass field whose number is structure (``decides=True``) or decides part of it
    (``decides(value)`` joins the structure): ``dataclasses.field`` with that metadata.

    Examples
    --------
    >>> @dataclasses.dataclass(frozen=True)
    ... class Lag:
    ...     tau: float = structural(0.0, lambda tau: tau > 0)
    >>> structure(Lag(0.1)) == structure(Lag(0.2)) != structure(Lag(0.0))
    True
    """
    return dataclasses.field(default=default, metadata={STRUCTURE: decides}, **kwargs)


def is_parameter(value: Any) -> bool:
    """Numbers are parameters (floats, and ints that are not bools)."""
    t = type(value)
    if t is float or t is int:          # the usual case (type(True) is bool)
        return True
    return isinstance(value, (float, int, np.floating, np.integer)) and \
        not isinstance(value, (bool, np.bool_))


def _is_instance_of_dataclass(v: Any) -> bool:
    """``dataclasses.is_dataclass(v) and not isinstance(v, type)``, at a third of its cost
    (every scenario walks its parameters' fields)."""
    return hasattr(type(v), "__dataclass_fields__")


@functools.lru_cache(maxsize=None)
def _fields_of(cls) -> tuple[tuple[str, bool], ...]:
    """(field name, structural by declaration) of a dataclass, asked of ``dataclasses`` once
    per class: a scenario's vector walks the same classes every time."""
    fixed = tuple(getattr(cls, "__structural__", ()))
    if fixed or hasattr(cls, "__structure_extra__"):
        warnings.warn(f"{cls.__qualname__}: __structural__ and __structure_extra__ are replaced "
                      "by field metadata (quadadrc.model.graph_parameters.structural); they are "
                      "removed in 0.3.0", DeprecationWarning, stacklevel=4)
    return tuple((f.name, f.name in fixed or f.metadata.get(STRUCTURE) is True)
                 for f in dataclasses.fields(cls))


@functools.lru_cache(maxsize=None)
def _deciders_of(cls) -> tuple[tuple[str, Any], ...]:
    """(field name, function) of the fields whose value decides part of the structure."""
    return tuple((f.name, f.metadata[STRUCTURE]) for f in dataclasses.fields(cls)
                 if callable(f.metadata.get(STRUCTURE)))


def _walk(obj, prefix: str):
    """(dotted name, value, is parameter) for every leaf field of a dataclass, in order."""
    for fname, fixed in _fields_of(type(obj)):  # type: ignore[arg-type]  # mypy#11470: classes hash
        v = getattr(obj, fname)
        name = f"{prefix}.{fname}" if prefix else fname
        if _is_instance_of_dataclass(v):
            yield from _walk(v, name)
        else:
            yield name, v, not fixed and is_parameter(v)


def parameter_names(obj, prefix: str = "") -> tuple[str, ...]:
    """Dotted names of the numeric parameters of ``obj``, in the order of :func:`values`."""
    return tuple(n for n, _, par in _walk(obj, prefix) if par)


def _values(obj, out: list) -> None:
    for fname, fixed in _fields_of(type(obj)):  # type: ignore[arg-type]  # mypy#11470: classes hash
        v = getattr(obj, fname)
        if _is_instance_of_dataclass(v):
            _values(v, out)
        elif not fixed and is_parameter(v):
            out.append(float(v))


def _per_object(fn):
    """``fn(obj)`` remembered per object (frozen dataclasses hash and compare by value; a loop
    of runs builds the same few vehicles and parameter sets again and again). An object that
    cannot be hashed (an array in a field) is answered uncached."""
    cached = functools.lru_cache(maxsize=512)(fn)

    @functools.wraps(fn)
    def call(obj):
        try:
            return cached(obj)
        except TypeError:
            return fn(obj)
    return call


@_per_object
def _values_tuple(obj) -> tuple:
    out: list = []
    _values(obj, out)
    return tuple(out)


def values(obj) -> np.ndarray:
    """The numeric parameters of ``obj`` as a float vector (the order of
    :func:`parameter_names`; no names built: a scenario's vector on the hot path)."""
    return np.array(_values_tuple(obj), dtype=float)


@_per_object
def structure(obj) -> tuple:
    """Hashable signature of everything in ``obj`` that is not a numeric parameter: two
    objects with the same signature share one graph (their numbers are its inputs)."""
    out: list[object] = [type(obj).__qualname__]
    decided = tuple((n, bool(fn(getattr(obj, n)))) for n, fn in _deciders_of(type(obj)))  # type: ignore[arg-type]  # mypy#11470
    if decided:                   # what a class's numbers decide about the graph's shape
        out.append(("decided", decided))
    extra = getattr(obj, "__structure_extra__", None)
    if callable(extra):           # 0.1's form (warned of in _fields_of)
        out.append(("extra", extra()))
    for fname, fixed in _fields_of(type(obj)):  # type: ignore[arg-type]  # mypy#11470: classes hash
        v = getattr(obj, fname)
        if _is_instance_of_dataclass(v):
            out.append((fname, structure(v)))
        elif fixed or not is_parameter(v):
            out.append((fname, repr(v)))
    return tuple(out)


class Symbolic:
    """Read-only stand-in for a frozen dataclass: numeric fields are SX symbols, the others
    their values, nested dataclasses stand-ins of their own. Properties and methods of the
    class run on it (``total_mass``, ``kp``, ``leso_gains``)."""

    __slots__ = ("_cls", "_fields")

    def __init__(self, cls, fields: dict):
        object.__setattr__(self, "_cls", cls)
        object.__setattr__(self, "_fields", fields)

    def __getattr__(self, name: str):
        fields = object.__getattribute__(self, "_fields")
        if name in fields:
            return fields[name]
        cls = object.__getattribute__(self, "_cls")
        attr = getattr(cls, name)
        if isinstance(attr, property):
            if attr.fget is None:     # write-only: unreadable, as on an instance of the class
                raise AttributeError(f"property {name!r} of {cls.__name__!r} object has no "
                                     "getter")
            return attr.fget(self)
        if isinstance(attr, types.FunctionType):
            return types.MethodType(attr, self)
        return attr

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __repr__(self) -> str:
        return f"Symbolic({object.__getattribute__(self, '_cls').__name__})"


def symbolic(obj, prefix: str = "") -> tuple[Symbolic, ca.SX]:
    """A :class:`Symbolic` stand-in of ``obj`` and the vector of its parameter symbols (named
    by :func:`parameter_names`, in the order of :func:`values`)."""
    syms: list[ca.SX] = []

    def build(o, pre):
        fields = {}
        for fname, fixed in _fields_of(type(o)):
            v = getattr(o, fname)
            name = f"{pre}.{fname}" if pre else fname
            if _is_instance_of_dataclass(v):
                fields[fname] = build(v, name)
            elif not fixed and is_parameter(v):
                s = ca.SX.sym(name)
                syms.append(s)
                fields[fname] = s
            else:
                fields[fname] = v
        return Symbolic(type(o), fields)

    proxy = build(obj, prefix)
    return proxy, (ca.vertcat(*syms) if syms else ca.SX(0, 1))

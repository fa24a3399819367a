"""Controllers: the common interface, the LESO, the paper's controllers, and the registry of
controllers by name (the CLI's ``--controller``, campaign files, ``quadadrc.controller``).

Examples
--------
>>> import quadadrc
>>> c = quadadrc.controller("ladrc", w0_scale=2.0)
>>> c.name, c.params.phi.w0
('ladrc', 40.0)
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field, fields, is_dataclass

from ..model.params import VehicleParams
from ..validation import InputError
from .aladrc import BPALADRC, VARIANTS, BPALADRCParams
from .allocation import ALLOCATIONS
from .base import (
    CAPABILITIES,
    CHANNELS,
    ChannelTuning,
    ControlLaw,
    Controller,
    ControllerInputs,
    has_capability,
    parameter_states,
    require,
)
from .dsadrc import DSADRC, DSADRCParams
from .ladrc import LADRC, LADRCParams, LawContext, default_tuning, scaled_tuning

__all__ = ["CHANNELS", "ALLOCATIONS", "CAPABILITIES", "ChannelTuning", "Controller",
           "ControlLaw", "ControllerInputs", "LawContext", "LADRC", "LADRCParams",
           "default_tuning", "scaled_tuning", "BPALADRC", "BPALADRCParams", "DSADRC",
           "DSADRCParams", "CONTROLLERS", "Registration", "register_controller", "controller",
           "make_controller", "default_params", "params_class", "has_capability", "require",
           "parameter_states"]


@dataclass(frozen=True)
class Registration:
    """A controller known by name: its class, its parameter dataclass (None if it has
    none), the parameter defaults of that name and keyword arguments for the class (the
    BP-ALADRC variants are one class under four names)."""

    cls: type
    params_class: type | None
    defaults: dict = field(default_factory=dict)
    kwargs: dict = field(default_factory=dict)


CONTROLLERS: dict[str, Registration] = {"ladrc": Registration(LADRC, LADRCParams)}
CONTROLLERS |= {name: Registration(BPALADRC, BPALADRCParams, cfg, {"name": name})
                for name, (_, cfg) in VARIANTS.items()}
CONTROLLERS |= {"dsadrc": Registration(DSADRC, DSADRCParams)}


def register_controller(name: str, cls: type, params_class: type | None = None,
                        defaults: dict | None = None, **kwargs) -> None:
    """Make ``cls`` available by ``name`` to ``quadadrc.controller``, the CLI
    (``--controller NAME`` with ``--import FILE``) and campaign files (``import = [...]``).

    Parameters
    ----------
    name : str
        The name (letters, digits, ``-``, ``_``); a built-in name cannot be replaced.
    cls : type
        Built as ``cls(vehicle, params, seed, **kwargs)``; see ``Controller``.
    params_class : type, optional
        Its frozen parameter dataclass (``cls.params_class`` when not given).
    defaults : dict, optional
        Parameter values of this name.

    Returns
    -------
    None
        The class is registered in ``CONTROLLERS`` (a bad name or a class that does not
        implement the interface raises ``InputError``, a ``ValueError``).

    Examples
    --------
    >>> from quadadrc.controllers import LADRC
    >>> class Mine(LADRC):
    ...     name = "mine"
    >>> register_controller("mine", Mine)
    >>> controller("mine").name
    'mine'
    >>> del CONTROLLERS["mine"]
    """
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}", name):
        raise InputError(f"controller name {name!r} is not allowed; letters, digits, '-', '_' "
                         "(at most 64, starting with a letter or digit: it names files)")
    if name in _BUILT_IN:
        raise InputError(f"controller name {name!r} is built in; choose another name")
    if not isinstance(cls, type):
        raise InputError(f"cls must be a class, not {type(cls).__name__}")
    missing = [m for m in ("state_names", "initial_state", "law", "describe")
               if not callable(getattr(cls, m, None))]
    if missing:
        raise InputError(f"{cls.__name__} does not implement the controller interface: no "
                         + ", ".join(missing))
    pcls = params_class if params_class is not None else getattr(cls, "params_class", None)
    if pcls is not None and not is_dataclass(pcls):
        raise InputError(f"params_class of {name!r} must be a dataclass")
    CONTROLLERS[name] = Registration(cls, pcls, dict(defaults or {}), kwargs)


_BUILT_IN = frozenset(CONTROLLERS)


def _lookup(name: str) -> Registration:
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        raise InputError(f"controller = {name!r} is not known; allowed: "
                         + ", ".join(CONTROLLERS)) from None


def params_class(name: str) -> type | None:
    """The parameter dataclass of the controller registered as ``name``."""
    return _lookup(name).params_class


def default_params(name: str, **overrides):
    """The parameter object of controller ``name`` with its defaults and ``overrides``."""
    reg = _lookup(name)
    if reg.params_class is None:
        if overrides:
            raise InputError(f"controller {name!r} has no parameters; got "
                             + ", ".join(sorted(overrides)))
        return None
    known = {f.name for f in fields(reg.params_class)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise InputError(f"unknown {name} parameter {unknown[0]!r}; allowed: "
                         + ", ".join(sorted(known)))
    kw = reg.defaults | overrides
    try:            # frozen: the same few parameter sets, built once (checks included)
        return _params_of(reg.params_class, tuple(sorted(kw.items())))
    except TypeError:
        return reg.params_class(**kw)


@functools.lru_cache(maxsize=512)
def _params_of(cls, items: tuple):
    return cls(**dict(items))


def make_controller(name: str, vehicle, params=None, seed: int | None = None) -> Controller:
    """Controller by name; an unknown name raises ``ValueError`` listing the valid ones."""
    reg = _lookup(name)
    params = default_params(name) if params is None else params
    return reg.cls(vehicle, params, seed, **reg.kwargs)


def controller(name: str, vehicle=None, seed: int | None = None, **params) -> Controller:
    """A controller object by name, with ``params`` overriding its defaults.

    ``quadadrc.simulate``, ``linearize``, ``lyapunov``, ``campaign`` and ``codegen`` take it
    wherever they take a name; a case that needs another vehicle rebuilds it for that vehicle
    (its channels left to the defaults follow it).

    Parameters
    ----------
    name : str
        A registered name (``CONTROLLERS``).
    vehicle : VehicleParams, optional
        The vehicle it is tuned for (default ``VehicleParams()``).
    seed : int, optional
        Seeds its random initial state (the BP network's weights).
    **params
        Fields of its parameter dataclass.

    Returns
    -------
    Controller

    Examples
    --------
    >>> c = controller("bp-aladrc", pd_rate=0.05)
    >>> c.params.pd_rate, c.name
    (0.05, 'bp-aladrc')
    """
    return make_controller(name, vehicle or VehicleParams(), default_params(name, **params),
                           seed)

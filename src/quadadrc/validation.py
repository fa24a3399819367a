"""The one validation layer of the toolkit: the CLI, the Python API and campaign files check
their input with these functions and these ranges, so the three accept and refuse the same
values with the same message.

Every refusal is an :class:`InputError` (a ``ValueError``) whose message names the parameter
and what is allowed; the CLI prints it on one line and exits 2. Any other exception is an
internal error (exit 1, "internal error:"): it never blames an option.

- :func:`number`, :func:`integer`, :func:`boolean`, :func:`choice`, :func:`text`: strict
  types (``True`` is not a number, ``1.5`` is not a whole number, ``"3"`` is not a number);
- :data:`RANGES` and :func:`checked`: the allowed range of every user-facing parameter, in SI
  units, that both the library's classes and the CLI's options use;
- :func:`check_types`: a frozen dataclass's fields against their annotations (called by the
  parameter classes on construction, so a wrong type fails where it is written);
- :func:`unknown_name`: the refusal of an unknown name (an override, a key), with the
  closest allowed names ("did you mean") and every allowed one;
- :func:`plain_name`: a name that becomes a file name (no folder, no ``..``);
- :func:`check_size`: the memory a run would allocate, estimated before it starts.

Files are read by :mod:`quadadrc.files`, whose refusals are the same ``InputError``.

Examples
--------
>>> number("load_mass", 2, 0.0, 6.0, unit="kg")
2.0
>>> number("load_mass", True, 0.0, 6.0, unit="kg")
Traceback (most recent call last):
...
quadadrc.validation.InputError: load_mass = True is not a number; allowed range [0, 6] kg
>>> checked("t_final", 5.0)
5.0
>>> integer("samples", 1e4, 10, 10**6)
10000
>>> print(unknown_name("override", "load_mas", ["load_mass", "max_load", "t_final"]))
unknown override 'load_mas'; did you mean 'load_mass'? (allowed: load_mass, max_load, t_final)
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import functools
import importlib
import inspect
import math
import numbers
import os
import re
import sysconfig
import types
import typing
from dataclasses import dataclass
from typing import Any

import quadadrc

__all__ = ["InputError", "UserCodeError", "user_code", "user_error", "one_line", "Range",
           "RANGES", "number", "integer", "boolean", "choice", "text", "checked", "parse_number",
           "close_names", "unknown_name", "plain_name", "check_types", "check_field", "check_size",
           "MAX_RESULT_BYTES", "MAX_SCENARIOS", "MAX_LYAPUNOV_SAMPLES", "MAX_SEED"]


class InputError(ValueError):
    """Bad input: the message names the parameter and the allowed values."""


class UserCodeError(RuntimeError):
    """A user's own code (a controller class, a file given to ``--import`` or a campaign's
    ``import``) raised: the message names the class and what it was asked to do, ``file``
    the user's file when the error is one of loading it. Neither bad input of an option nor
    a bug of quadadrc's; the CLI reports it as an error (exit 2), not as an internal one."""

    def __init__(self, message: str, file: str | None = None):
        super().__init__(message)
        self.file = file


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (what the CLI prints)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def _who(obj) -> str:
    cls = type(obj)
    return (f"controller {getattr(obj, 'name', cls.__name__)!r} "
            f"({cls.__module__}.{cls.__qualname__})")


@functools.lru_cache(maxsize=1)
def _quadadrc_roots() -> tuple[str, ...]:
    roots = set(quadadrc.__path__)
    for sub in ("model", "controllers", "sim", "analysis", "reports"):
        try:
            roots |= set(importlib.import_module(f"quadadrc.{sub}").__path__)
        except ImportError:
            pass
    return tuple(os.path.join(os.path.realpath(r), "") for r in roots)


@functools.lru_cache(maxsize=1)
def _library_roots() -> tuple[str, ...]:
    paths = {sysconfig.get_paths().get(k) for k in ("stdlib", "platstdlib", "purelib",
                                                      "platlib")}
    return tuple(os.path.join(os.path.realpath(p), "") for p in paths if p)


def _user_frame(tb, own_file: str | None) -> bool:
    """Whether the traceback passes through a user's code: a file of the controller's own
    module, or any file that is neither quadadrc's nor the standard library's nor an
    installed package's (a file given with --import, a script)."""
    mine, libs = _quadadrc_roots(), _library_roots()
    while tb is not None:
        f = tb.tb_frame.f_code.co_filename
        if not f.startswith("<"):
            real = os.path.realpath(f)
            if real == own_file or not (real.startswith(mine) or real.startswith(libs)):
                return True
        tb = tb.tb_next
    return False


@contextlib.contextmanager
def user_code(obj, doing: str):
    """Run a call on ``obj`` (a controller): what it raises (but :class:`InputError`) while a
    user's code is on the stack -- the controller's own module, or a file that is not
    quadadrc's nor an installed library's -- is a :class:`UserCodeError` naming the class; an
    exception raised by quadadrc's code alone stays what it is (an internal error), whoever
    the controller is. A law that branches in Python on a number of ``params`` meets a
    CasADi symbol there; the message says so."""
    try:
        yield
    except (InputError, UserCodeError):
        raise
    except (Exception, SystemExit) as exc:     # a user's sys.exit() is theirs too
        cls = type(obj)
        try:
            own = os.path.realpath(inspect.getfile(cls))
        except (TypeError, OSError):
            own = None
        if not _user_frame(exc.__traceback__, own):
            raise
        msg = f"sys.exit({exc.code!r})" if isinstance(exc, SystemExit) else one_line(exc)
        hint = ""
        if "truth value" in msg and ("SX" in msg or "MX" in msg):
            hint = (" -- its numbers are CasADi symbols while the graph is built: branch with "
                    "casadi.if_else, or make the switch a string or boolean field")
        raise UserCodeError(f"{_who(obj)} raised {type(exc).__name__} while {doing}: "
                            f"{msg}{hint}") from exc


def user_error(obj, doing: str, what: str) -> Exception:
    """The error for a controller ``obj`` that returned something wrong (``what``) while
    ``doing``: a :class:`UserCodeError` for a user's class, a ``RuntimeError`` (an internal
    error: quadadrc's bug) for one of quadadrc's own."""
    text = f"{_who(obj)} {what} while {doing}"
    if type(obj).__module__.split(".")[0] == "quadadrc":
        return RuntimeError(text)
    return UserCodeError(text)


# The largest result a run may allocate (states, signals and the verification re-run):
# the machine this was written on has 24 GiB; a run past this is almost always a typo
# (--t-final 3600 --ts 1e-5 would need 740 GB).
MAX_RESULT_BYTES = 2 * 1024 ** 3
MAX_SCENARIOS = 1_000_000          # a campaign's grid x samples
MAX_LYAPUNOV_SAMPLES = 1_000_000   # about 20 s on 2 cores (docs/reliability.md)
MAX_SEED = 2 ** 63 - 1


@dataclass(frozen=True)
class Range:
    """An allowed interval (None: unbounded) and its unit, for messages and CLI help."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    whole: bool = False            # a whole number
    # 0 is allowed besides [lo, hi] (a model switched off), and this says what it means:
    # a time constant is either 0 or one the integrator resolves (motor_tau, sensor_delay).
    zero: str | None = None

    def text(self) -> str:
        lo = "-inf" if self.lo is None else _bound(self.lo, self.whole)
        hi = "inf" if self.hi is None else _bound(self.hi, self.whole)
        s = (f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}"
             f"{')' if self.hi_open or self.hi is None else ']'}")
        s = f"0 ({self.zero}) or {s}" if self.zero else s
        return s + (f" {self.unit}" if self.unit else "")

    @property
    def unbounded(self) -> bool:
        return self.lo is None and self.hi is None

    def allowed(self) -> str:
        """"; allowed range [lo, hi] unit" (nothing for an unbounded range)."""
        return "" if self.unbounded else f"; allowed range {self.text()}"

    def contains(self, v: float) -> bool:
        return (self.zero is not None and v == 0) or _inside(v, self.lo, self.hi,
                                                              self.lo_open, self.hi_open)


def _inside(v: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    return not ((lo is not None and (v < lo or (lo_open and v == lo)))
                or (hi is not None and (v > hi or (hi_open and v == hi))))


def _bound(b: float, whole: bool) -> str:
    if whole and b == MAX_SEED:
        return "2^63 - 1"
    if whole and abs(b) < 1e15:
        return str(int(b))
    return f"{b:g}"


# Every user-facing parameter whose range does not depend on another one. The library's
# classes check these, and the CLI's options take their ranges from here (in SI units; the
# CLI converts degrees before it checks).
RANGES: dict[str, Range] = {
    # simulator settings
    "t_final": Range(0.0, 3600.0, lo_open=True, unit="s"),
    "rtol": Range(1e-14, 1e-2),
    "atol": Range(1e-16, 1.0),
    "max_num_steps": Range(1, 10 ** 9, whole=True),
    "verify_factor": Range(1.0, 1e4),
    "divergence_bound": Range(0.0, None, lo_open=True),
    "ts": Range(1e-5, 1.0, unit="s"),
    # case overrides
    "noise_variance": Range(0.0, 1e6),
    "noise_mean": Range(-1e6, 1e6),
    "noise_hold": Range(1e-4, 1.0, unit="s"),
    # controller tuning
    # Bandwidths below 1e-3 rad/s (a time constant of 17 minutes) are typos, and their
    # observer gains (w0^3) underflow; above 1e3 rad/s (w0^3 = 1e9) the linear analysis
    # loses its precision (measured: 2e3 still right, 5e3 loses every pole of a loop).
    "w0": Range(1e-3, 1e3, unit="rad/s"),
    "wc": Range(1e-3, 1e3, unit="rad/s"),
    "b0": Range(1e-6, 1e6),
    "w0_scale": Range(1e-3, 100.0),
    "wc_scale": Range(1e-3, 100.0),
    "mass": Range(1e-3, 100.0, unit="kg"),
    "tilt_floor": Range(0.0, 1.0, lo_open=True),
    # analyses
    "samples": Range(10, MAX_LYAPUNOV_SAMPLES, whole=True),
    "region_scale": Range(0.0, 100.0, lo_open=True),
    "altitude": Range(-1e4, 1e4, unit="m"),
    "map_points": Range(2, 401, whole=True),
    "map_limit": Range(0.0, math.radians(80.0), lo_open=True, unit="rad"),
    "op.z": Range(-1e4, 1e4, unit="m"),
    # tuning from specifications (quadadrc.tune, `quadadrc tune`); the phase margin is in
    # degrees, as its name says (phase_margin_deg, --phase-margin-deg)
    "tune.settling_time": Range(0.05, 100.0, unit="s"),
    "tune.bandwidth": Range(0.05, 200.0, unit="rad/s"),
    "tune.phase_margin_deg": Range(10.0, 80.0, unit="deg"),
    "tune.ratio": Range(1.5, 50.0),
    # the vehicle: the arm is also the roll and pitch input gain b0 of the default tuning.
    # Upper bounds well beyond any quadrotor (a total of at most 100 kg, the controllers'
    # own mass range), so that a typo such as 1e308 is named where it is written instead of
    # overflowing into another field's check (lift_max against (M + max_load) g / 4).
    "arm": Range(1e-3, 10.0, unit="m"),
    "vehicle_mass": Range(1e-2, 50.0, unit="kg"),
    "max_load": Range(0.0, 50.0, unit="kg"),
    "Ix": Range(1e-6, 100.0, unit="kg m^2"),
    "Iy": Range(1e-6, 100.0, unit="kg m^2"),
    "Iz": Range(1e-6, 100.0, unit="kg m^2"),
    "drag": Range(0.0, 100.0, unit="N s/m"),
    "g": Range(0.1, 100.0, unit="m/s^2"),
    "lift_coeff": Range(1e-3, 1e3),
    "yaw_coeff": Range(0.0, 10.0, lo_open=True, unit="m"),
    # beyond the paper's disturbances (issue 13): rotors, sensors, payload, wind
    # A lag or delay below 1 ms is below what the controllers' bandwidths (at most 1e3
    # rad/s) and the 5 ms output grid resolve, while CVODES' steps grow as 1/tau (measured:
    # Case 1 takes 0.12 s at 1 ms, 13 s at 10 us; the trim fails below 1e-6): 0 models it.
    "motor_tau": Range(1e-3, 1.0, unit="s", zero="ideal rotors"),
    # 1e4 N a rotor (a tonne-force) is 40 times the hover lift of the heaviest vehicle the
    # ranges allow (100 kg); 1e7 N/s takes it from 0 to full in a millisecond.
    "lift_max": Range(0.0, 1e4, lo_open=True, unit="N"),
    "lift_rate_max": Range(0.0, 1e7, lo_open=True, unit="N/s"),
    "sensor_noise_z": Range(0.0, 10.0, unit="m"),
    "sensor_noise_att": Range(0.0, 0.5, unit="rad"),
    "sensor_bias_z": Range(-10.0, 10.0, unit="m"),
    "sensor_bias_phi": Range(-0.5, 0.5, unit="rad"),
    "sensor_bias_theta": Range(-0.5, 0.5, unit="rad"),
    "sensor_bias_psi": Range(-0.5, 0.5, unit="rad"),
    "sensor_delay": Range(1e-3, 0.5, unit="s", zero="no delay"),
    "pressure_center_z": Range(-1.0, 1.0, unit="m"),
    "payload_mass": Range(0.0, 20.0, lo_open=True, unit="kg"),
    "cable_length": Range(0.05, 20.0, unit="m"),
    "hook_z": Range(-1.0, 1.0, unit="m"),
    "swing_angle": Range(-math.radians(80.0), math.radians(80.0), unit="rad"),
    "cable_cut_time": Range(0.0, 1e9, unit="s"),
    "drop_time": Range(0.0, 3600.0, unit="s"),
    "wind_speed": Range(0.0, 30.0, unit="m/s"),
    "wind_direction": Range(-2 * math.pi, 2 * math.pi, unit="rad"),
    "wind_altitude": Range(1.0, 300.0, unit="m"),
    "gust_amplitude": Range(-30.0, 30.0, unit="m/s"),
    "gust_start": Range(0.0, 3600.0, unit="s"),
    "gust_duration": Range(0.01, 600.0, unit="s"),
    # runs
    "seed": Range(0, MAX_SEED, whole=True),
    "workers": Range(1, 1024, whole=True),
    "limit": Range(1, MAX_SCENARIOS, whole=True),
    "campaign.samples": Range(0, MAX_SCENARIOS, whole=True),
}


def _real(value) -> bool:
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and type(value).__name__ != "bool_")


def number(name: str, value: Any, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """``value`` as a float, or :class:`InputError` naming ``name`` and the allowed range.

    Ints and floats (NumPy's too) are numbers; booleans, strings and None are not; NaN and
    infinities are refused."""
    # Every run checks about a hundred numbers: the usual case (a float or an int within
    # range) costs no Range object and no ABC instance check; the messages are built only for
    # a value that fails.
    t = type(value)
    if (t is float or t is int or _real(value)) and math.isfinite(v := _float(value)) and \
            _inside(v, lo, hi, lo_open, hi_open):
        return v
    r = Range(lo, hi, lo_open, hi_open, unit)
    if not _real(value):
        raise InputError(f"{name} = {_short(value)} is not a number{r.allowed()}")
    v = _float(value)
    if math.isinf(v) and not (isinstance(value, float) and math.isinf(value)):
        raise InputError(f"{name} = {_short(value)} is out of range; allowed range {r.text()}")
    if not math.isfinite(v):
        raise InputError(f"{name} = {value!r} is not finite{r.allowed()}")
    if not r.contains(v):
        raise InputError(f"{name} = {v:g} is out of range; allowed range {r.text()}")
    return v      # not reached: a value that passes the checks passes the fast path


def integer(name: str, value: Any, lo: float | None = None, hi: float | None = None) -> int:
    """``value`` as an int: an int, or a float with a whole value (``1e4``); not a bool, not
    ``1.5``; within [lo, hi]."""
    r = Range(lo, hi, whole=True)
    if _real(value) and isinstance(value, numbers.Integral):
        v = int(value)              # exact, however many digits (compared, never converted)
    else:
        f = _float(value) if _real(value) else math.nan
        if not math.isfinite(f) or f != int(f) or abs(f) > 2 ** 53:
            # beyond 2^53 a float is not a trustworthy whole number
            raise InputError(f"{name} = {_short(value)} is not a whole number{r.allowed()}")
        v = int(f)
    if not r.contains(v):
        raise InputError(f"{name} = {_short(v)} is out of range; allowed range {r.text()}")
    return v


def _float(value) -> float:
    """``float(value)``, with an integer too large for a float as an infinity of its sign
    (Python raises ``OverflowError`` there)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _short(value) -> str:
    """``repr(value)`` for a message, an integer of many digits abbreviated (its repr alone
    may exceed Python's 4300-digit limit)."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool) and \
            abs(int(value)) >= 10 ** 19:
        return f"an integer of {int(value).bit_length() * 0.30103:.0f} digits"
    return repr(value)


def boolean(name: str, value: Any) -> bool:
    """``value`` if it is True or False (not 0, 1 or "yes")."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    raise InputError(f"{name} = {value!r} is not allowed; allowed: True, False")


def choice(name: str, value: Any, allowed) -> Any:
    """``value`` if it is one of ``allowed`` (strings compare exactly; True is not 1)."""
    allowed = tuple(allowed)
    ok = any(type(value) is type(a) and value == a for a in allowed)
    if not ok:
        raise InputError(f"{name} = {value!r} is not known; allowed: "
                         + ", ".join(repr(a) for a in allowed))
    return value


def text(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise InputError(f"{name} = {value!r} is not text")
    return value


def checked(name: str, value: Any, key: str | None = None) -> float | int:
    """``value`` checked against ``RANGES[key or name]``; the message names ``name``."""
    r = RANGES[key or name]
    if r.whole:
        return integer(name, value, r.lo, r.hi)
    if r.zero is not None:
        v = number(name, value, unit=r.unit)
        if not r.contains(v):
            raise InputError(f"{name} = {v:g} is out of range; allowed: {r.text()}")
        return v
    return number(name, value, r.lo, r.hi, r.lo_open, r.hi_open, r.unit)


def parse_number(option: str, s: str) -> float:
    """A CLI token as a number (``"1e-3"``, ``"5"``), or :class:`InputError` naming the
    option; the range check follows with :func:`number` or :func:`checked`."""
    try:
        v = float(s)
    except (TypeError, ValueError):
        raise InputError(f"{option} = {s!r} is not a number") from None
    if s.strip().lower() in ("nan", "inf", "+inf", "-inf", "infinity", "-infinity"):
        raise InputError(f"{option} = {s!r} is not finite")
    if re.fullmatch(r"\s*[+-]?\d+\s*", s):
        return int(s)               # "5" is the whole number 5 (counts and seeds)
    return v


def _folded(name: str) -> str:
    return name.lower().replace("-", "_")


def close_names(name: Any, allowed, n: int = 3, cutoff: float = 0.6) -> list[str]:
    """The (at most ``n``) names of ``allowed`` closest to ``name``, best first, by
    ``difflib.get_close_matches`` with case and '-' / '_' ignored (``Load-Mas`` finds
    ``load_mass``); none for a name that is not text."""
    if not isinstance(name, str):
        return []
    by_folded: dict[str, str] = {}
    for a in allowed:
        if isinstance(a, str):
            by_folded.setdefault(_folded(a), a)
    near = difflib.get_close_matches(_folded(name), list(by_folded), n=n, cutoff=cutoff)
    return [by_folded[f] for f in near]


def _either(names: list[str]) -> str:
    quoted = [repr(x) for x in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def unknown_name(kind: str, name: Any, allowed, where: str = "") -> InputError:
    """The :class:`InputError` (returned, for the caller to raise) refusing ``name``, one of
    ``kind`` (``"override"``, ``"key"``) not among ``allowed``: one line naming it, then
    ``where`` (``" for ladrc"``), the closest allowed names (:func:`close_names`) and every
    allowed name::

        unknown override 'load_mas' for ladrc; did you mean 'load_mass'? (allowed: Ix, ...)
        unknown override 'xyz' for ladrc; allowed: Ix, ...

    The CLI, the Python API and campaign files refuse unknown names with it."""
    names = sorted({str(a) for a in allowed})
    near = close_names(name, names)
    head = f"unknown {kind} {_short(name)}{where}"
    if near:
        return InputError(f"{head}; did you mean {_either(near)}? (allowed: "
                          + ", ".join(names) + ")")
    return InputError(f"{head}; allowed: " + ", ".join(names))


_PLAIN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


def plain_name(name: str, value: Any) -> str:
    """A name that becomes part of a file name: letters, digits, '.', '_', '-', starting
    with a letter or digit, at most 100 characters (no folder, no '..', nothing hidden)."""
    if not isinstance(value, str) or not _PLAIN.fullmatch(value) or ".." in value:
        raise InputError(f"{name} = {value!r} is not a plain file name; allowed: letters, "
                         "digits, '.', '_', '-' (starting with a letter or digit, at most 100 "
                         "characters, no '..')")
    return value


def check_size(what: str, n_bytes: float, fix: str, limit: float = MAX_RESULT_BYTES) -> None:
    """:class:`InputError` when ``n_bytes`` (an estimate made before any allocation) is above
    ``limit``; ``fix`` says which parameters shrink it."""
    if n_bytes > limit:
        raise InputError(f"{what} would need about {n_bytes / 1024 ** 3:.3g} GiB, more than "
                         f"the {limit / 1024 ** 3:g} GiB allowed; {fix}")


# -- dataclass fields against their annotations ------------------------------------------

@functools.lru_cache(maxsize=None)
def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _cached(fn):
    """``fn`` of an annotation, cached (every run checks the same few annotations hundreds
    of times); an unhashable annotation (``x: [float]``) is answered uncached."""
    cached = functools.lru_cache(maxsize=None)(fn)

    def call(h):
        try:
            return cached(h)
        except TypeError:
            return fn(h)
    return call


@_cached
def _union_args(h):
    if typing.get_origin(h) in (typing.Union, types.UnionType):
        return typing.get_args(h)
    return None


@_cached
def _is_tuple(h) -> bool:
    return typing.get_origin(h) is tuple


def _check(name: str, v: Any, h) -> None:
    args = _union_args(h)
    if args is not None:
        if v is None and type(None) in args:
            return
        options = [a for a in args if a is not type(None)]
        errors = []
        for a in options:
            try:
                _check(name, v, a)
                return
            except InputError as exc:
                errors.append(exc)
        if len(options) == 1:
            raise errors[0]
        raise InputError(f"{name} = {v!r} is not allowed; allowed: "
                         + " or ".join(_type_name(a) for a in args))
    if h is float:
        number(name, v)
    elif h is bool:
        boolean(name, v)
    elif h is int:
        integer(name, v)
    elif h is str:
        text(name, v)
    elif _is_tuple(h):
        if not isinstance(v, tuple):
            raise InputError(f"{name} = {v!r} is not allowed; allowed: a tuple")
        inner = typing.get_args(h)
        if len(inner) == 2 and inner[1] is Ellipsis:
            for i, e in enumerate(v):
                _check(f"{name}[{i}]", e, inner[0])
    elif isinstance(h, type) and dataclasses.is_dataclass(h):
        if not isinstance(v, h):
            raise InputError(f"{name} must be a {h.__name__}, not {type(v).__name__}")


def _type_name(h) -> str:
    if h is type(None):
        return "None"
    if typing.get_origin(h) is tuple:
        return "a tuple"
    return {float: "a number", int: "a whole number", bool: "True/False",
            str: "text"}.get(h, getattr(h, "__name__", str(h)))


def check_field(cls, name: str, value: Any, label: str | None = None) -> None:
    """One field of the dataclass ``cls`` before the object is made: its annotation, and
    its range when ``RANGES`` has one (so that code computing with it before construction
    never sees a wrong type: ``t_final = None``, ``ts = 0``)."""
    label = label or name
    _check(label, value, _hints(cls).get(name, Any))
    key = label if label in RANGES else name
    if key in RANGES and value is not None:
        checked(label, value, key)


def check_types(obj, prefix: str = "") -> None:
    """Every field of the dataclass ``obj`` against its annotation (``float``: a finite
    number, not a bool; ``int``: a whole number; ``bool``: True or False; ``str``: text;
    ``X | None``; ``tuple[T, ...]``; a dataclass: an instance of it). Fields annotated
    otherwise are the class's own business."""
    for name, h in _field_hints(type(obj)):  # type: ignore[arg-type]  # mypy#11470: classes hash
        v = getattr(obj, name)
        # the usual case first (a run checks a few hundred fields): the exact type, finite
        if type(v) is h and (h is not float or v - v == 0.0):
            continue
        _check(f"{prefix}{name}", v, h)


@functools.lru_cache(maxsize=None)
def _field_hints(cls) -> tuple:
    """(name, annotation) of every field of the dataclass ``cls``."""
    hints = _hints(cls)
    return tuple((f.name, hints.get(f.name, Any)) for f in dataclasses.fields(cls))

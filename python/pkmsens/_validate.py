"""Type and shape conversion of the public API's arguments: a wrong type becomes a TypeError,
a wrong shape a ValueError, each naming the argument and saying what is allowed.

The values themselves are checked by the C++ core (pkmsens::InvalidArgument, Python's
ValueError) wherever the core has the check: tolerances, distributions, parameter sets,
dimensions, thresholds, the options of monte_carlo. The value checks left here
(``positive``, ``nonnegative``, ``integer(minimum=)``, ``choice``) serve the arguments that
only the Python layer uses (the synthesis, calibration and workspace helpers). Messages follow
the vocabulary "<name> must be <what is allowed>, got <value>" (docs/api/python.md#error-messages)."""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import os
import sys

import numpy as np


def _numeric_array(value, name: str, finite: bool = True) -> np.ndarray:
    if type(value) is np.ndarray and value.dtype == np.float64 and value.flags.c_contiguous:
        # The common case, without the conversions (a Monte Carlo call at one pose is ~50 us).
        if finite and not (np.isfinite(value).all() if value.size > 8 else all(map(math.isfinite, value.flat))):
            raise ValueError(f"{name} must be finite (no NaN or inf)")
        return value
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except OverflowError:
        raise ValueError(f"{name} must be finite numbers, got an integer too large for a float") from None
    except Exception as exc:  # ragged lists and the like
        raise ValueError(f"{name} must be an array of real numbers: {exc}") from None
    if arr.dtype == object:
        try:
            arr = arr.astype(np.float64)
        except OverflowError:
            raise ValueError(f"{name} must be finite numbers, got an integer too large for a float") from None
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be an array of real numbers, got elements of other types") from None
    if arr.dtype.kind == "b":
        raise TypeError(f"{name} must be an array of real numbers, got booleans")
    if arr.dtype.kind == "c":
        raise TypeError(f"{name} must be real, got complex numbers")
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {arr.dtype}")
    with np.errstate(over="ignore", invalid="ignore"):
        arr = np.ascontiguousarray(arr, dtype=np.float64)
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def _to_float(value, name: str) -> float:
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name} must be finite, got an integer too large for a float") from None


def poses(value, name: str = "p", width: int = 3) -> tuple[np.ndarray, bool]:
    """(N, width) float64 C-contiguous array and whether the input was a single vector."""
    arr = _numeric_array(value, name)
    if arr.ndim == 0:
        raise ValueError(f"{name} must have shape ({width},) or (N, {width}), got a scalar")
    if arr.ndim == 1 and arr.shape[0] == width:
        return arr.reshape(1, width), True
    if arr.ndim == 2 and arr.shape[1] == width:
        return arr, False
    raise ValueError(f"{name} must have shape ({width},) or (N, {width}), got shape {arr.shape}")


def vector(value, name: str, length: int, finite: bool = True) -> np.ndarray:
    """A (length,) float64 array; finite=False leaves the check of the values to the core."""
    arr = _numeric_array(value, name, finite)
    if arr.shape != (length,):
        if arr.ndim == 0:
            raise ValueError(f"{name} must have shape ({length},), got a scalar")
        raise ValueError(f"{name} must have shape ({length},), got shape {arr.shape}")
    return arr


def _real(value, name: str, allow_none: bool, strict: bool):
    """A finite real number > 0 (strict) or >= 0, or None when allowed."""
    if value is None and allow_none:
        return None
    bound = ">" if strict else ">="
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number {bound} 0, got {type(value).__name__}")
    value = _to_float(value, name)
    if not np.isfinite(value) or value < 0 or (strict and value == 0):
        raise ValueError(f"{name} must be a finite number {bound} 0, got {value}")
    return value


def real(value, name: str, allow_none: bool = False):
    """A real number as a float (TypeError for anything else), or None when allowed; its value
    is checked by the core."""
    if type(value) is float:
        return value
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    return _to_float(value, name)


def string(value, name: str) -> str:
    """A str (TypeError for anything else); which strings are allowed is checked by the core."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a str, got {type(value).__name__}")
    return value


def positive(value, name: str, allow_none: bool = False):
    return _real(value, name, allow_none, strict=True)


def nonnegative(value, name: str, allow_none: bool = False):
    return _real(value, name, allow_none, strict=False)


def integer(value, name: str, minimum: int | None = None):
    if type(value) is int and (minimum is None or value >= minimum):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def choice(value, name: str, allowed):
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value


def thresholds(value, name: str):
    """None, or an array of real numbers (any shape, a scalar gives shape ()); the core checks
    that each is finite and >= 0."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a real number, an array of them, or None, got bool")
    return _numeric_array(value, name, finite=False).reshape(np.shape(value))


def seed(value, name: str = "seed", check_range: bool = True) -> int:
    """The 64-bit stream seed (an int in [0, 2**64)) of a ``seed`` argument.

    * an int: itself (a bool is refused; outside [0, 2**64) is a ValueError);
    * a ``numpy.random.Generator``: ``int(gen.integers(0, 2**64, dtype=np.uint64))``, one draw
      (it advances the generator by one 64-bit draw: the same generator state gives the same
      seed, and the next call gets another);
    * a ``numpy.random.SeedSequence``: ``int(ss.generate_state(1, np.uint64)[0])``, its first
      64-bit word (it does not change the sequence: the same SeedSequence gives the same seed);
    * None: a fresh seed from the operating system's entropy (``SeedSequence().generate_state``);
      the results record the seed drawn (``MonteCarloResult.seed``...), so a run is reproduced
      by passing it back.
    """
    if value is None:
        return int(np.random.SeedSequence().generate_state(1, np.uint64)[0])
    if isinstance(value, np.random.Generator):
        return int(value.integers(0, 2**64, dtype=np.uint64))
    if isinstance(value, np.random.SeedSequence):
        return int(value.generate_state(1, np.uint64)[0])
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(
            f"{name} must be an int in [0, 2**64), a numpy.random.Generator, a numpy.random.SeedSequence "
            f"or None, got {type(value).__name__}"
        )
    value = int(value)
    if check_range and not 0 <= value < 2**64:  # (check_range=False: the core checks it, in its words)
        raise ValueError(f"{name} must be in [0, 2**64), got {value}")
    return value


_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


def caller_stacklevel() -> int:
    """The ``stacklevel`` that makes a warning issued by the calling function point at the first
    frame outside the pkmsens package (the user's line), however deep inside pkmsens it is."""
    frame = sys._getframe(1)  # the function that will call warnings.warn
    level = 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE_DIR):
        frame = frame.f_back
        level += 1
    return level


def called_by_user(through: tuple = ()) -> bool:
    """Whether the function calling this was called from outside pkmsens (the user's code), or
    through one pkmsens function named in ``through`` (e.g. "with_errors") called by the user:
    a warning about the user's input, not about values pkmsens computed itself."""
    frame = sys._getframe(2)  # the caller of the function that asks

    def outside(f) -> bool:
        return f is None or not os.path.abspath(f.f_code.co_filename).startswith(_PACKAGE_DIR)

    # through a chain of such functions (Machine.with_errors forwards to _calibration.with_errors)
    while not outside(frame) and frame.f_code.co_name in through:
        frame = frame.f_back
    return outside(frame)


def unbatch(out):
    """The result for the single pose of a batch of one: index 0 of every batched array (arrays,
    tuples or dicts of them, or a dataclass of them); 0-d results become Python floats."""

    def first(a):
        x = a[0]
        return float(x) if np.ndim(x) == 0 else x

    if isinstance(out, tuple):
        return tuple(first(a) for a in out)
    if isinstance(out, dict):
        return {k: unbatch(a) for k, a in out.items()}
    if dataclasses.is_dataclass(out):
        return dataclasses.replace(out, **{f.name: first(getattr(out, f.name)) for f in dataclasses.fields(out)})
    return first(out)


def batched(name: str = "p"):
    """The one decorator of the pose-batched methods: the pose argument (one pose (3,) or a
    batch (N, 3)) reaches the method as a C-contiguous float64 (N, 3) array, the method returns
    the core's batched result (leading N axis), and for one pose the N axis is removed."""

    def decorate(method):
        @functools.wraps(method)
        def wrapper(self, p, *args, **kwargs):
            P, single = poses(p, name)
            out = method(self, P, *args, **kwargs)
            return unbatch(out) if single else out

        return wrapper

    return decorate

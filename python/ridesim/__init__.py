"""ridesim from Python: the 7-DOF full-car ride and road-holding simulator.

Every function calls the Rust library (``ridesim-sim``) that the ``ridesim`` command line
calls, so the numbers are the same bit for bit. Units are SI and in every name (``speed_kmh``
is the one exception, as on the command line). Errors are :class:`RidesimError` (a
``ValueError``) carrying the library's one-line message: the field, the value and the unit; an
argument of the wrong type is a ``TypeError`` naming the field, the value and the unit.

Long calls release the GIL (other Python threads run meanwhile, and two threads may drive at
once) and Ctrl-C interrupts them: the work stops within milliseconds, nothing is written, and
``KeyboardInterrupt`` is raised. See docs/python.md.

Example::

    import ridesim
    d = ridesim.drive(road_class="C", speed_kmh=80, length_m=300)
    d["wheels"]["fl"]["dlc"]            # dynamic load coefficient, front left
    d["series"]["tire_load_n_fl"]       # its tire load at every step, a NumPy array
"""

from __future__ import annotations

import atexit
import numbers
import os
import sys
from typing import Any, Dict, Iterable, List, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import RidesimError

__all__ = [
    "RidesimError",
    "modes",
    "road",
    "drive",
    "compare",
    "read_mcap",
    "frf",
    "model_names",
    "__version__",
]

__version__: str = _native.__version__

# A call interrupted by Ctrl-C while its worker was in a phase that cannot stop (generating a
# very long road) leaves the worker to wind down in the background; at exit, whatever temporary
# file it may still hold is removed.
atexit.register(_native.remove_temporaries)

PathLike = Union[str, "os.PathLike[str]"]


def _array(b: bytearray) -> np.ndarray:
    """A little-endian float64 column from the extension as a writable NumPy array.

    The extension hands over a ``bytearray`` (a mutable buffer): the array is a view of it, no
    copy, so a column costs its size once (a big-endian machine converts it).
    """
    a = np.frombuffer(b, dtype="<f8")
    return a if sys.byteorder == "little" else a.astype(np.float64)


def _path(p: Optional[PathLike], name: str = "path") -> Optional[str]:
    if p is None:
        return None
    try:
        return os.fspath(p)
    except TypeError:
        raise TypeError(f"{name} must be a str or os.PathLike, got {_describe(p)}") from None


def _readable(v: int) -> str:
    """An integer for a message: in exponent form beyond 24 digits (as the library does)."""
    text = str(v)
    return text if len(text) <= 24 else f"{v:.6e}"


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})"


def _number(name: str, value: Any, unit: str) -> float:
    """``value`` as a float, or a one-line ``TypeError`` naming the field, value and unit.

    The range (> 0, finite, ...) is the library's to check, with its own one-line message.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number in {unit}, got {_describe(value)}")
    return float(value)


def _opt_number(name: str, value: Any, unit: str) -> Optional[float]:
    return None if value is None else _number(name, value, unit)


def _integer(name: str, value: Any, what: str = "an integer") -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be {what}, got {_describe(value)}")
    return int(value)


_U64_MAX = 2**64 - 1


def _seed(name: str, value: Any) -> int:
    """A road seed: an integer 0..=2^64-1 (the command line's ``--seed``)."""
    what = f"an integer 0..={_U64_MAX}"
    v = _integer(name, value, what)
    if not 0 <= v <= _U64_MAX:
        raise RidesimError(f"{name} must be {what}, got {_readable(v)}")
    return v


def _opt_seed(name: str, value: Any) -> Optional[int]:
    return None if value is None else _seed(name, value)


def _list(name: str, values: Any) -> list:
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise TypeError(f"{name} must be a list, got {_describe(values)}")
    return list(values)


def _text(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a str, got {_describe(value)}")
    return value


def _opt_text(name: str, value: Any) -> Optional[str]:
    return None if value is None else _text(name, value)


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {_describe(value)}")
    return bool(value)


def _scenarios(values: Any) -> Optional[List[int]]:
    if values is None:
        return None
    return [_integer("scenarios", v) for v in _list("scenarios", values)]


def _points(value: Any) -> int:
    v = _integer("points", value)
    # The library bounds the grid; what does not even fit its integer type is refused here.
    if not 0 <= v <= _U64_MAX:
        raise RidesimError(
            f"points must be >= 2 (and within the library's bound on the grid), got {_readable(v)}"
        )
    return v


def modes(
    *,
    scenarios: Optional[Sequence[int]] = None,
    vehicle: Optional[PathLike] = None,
    tires: Optional[str] = None,
    model: str = "paper",
) -> List[Dict[str, Any]]:
    """The paper's modal analysis (``ridesim modes --format json``).

    One dict per case (the 12 paper scenarios by default, or ``scenarios=[1, 4]``, or a
    ``vehicle`` JSON file, or ``tires="FRONT,REAR"``): ``modes`` lists each mode's ``label``,
    ``undamped_hz``, ``damped_hz`` (None when over-damped), ``damping_ratio`` and mass-normalised
    ``shape``. ``model`` is a ladder rung whose tire damping is used (``"paper"``: 5020 N·s/m).
    """
    return _native.modes(
        scenarios=_scenarios(scenarios),
        vehicle=_path(vehicle, "vehicle"),
        tires=_opt_text("tires", tires),
        model=_text("model", model),
    )


def road(
    *,
    road_class: Optional[str] = None,
    road: Optional[PathLike] = None,
    length_m: Optional[float] = None,
    seed: Optional[int] = None,
    dx_m: Optional[float] = None,
    n_max_cycles_per_m: Optional[float] = None,
    coherence: Optional[str] = None,
    track_m: Optional[float] = None,
    analyze: bool = True,
) -> Dict[str, Any]:
    """A two-track road profile (``ridesim road generate`` + ``road analyze``).

    From an ISO 8608 class (``"A"``..``"H"``, default C) or a road file (generator spec JSON,
    CSV or OpenCRG). Returns ``x_m``, ``left_m``, ``right_m`` (NumPy arrays), ``dx_m``, the
    ``spec``, and with ``analyze`` the ``analysis`` (fitted Gd(n0), waviness, class, IRI,
    coherence) and the Welch ``psd`` (``n_cycles_per_m``, ``left_m3``, ``right_m3`` arrays).
    """
    out = _native.road(
        road_class=_opt_text("road_class", road_class),
        road=_path(road, "road"),
        length_m=_opt_number("length_m", length_m, "m"),
        seed=_opt_seed("seed", seed),
        dx_m=_opt_number("dx_m", dx_m, "m"),
        n_max_cycles_per_m=_opt_number("n_max_cycles_per_m", n_max_cycles_per_m, "cycles/m"),
        coherence=_opt_text("coherence", coherence),
        track_m=_opt_number("track_m", track_m, "m"),
        analyze_profile=_flag("analyze", analyze),
    )
    for k in ("x_m", "left_m", "right_m"):
        out[k] = _array(out[k])
    if "psd" in out:
        out["psd"] = {k: _array(v) for k, v in out["psd"].items()}
    return out


def drive(
    *,
    road_class: Optional[str] = None,
    speed_kmh: float = 72.0,
    scenario: Optional[int] = None,
    vehicle: Optional[PathLike] = None,
    tires: Optional[str] = None,
    road: Optional[PathLike] = None,
    length_m: Optional[float] = None,
    duration_s: Optional[float] = None,
    seed: Optional[int] = None,
    model: str = "paper",
    integrator: str = "newmark",
    dt_s: float = 0.001,
    contact: str = "unilateral",
    settle_s: float = 2.0,
    spectral: bool = True,
    series: bool = True,
    record_rate_hz: Optional[float] = None,
    mcap: Optional[PathLike] = None,
    overwrite: bool = False,
    psd: bool = False,
    psd_segment_s: float = 4.096,
    mcap_encoding: str = "cdr",
) -> Dict[str, Any]:
    """One drive (``ridesim drive``), with the same defaults.

    Returns the summary JSON of ``ridesim drive --summary-json`` as a dict (``wheels`` →
    ``fl``/``fr``/``rl``/``rr`` → ``dlc``, ``dynamic_load_rms_n``, ``lift_off_fraction``, ...;
    ``body``; the settings; with ``spectral`` the frequency-domain expectation beside each
    value) and, with ``series``, ``series``: the ``--timeseries`` columns (``t_s``,
    ``heave_acc_m_s2``, ``tire_load_n_fl``, ...; see docs/library.md) as NumPy arrays, every
    step or at ``record_rate_hz``. ``mcap`` also records the drive for Foxglove, its signal
    topics at ``record_rate_hz`` or by default at 200 Hz (every 5th step at dt = 1 ms; pass
    ``1 / dt_s`` for every step; see docs/foxglove.md), ``/body`` and ``/wheel/*`` in ROS 2 CDR
    or with ``mcap_encoding="json"`` as JSON (:func:`read_mcap` reads both); an existing file is
    replaced only with ``overwrite=True``.
    """
    out = _native.drive(
        road_class=_opt_text("road_class", road_class),
        speed_kmh=_number("speed_kmh", speed_kmh, "km/h"),
        scenario=None if scenario is None else _integer("scenario", scenario),
        vehicle=_path(vehicle, "vehicle"),
        tires=_opt_text("tires", tires),
        road=_path(road, "road"),
        length_m=_opt_number("length_m", length_m, "m"),
        duration_s=_opt_number("duration_s", duration_s, "s"),
        seed=_opt_seed("seed", seed),
        model=_text("model", model),
        integrator=_text("integrator", integrator),
        dt_s=_number("dt_s", dt_s, "s"),
        contact=_text("contact", contact),
        settle_s=_number("settle_s", settle_s, "s"),
        spectral=_flag("spectral", spectral),
        series=_flag("series", series),
        record_rate_hz=_opt_number("record_rate_hz", record_rate_hz, "Hz"),
        mcap=_path(mcap, "mcap"),
        overwrite=_flag("overwrite", overwrite),
        psd=_flag("psd", psd),
        psd_segment_s=_number("psd_segment_s", psd_segment_s, "s"),
        mcap_encoding=_text("mcap_encoding", mcap_encoding),
    )
    for key in ("series", "psd"):
        if key in out:
            out[key] = {k: _array(v) for k, v in out[key].items()}
    return out


def compare(
    *,
    models: Optional[Iterable[str]] = None,
    scenarios: Optional[Iterable[int]] = None,
    classes: Optional[Iterable[str]] = None,
    speeds_kmh: Optional[Iterable[float]] = None,
    seeds: Optional[Iterable[int]] = None,
    length_m: Optional[float] = None,
    aggregate: bool = False,
    serial: bool = False,
) -> List[Dict[str, Any]]:
    """The tire-set sweep (``ridesim compare``) on common random numbers.

    Defaults as on the command line: every model rung (:func:`model_names`), the 12 paper
    scenarios, classes A–E, 50/80/110 km/h, seeds 1–3, 2000 m. Returns one flat dict per run
    (the ``run`` rows of summary.csv: ``model``, ``tire_set``, ``road``, ``speed_kmh``,
    ``seed``, ``flags``, ``dlc_fl``, ..., ``spectral_dlc_fl``, ...), or with ``aggregate`` one
    per (model, tire set, road, speed) with the means over the seeds and ``<metric>_ci95``:
    ``pandas.DataFrame(ridesim.compare(...))`` takes either directly.
    """
    return _native.compare(
        models=None if models is None else [_text("models", m) for m in _list("models", models)],
        scenarios=_scenarios(scenarios),
        classes=None
        if classes is None
        else [_text("classes", c) for c in _list("classes", classes)],
        speeds_kmh=None
        if speeds_kmh is None
        else [_number("speeds_kmh", v, "km/h") for v in _list("speeds_kmh", speeds_kmh)],
        seeds=None if seeds is None else [_seed("seeds", v) for v in _list("seeds", seeds)],
        length_m=_opt_number("length_m", length_m, "m"),
        aggregate=_flag("aggregate", aggregate),
        serial=_flag("serial", serial),
    )


def read_mcap(
    path: PathLike, *, topics: Optional[Iterable[str]] = None
) -> Dict[str, Dict[str, np.ndarray]]:
    """The signals of a ridesim MCAP recording as NumPy arrays.

    ``{topic: {"log_time_s": t, field: values, ...}}`` for every topic but the 3D scene (JSON
    or CDR alike; or the ``topics`` named), fields by dotted path (``tire_load_n``, ``in_contact`` as 0/1,
    ``transforms.0.translation.z``); a field missing from a message is NaN.
    """
    out = _native.read_mcap(
        _path(path, "path"),
        topics=None if topics is None else [_text("topics", t) for t in _list("topics", topics)],
    )
    return {t: {k: _array(v) for k, v in cols.items()} for t, cols in out.items()}


def frf(
    *,
    scenarios: Optional[Sequence[int]] = None,
    vehicle: Optional[PathLike] = None,
    tires: Optional[str] = None,
    model: str = "paper",
    f_min_hz: float = 0.1,
    f_max_hz: float = 50.0,
    points: int = 400,
) -> List[Dict[str, Any]]:
    """Transfer functions road → tire load and road → body acceleration (``ridesim modes --frf``).

    One dict per case (``scenario``, ``name``, ``columns``): ``columns`` maps ``f_hz`` and, per
    output and road input j, ``<output>_per_road_<j>`` (magnitude: N per m for
    ``tire_load_<i>_n``, (m/s²) per m for ``heave_acc_m_s2``, ...) and ``..._phase_deg`` to
    NumPy arrays, on ``points`` log-spaced frequencies.
    """
    out = _native.frf(
        scenarios=_scenarios(scenarios),
        vehicle=_path(vehicle, "vehicle"),
        tires=_opt_text("tires", tires),
        model=_text("model", model),
        f_min_hz=_number("f_min_hz", f_min_hz, "Hz"),
        f_max_hz=_number("f_max_hz", f_max_hz, "Hz"),
        points=_points(points),
    )
    for case in out:
        case["columns"] = {k: _array(v) for k, v in case["columns"].items()}
    return out


def model_names() -> List[str]:
    """The built-in model-ladder rungs, in order (``ridesim preset models``)."""
    return _native.model_names()

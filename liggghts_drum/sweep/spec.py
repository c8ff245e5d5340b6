"""Sweep files: a base scene plus parameter lists, expanded into state points.

A sweep file (TOML)::

    [sweep]
    name = "demo"
    workspace = "runs/demo"          # default: runs/<name>, relative to the current folder
    base = "scenes/small.toml"       # relative to this file
    name_format = "small_mu{contact.mu_p}"   # optional; default: base name + swept values
    figures_x = "contact.mu_p"       # optional: the x axis of the sweep figures

    [sweep.set]                      # single values applied to every point
    "run.revolutions" = 2.0

    [sweep.product]                  # lists combined as a Cartesian product
    "contact.mu_p" = [0.3, 0.7]
    lifters.enabled = [false, true]  # nested tables work too: [sweep.product.lifters]

    [sweep.zip]                      # lists of one length, taken together (one axis of the product)
    "particles.count" = [6000, 11220]
    name = ["fill_low", "f26_mu0.7"]

Several series (each with its own base, set, product, zip) go in ``[[sweep.series]]``; the sweep is
their union. Keys are scene keys (``section.key``) or ``name``. A point is identified by the digest
of its whole scene, so the same scene reached from two series is one point.
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..scene import _SECTIONS, Scene, _suggest, from_dict, load, set_dotted

SWEEP_KEYS = ("name", "description", "workspace", "series")
SERIES_KEYS = ("name", "base", "bases", "set", "product", "zip", "name_format", "figures_x")
SCALAR = (bool, int, float, str)


@dataclass(frozen=True)
class Point:
    """One state point: its scene and where it came from."""

    scene: Scene
    series: tuple[str, ...]
    params: dict[str, Any] = field(default_factory=dict)  # the swept and set values, by dotted key

    @property
    def digest(self) -> str:
        return self.scene.digest()


@dataclass(frozen=True)
class Series:
    name: str
    swept: tuple[str, ...]  # dotted keys that vary within the series, in file order
    figures_x: str | None


@dataclass(frozen=True)
class Sweep:
    name: str
    description: str
    workspace: Path
    series: tuple[Series, ...]
    points: tuple[Point, ...]
    source: str


def scene_keys() -> list[str]:
    """Every dotted scene key a sweep may set."""
    return ["name"] + [f"{sec}.{f.name}" for sec, cls in _SECTIONS.items() for f in fields(cls)]


def format_value(v: Any) -> str:
    """Values as they appear in point names: TOML-like, shortest float repr."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v).replace("/", "_")


def _flatten_raw(table: dict, where: str) -> dict[str, tuple[Any, str]]:
    out: dict[str, tuple[Any, str]] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            for sub, (v, w) in _flatten_raw(value, f"{where}.{key}").items():
                out[f"{key}.{sub}"] = (v, w)
        else:
            out[key] = (value, f"{where}.{key}")
    return out


def _flatten(table: dict, where: str) -> dict[str, tuple[Any, str]]:
    """``{"a": {"b": v}}`` and ``{"a.b": v}`` both to ``{"a.b": (v, "where.a.b")}``, keys checked."""
    out = _flatten_raw(table, where)
    known = scene_keys()
    for key, (v, w) in out.items():
        if key not in known:
            raise InputError(w, v, "a scene key 'section.key' or 'name'" + _suggest(key, known))
    return out


def _values(value: Any, where: str) -> list:
    if not isinstance(value, list) or not value:
        raise InputError(where, value, "a non-empty list of values")
    for v in value:
        if not isinstance(v, SCALAR):
            raise InputError(where, value, "a list of numbers, strings or booleans")
    return value


_FIELD_RE = re.compile(r"\{([A-Za-z_][\w.]*)\}")


def _point_name(base: Scene, scene_dict: dict, swept: dict[str, Any], fmt: str | None, where: str) -> str:
    if fmt is not None:

        def sub(m):
            key = m.group(1)
            section, _, leaf = key.partition(".")
            value = scene_dict.get(section, {}).get(leaf) if leaf else scene_dict.get(key)
            if value is None and key not in swept:
                raise InputError(where, fmt, f"fields naming scene keys with a value; '{key}' has none")
            return format_value(swept.get(key, value))

        return _FIELD_RE.sub(sub, fmt)
    parts = []
    for key, v in swept.items():
        section, _, leaf = key.partition(".")
        if leaf == "enabled" and isinstance(v, bool):
            parts.append(section if v else "no" + section)
        elif leaf == "name":
            parts.append(format_value(v))
        else:
            parts.append(f"{leaf}{format_value(v)}")
    return "_".join([base.name] + parts)


def _combinations(product: dict, zips: list[dict]) -> tuple[list[str], list[dict]]:
    """Axes: one per product key and one per zip group; returns swept keys and assignments."""
    axes: list[list[dict]] = []
    swept: list[str] = []
    for key, (values, _w) in product.items():
        axes.append([{key: v} for v in values])
        swept.append(key)
    for group in zips:
        keys = list(group)
        n = len(group[keys[0]][0])
        axes.append([{k: group[k][0][i] for k in keys} for i in range(n)])
        swept.extend(keys)
    combos = [dict(kv for part in combo for kv in part.items()) for combo in itertools.product(*axes)]
    return swept, combos


def _expand_series(table: dict, where: str, folder: Path, default_name: str) -> tuple[Series, list[Point]]:
    for key in table:
        if key not in SERIES_KEYS and key not in SWEEP_KEYS:
            raise InputError(
                f"{where}.{key}", table[key], "one of " + ", ".join(SERIES_KEYS) + _suggest(key, SERIES_KEYS)
            )
    name = table.get("name", default_name)
    if not isinstance(name, str) or not name or "/" in name:
        raise InputError(f"{where}.name", name, "a non-empty name without slashes")
    if ("base" in table) == ("bases" in table):
        raise InputError(
            f"{where}.base", table.get("base"), "give exactly one of base (a scene file) and bases (a list)"
        )
    base_files = [table["base"]] if "base" in table else table["bases"]
    if not isinstance(base_files, list) or not base_files or not all(isinstance(b, str) for b in base_files):
        raise InputError(f"{where}.bases", base_files, "a non-empty list of scene file paths")
    bases = []
    for b in base_files:
        path = (folder / b) if not Path(b).is_absolute() else Path(b)
        try:
            bases.append(load(path))
        except InputError as exc:
            raise InputError(f"{where}.base ({b}): {exc.key}", exc.value, exc.allowed) from None
    fixed = _flatten(table.get("set", {}), f"{where}.set") if isinstance(table.get("set", {}), dict) else None
    if fixed is None:
        raise InputError(f"{where}.set", table["set"], "a table of scene keys and single values")
    for v, w in fixed.values():
        if not isinstance(v, SCALAR):
            raise InputError(w, v, "a single number, string or boolean")
    product = table.get("product", {})
    if not isinstance(product, dict):
        raise InputError(f"{where}.product", product, "a table of scene keys and lists")
    product = {k: (_values(v, w), w) for k, (v, w) in _flatten(product, f"{where}.product").items()}
    zip_raw = table.get("zip", [])
    zip_raw = [zip_raw] if isinstance(zip_raw, dict) else zip_raw
    if not isinstance(zip_raw, list):
        raise InputError(f"{where}.zip", zip_raw, "a table (or array of tables) of equal-length lists")
    zips = []
    for i, group in enumerate(zip_raw):
        gw = f"{where}.zip" if len(zip_raw) == 1 else f"{where}.zip[{i}]"
        if not isinstance(group, dict) or not group:
            raise InputError(gw, group, "a table of equal-length lists")
        flat = {k: (_values(v, w), w) for k, (v, w) in _flatten(group, gw).items()}
        lengths = {k: len(v[0]) for k, v in flat.items()}
        if len(set(lengths.values())) > 1:
            k = next(k for k in lengths if lengths[k] != next(iter(lengths.values())))
            raise InputError(flat[k][1], flat[k][0], f"a list of the same length as the others in the zip ({lengths})")
        zips.append(flat)
    seen: dict[str, str] = {}
    for key, where_key in (
        [(k, w) for k, (_v, w) in product.items()]
        + [(k, w) for g in zips for k, (_v, w) in g.items()]
        + [(k, w) for k, (_v, w) in fixed.items()]
    ):
        if key in seen:
            raise InputError(where_key, key, f"a key given once (also in {seen[key]})")
        seen[key] = where_key
    fmt = table.get("name_format")
    if fmt is not None and not isinstance(fmt, str):
        raise InputError(f"{where}.name_format", fmt, "a string with {section.key} fields")
    swept_keys, combos = _combinations(product, zips)
    swept_keys_all = (["name"] if len(bases) > 1 else []) + swept_keys
    fig_x = table.get("figures_x")
    if fig_x is not None and fig_x not in swept_keys:
        raise InputError(f"{where}.figures_x", fig_x, "one of the swept keys: " + ", ".join(swept_keys))
    origin = {k: w for k, (_v, w) in fixed.items()}
    origin.update({k: w for k, (_v, w) in product.items()})
    origin.update({k: w for g in zips for k, (_v, w) in g.items()})
    points = []
    for base in bases:
        for combo in combos:
            assign = {k: v for k, (v, _w) in fixed.items()}
            assign.update(combo)
            try:
                data = set_dotted(base.to_dict(), assign)  # the scene's override rule (count <-> fill_level)
            except InputError as exc:
                raise InputError(origin.get(exc.key, exc.key), exc.value, exc.allowed) from None
            swept_values = {k: combo[k] for k in swept_keys}
            if "name" not in assign:
                data["name"] = _point_name(
                    base, data, {k: v for k, v in swept_values.items() if k != "name"}, fmt, f"{where}.name_format"
                )
            try:
                scene = from_dict(data)
            except InputError as exc:
                key = origin.get(exc.key) or origin.get("particles.count" if exc.key == "particles.fill_level" else "")
                raise InputError(key or f"{where} (point {data['name']}): {exc.key}", exc.value, exc.allowed) from None
            params = {"name": scene.name, **{k: assign[k] for k in assign if k != "name"}}
            points.append(Point(scene, (name,), params))
    return Series(name, tuple(dict.fromkeys(swept_keys_all)), fig_x), points


def parse_sweep(data: dict, *, folder: Path, source: str = "<sweep>", workspace: str | Path | None = None) -> Sweep:
    """Build a :class:`Sweep` from a parsed sweep file (``folder`` resolves relative base paths)."""
    if not isinstance(data.get("sweep"), dict):
        raise InputError("sweep", data.get("sweep"), "a [sweep] table")
    extra = [k for k in data if k != "sweep"]
    if extra:
        raise InputError(extra[0], data[extra[0]], "not a known table; everything goes under [sweep]")
    top = data["sweep"]
    name = top.get("name", Path(source).stem)
    if not isinstance(name, str) or not name or "/" in name:
        raise InputError("sweep.name", name, "a non-empty name without slashes")
    description = top.get("description", "")
    if "series" in top:
        stray = [k for k in top if k not in SWEEP_KEYS]
        if stray:
            raise InputError(f"sweep.{stray[0]}", top[stray[0]], "inside a [[sweep.series]] when series are given")
        if not isinstance(top["series"], list) or not top["series"]:
            raise InputError("sweep.series", top["series"], "an array of tables [[sweep.series]]")
        parts = []
        for i, t in enumerate(top["series"]):
            if not isinstance(t, dict):
                raise InputError(f"sweep.series[{i}]", t, "a table")
            parts.append(_expand_series(t, f"sweep.series[{i}]", folder, f"series{i}"))
    else:
        series_table = {k: v for k, v in top.items() if k not in ("description", "workspace")}
        parts = [_expand_series(series_table, "sweep", folder, name)]
    names = [s.name for s, _ in parts]
    if len(set(names)) != len(names):
        raise InputError("sweep.series.name", names, "distinct series names")
    merged: dict[str, Point] = {}
    for series, pts in parts:
        for p in pts:
            old = merged.get(p.digest)
            if old is None:
                merged[p.digest] = p
            elif series.name not in old.series:
                merged[p.digest] = Point(old.scene, old.series + (series.name,), {**p.params, **old.params})
    ws = workspace if workspace is not None else top.get("workspace", f"runs/{name}")
    if not isinstance(ws, (str, Path)) or not str(ws):
        raise InputError("sweep.workspace", ws, "a folder path")
    return Sweep(name, description, Path(ws), tuple(s for s, _ in parts), tuple(merged.values()), source)


def read_toml(path: str | Path, key: str) -> dict:
    """A TOML file as a dict; a missing, unreadable or invalid file is an InputError on ``key``."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except OSError as exc:
        raise InputError(key, str(p), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(key, str(p), f"valid TOML ({exc})") from None


def load_sweep(path: str | Path, *, workspace: str | Path | None = None) -> Sweep:
    """Read and expand a sweep file; every bad value raises InputError naming its dotted key."""
    p = Path(path)
    return parse_sweep(read_toml(p, "sweep file"), folder=p.parent, source=str(p), workspace=workspace)


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

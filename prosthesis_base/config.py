"""Configuration files: ROS 2 params-files (``config/*.yaml``) read with a safe YAML loader.

A params-file maps node names to ``ros__parameters``. The wildcard section ``/**`` holds parameters shared by
several nodes (``gear_ratio``, ``pulley_radius``): one source of truth that each node reads. The same files are
what ``--params-file`` gives the nodes and what the in-process reference reads, so both see the same numbers.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import yaml

from prosthesis_base.errors import ConfigError

PACKAGE = "prosthesis_stack"
WILDCARD = "/**"


def _install_prefix() -> Path | None:
    """The prefix this copy of the package is installed in (``<prefix>/lib/pythonX.Y/site-packages/...``: a
    colcon or ament install, a pip install into a venv, ``--user`` or ``--prefix``), or None (a source tree)."""
    package_dir = Path(__file__).resolve().parent
    site, lib = package_dir.parents[0], package_dir.parents[2]
    if site.name in ("site-packages", "dist-packages") and lib.name in ("lib", "lib64"):
        return lib.parent
    return None


def _ament_index_shares() -> list[Path]:
    """share/prosthesis_stack of the prefix the ament index names (AMENT_PREFIX_PATH, as ``. install/setup.sh``
    sets it); read by hand when ament_index_python is not installed (a plain pip install)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
        marker = Path("share", "ament_index", "resource_index", "packages", PACKAGE)
        return [prefix / "share" / PACKAGE for prefix in prefixes if (prefix / marker).is_file()]
    try:
        return [Path(get_package_share_directory(PACKAGE, print_warning=False))]
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH not set
        return []


def share_candidates() -> Iterator[Path]:
    """Where the shipped resources (``config/``, ``launch/``) may be, in the order they are looked up.

    1. ``share/prosthesis_stack`` of the prefix this copy of the code is installed in: for a colcon install
       exactly the folder the ament index names, for ``pip install .`` the one its data_files fill;
    2. the source tree this copy runs from (a checkout, an editable install);
    3. the ament index (the code imported from elsewhere, e.g. PYTHONPATH, with the package installed);
    4. ``<sys.prefix>/share/prosthesis_stack``.

    The code reads the resources installed with it first, so a sourced install of another version never
    changes what a checkout or another install reads.
    """
    prefix = _install_prefix()
    if prefix is not None:
        yield prefix / "share" / PACKAGE
    yield Path(__file__).resolve().parents[1]
    yield from _ament_index_shares()
    yield Path(sys.prefix) / "share" / PACKAGE


def share_dir() -> Path:
    """The folder holding the shipped ``config/`` presets and ``launch/`` files (see :func:`share_candidates`)."""
    looked: list[str] = []
    for candidate in share_candidates():
        if (candidate / "config").is_dir():
            return candidate
        looked.append(str(candidate / "config"))
    raise ConfigError(f"cannot find the {PACKAGE} config folder (looked in {', '.join(dict.fromkeys(looked))}): "
                      "reinstall the package, or source the install it is in (. install/setup.sh)")


def config_dir() -> Path:
    """The folder with the shipped presets (``config/*.yaml``)."""
    return share_dir() / "config"


def executable_dir() -> Path | None:
    """``lib/prosthesis_stack`` of the install prefix this copy runs from, where ``ros2 run`` finds the
    executables (setup.cfg puts them there), or None when this copy has no such folder (source tree, pip)."""
    prefix = _install_prefix()
    folder = prefix / "lib" / PACKAGE if prefix is not None else None
    return folder if folder is not None and folder.is_dir() else None


def resolve(path: str | Path) -> Path:
    """A params-file path as given, or the name of a shipped preset (``motor_pm48`` or ``motor_pm48.yaml``)."""
    p = Path(path)
    if p.is_file():
        return p
    name = p.name if p.suffix else p.name + ".yaml"
    shipped = config_dir() / name
    if shipped.is_file():
        return shipped
    raise ConfigError(f"params-file {path} not found (nor a preset of that name in {config_dir()})")


def read_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """One params-file: section name -> parameters. Raises ConfigError with the reason."""
    p = resolve(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: a params-file maps node names to ros__parameters")
    out: dict[str, dict[str, Any]] = {}
    for section, body in data.items():
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        if not isinstance(params, dict):
            raise ConfigError(f"{p}: section {section!r} has no ros__parameters mapping")
        out[str(section)] = dict(params)
    return out


def merge(files: Iterable[str | Path]) -> dict[str, dict[str, Any]]:
    """Merge params-files in order (later wins), keeping sections apart."""
    merged: dict[str, dict[str, Any]] = {}
    for f in files:
        for section, params in read_params_file(f).items():
            merged.setdefault(section, {}).update(params)
    return merged


def node_params(merged: Mapping[str, Mapping[str, Any]], node_name: str) -> dict[str, Any]:
    """Parameters one node gets: the wildcard section, then any section whose last name part is the node."""
    out: dict[str, Any] = dict(merged.get(WILDCARD, {}))
    for section, params in merged.items():
        if section != WILDCARD and section.rstrip("/").split("/")[-1] == node_name:
            out.update(params)
    return out

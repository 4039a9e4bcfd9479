"""The scenarios shipped with the package: found by name, listed, copied out for editing.

They are the checkout's top-level ``scenarios/`` folder, installed as the package data of
``fmu_driver.scenarios`` (``setup.py`` maps the one onto the other), so the same files are
found in an editable install and in a wheel, from any working directory.
"""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

from .errors import ScenarioError, did_you_mean
from .outputs import atomic_output

PACKAGE = "fmu_driver.scenarios"

#: Name of the scenario ``fmu-driver run`` runs without an argument.
DEFAULT = "pitch_tracking"

#: Files a scenario may reference by a relative path (paths, internal models): copied with it.
COMPANION_SUFFIXES = (".csv", ".json")


def scenarios_dir() -> Path:
    """The folder of the bundled scenarios (in the checkout or in site-packages).

    Returns
    -------
    Path
        A real folder: setuptools installs package data as plain files.
    """
    return Path(str(resources.files(PACKAGE)))


#: The file of :data:`DEFAULT`.
DEFAULT_SCENARIO = scenarios_dir() / f"{DEFAULT}.toml"


def names() -> list[str]:
    """Names (file stems) of the bundled scenarios, sorted."""
    return sorted(p.stem for p in scenarios_dir().glob("*.toml"))


def path(name: str) -> Path:
    """The file of bundled scenario ``name`` (a stem, ``.toml`` optional).

    Parameters
    ----------
    name : str
        e.g. ``"pitch_tracking"`` or ``"iso3888_linear.toml"``.

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        If no bundled scenario has that name (the message lists the names).
    """
    return _bundled(name, "not a bundled scenario")


def resolve(file_or_name: str) -> Path:
    """An existing file as given, else the bundled scenario of that name.

    Parameters
    ----------
    file_or_name : str
        A path to a ``.toml`` file, or a bundled scenario's name.

    Returns
    -------
    Path

    Raises
    ------
    ScenarioError
        If it is neither an existing file nor a bundled name.
    """
    given = Path(file_or_name)
    if given.exists() or given.parent != Path("."):
        return given  # a path with a folder is the user's file: load() reports it if missing
    return _bundled(file_or_name, "no such file, nor a bundled scenario")


def _bundled(name: str, unknown: str) -> Path:
    """The file of bundled scenario ``name``; ``unknown`` starts the error if there is none."""
    stem = name[:-5] if name.endswith(".toml") else name
    known = names()
    if stem not in known:
        raise ScenarioError(name, "", f"{unknown}{did_you_mean(stem, known)}; bundled: {', '.join(known)}")
    return scenarios_dir() / f"{stem}.toml"


def description(name: str) -> str:
    """The first line of bundled scenario ``name``'s leading comment ('' if it has none)."""
    for line in path(name).read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
        if line.strip():
            break
    return ""


def copy(name: str, dest: str | Path = ".", force: bool = False) -> list[Path]:
    """Copy bundled scenario ``name`` (and the files beside it it may reference) into ``dest``.

    Parameters
    ----------
    name : str
        A bundled scenario's name.
    dest : str or Path
        Target folder (created if missing).
    force : bool
        Overwrite files that already exist.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ScenarioError
        If ``name`` is not bundled, or a target file exists and ``force`` is false (before any
        file is written).
    """
    src = path(name)
    files = [src] + _companions(src)
    dest = Path(dest)
    targets = [dest / f.name for f in files]
    if not force:
        for t in targets:
            if t.exists():
                raise ScenarioError(t, "", "exists; not overwritten (use --force)")
    dest.mkdir(parents=True, exist_ok=True)
    for f, t in zip(files, targets):
        with atomic_output(t) as tmp:  # a full disk leaves no empty copy (the error names the target)
            shutil.copyfile(f, tmp)
    return targets


def _companions(src: Path) -> list[Path]:
    """Files beside ``src`` that its text names (e.g. ``path = "lane.csv"``)."""
    text = src.read_text()
    return sorted(f for f in src.parent.iterdir()
                  if f.suffix in COMPANION_SUFFIXES and f'"{f.name}"' in text)

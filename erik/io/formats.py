"""File suffixes erik reads and writes, defined once for the readers, writers and the CLI.

No third-party import here: the CLI and ``erik.robot`` check suffixes without OpenUSD.
"""

from __future__ import annotations

import os
import pathlib

#: USD files erik reads (``.usdz`` packages are read-only for OpenUSD's writers).
USD_READ_SUFFIXES: tuple[str, ...] = (".usd", ".usda", ".usdc", ".usdz")
#: USD files erik writes.
USD_WRITE_SUFFIXES: tuple[str, ...] = (".usd", ".usda", ".usdc")
#: Comma-separated tables (targets, robot joint-angle CSVs, posture CSVs).
CSV_SUFFIXES: tuple[str, ...] = (".csv",)
#: Skeleton tables (JSON or TOML, erik.io.skeleton_file).
SKELETON_TABLE_SUFFIXES: tuple[str, ...] = (".json", ".toml")
#: USD skeletons erik reads (a ``.usdz`` package is not one).
SKELETON_USD_SUFFIXES: tuple[str, ...] = USD_WRITE_SUFFIXES
#: Every skeleton file erik reads.
SKELETON_SUFFIXES: tuple[str, ...] = SKELETON_TABLE_SUFFIXES + SKELETON_USD_SUFFIXES
#: URDF robot descriptions (erik.io.urdf, docs/urdf.md).
URDF_SUFFIXES: tuple[str, ...] = (".urdf",)


def suffix_of(path: str | pathlib.Path) -> str:
    """The lower-case suffix of ``path`` (``""`` when it has none)."""
    return pathlib.Path(path).suffix.lower()


def is_usd(path: str | pathlib.Path, *, writing: bool = False) -> bool:
    """Whether ``path`` names a USD file erik reads (or, with ``writing``, writes)."""
    return suffix_of(path) in (USD_WRITE_SUFFIXES if writing else USD_READ_SUFFIXES)


def is_urdf(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a URDF file (by its suffix, any case)."""
    return suffix_of(os.fspath(path)) in URDF_SUFFIXES


def is_csv(path: str | pathlib.Path) -> bool:
    """Whether ``path`` names a CSV file."""
    return suffix_of(path) in CSV_SUFFIXES


def describe(suffixes: tuple[str, ...]) -> str:
    """``(".usd", ".usda")`` → ``".usd/.usda"``, for messages and ``--help``."""
    return "/".join(suffixes)


def describe_choices(suffixes: tuple[str, ...]) -> str:
    """``(".csv", ".usd", ".usda")`` → ``".csv, .usd or .usda"``, for messages."""
    if len(suffixes) < 2:
        return "".join(suffixes)
    return f"{', '.join(suffixes[:-1])} or {suffixes[-1]}"


__all__ = [
    "CSV_SUFFIXES",
    "SKELETON_SUFFIXES",
    "SKELETON_TABLE_SUFFIXES",
    "SKELETON_USD_SUFFIXES",
    "URDF_SUFFIXES",
    "USD_READ_SUFFIXES",
    "USD_WRITE_SUFFIXES",
    "describe",
    "describe_choices",
    "is_csv",
    "is_urdf",
    "is_usd",
    "suffix_of",
]

"""ERIK Expressive IK for Blender: warp keyed poses toward a target, live, with the erik core.

Blender glue only: every solve goes through the ``erik`` package (bundled as a wheel,
see ``blender_manifest.toml``). Docs: docs/blender.md of the erik repository.
"""

from __future__ import annotations

from types import ModuleType


def _modules() -> tuple[tuple[ModuleType, ...], ModuleType]:
    from . import live, ops, ops_export, props, robot_link, ui

    return (props, ops, ops_export, ui, live), robot_link


def register() -> None:
    mods, _ = _modules()
    for m in mods:
        m.register()


def unregister() -> None:
    mods, robot_link = _modules()
    robot_link.shutdown()
    for m in reversed(mods):
        m.unregister()

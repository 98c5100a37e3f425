"""Composes a MuJoCo scene: robosuite's own Panda and gripper models, merged with the objects
that flowbench's Rust scene builders wrote as an MJCF fragment.

Why Python here: robosuite's model classes (``MujocoWorldBase``, ``Panda``, ``PandaGripper``) are
the supported way to assemble its shipped Panda MJCF, with its ``robot0_``/``gripper0_`` prefixes.
"""

from __future__ import annotations

import copy
import functools
import os
import sys
import tempfile
import types
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # robosuite is imported only when a scene is composed (quiet_robosuite)
    from robosuite.models import MujocoWorldBase


class _Unused(types.ModuleType):
    """Stands in for an optional robosuite dependency while robosuite imports: `jit` and any
    other decorator pass the function through (robosuite's own ENABLE_NUMBA=False path)."""

    def __getattr__(self, name: str) -> Callable[..., Any]:
        if name.startswith("__"):
            raise AttributeError(name)
        return lambda *args, **kwargs: args[0] if len(args) == 1 and callable(args[0]) and not kwargs else (lambda f: f)


def quiet_robosuite() -> None:
    """Imports robosuite without its import-time warnings about optional extras (a private macro
    file, mink, robosuite_models) that flowbench does not use; later errors still print.

    numba and OpenCV are imported by robosuite's package for its controllers and cameras, which
    composing a model never calls; they cost each worker about 80 MB. They are stubbed for the
    import only and taken out of sys.modules again, so a plugin that imports them gets the real
    ones."""
    import logging

    stubs = {name: _Unused(name) for name in ("numba", "cv2") if name not in sys.modules}
    sys.modules.update(stubs)
    logger = logging.getLogger("robosuite_logs")
    logger.disabled = True
    try:
        import robosuite  # noqa: F401
    finally:
        for name, stub in stubs.items():
            if sys.modules.get(name) is stub:
                del sys.modules[name]
    logger.disabled = False
    logger.setLevel(logging.ERROR)


def _robot_world() -> MujocoWorldBase:
    quiet_robosuite()
    from robosuite.models import MujocoWorldBase
    from robosuite.models.grippers import PandaGripper
    from robosuite.models.robots import Panda

    world = MujocoWorldBase()
    robot = Panda()
    robot.add_gripper(PandaGripper())
    world.merge(robot)
    return world


@functools.lru_cache(maxsize=1)
def _cached_robot_world() -> MujocoWorldBase:
    """The Panda's world, built once per process: robosuite reads and merges its robot and gripper
    files each time it builds one (about 30 ms), and every scene starts from the same one."""
    return _robot_world()


def robot_xml() -> str:
    """The Panda alone, as the scene has it: Pinocchio is built from this same MJCF."""
    return _cached_robot_world().get_xml()


def compose(objects_xml: str) -> str:
    """The full scene MJCF: the Panda merged with the objects fragment (a ``<mujoco>`` document).
    Merging edits the world in place, so each scene merges into a deep copy of the cached one
    (1.5 ms): the same XML, text for text, as a freshly built world gives (`compose_fresh`)."""
    return _merged(copy.deepcopy(_cached_robot_world()), objects_xml)


def compose_fresh(objects_xml: str) -> str:
    """`compose` from a newly built world: the reference the cached one is tested against."""
    return _merged(_robot_world(), objects_xml)


@functools.lru_cache(maxsize=1)
def _bare_world() -> MujocoWorldBase:
    """robosuite's world with no robot: its compiler settings, options and defaults."""
    quiet_robosuite()
    from robosuite.models import MujocoWorldBase

    return MujocoWorldBase()


def objects_alone(objects_xml: str) -> str:
    """The objects fragment in robosuite's world without the Panda: the same compiler settings and
    defaults as the full scene, so each object compiles to the same numbers as it does there
    (envs/mujoco_models.py)."""
    return _merged(copy.deepcopy(_bare_world()), objects_xml)


def _merged(world: MujocoWorldBase, objects_xml: str) -> str:
    from robosuite.models.base import MujocoXML

    fd, path = tempfile.mkstemp(suffix=".xml", prefix="flowbench_objects_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(objects_xml)
        world.merge(MujocoXML(path))
    finally:
        os.unlink(path)
    return world.get_xml()

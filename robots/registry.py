"""Robots by name: ``robots.get("ur5")``, ``robots.names()``.

Built in: the seed 000 PA10-7C (robots/pa10.py) and the URDF arms of robots/data/*.json, whose
URDFs are read at run time from the ``example-robot-data`` package. A server may add robots from
a directory of such JSON files (``load_directory``, SLOSH_ROBOTS_DIR), each naming its URDF file
relative to that directory or by an absolute path.
"""

from __future__ import annotations

import importlib.metadata
import json
import pathlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import replace
from functools import cache

from robots.base import Robot
from robots.pa10 import PA10
from robots.urdf import ArmDescription, CapsuleSpec, Mount, RobotModelError, URDFArm

DATA = pathlib.Path(__file__).parent / "data"


@cache
def example_robot_data() -> pathlib.Path:
    """The share/example-robot-data folder of the installed example-robot-data package."""
    dist = importlib.metadata.distribution("example-robot-data")
    return pathlib.Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))


def description_of(name: str, cfg: dict, urdf_root: pathlib.Path) -> ArmDescription:
    """An ArmDescription from a robots/data-style dict; the URDF path relative to urdf_root."""
    try:
        urdf = (urdf_root / cfg["urdf"]).read_text(encoding="utf-8")
        mount = cfg.get("mount", {})
        return ArmDescription(
            name=name,
            urdf=urdf,
            base_frame=cfg["base_frame"],
            tool_frame=cfg["tool_frame"],
            mount=Mount(tuple(mount.get("xyz", (0, 0, 0))), tuple(mount.get("rpy", (0, 0, 0)))),
            capsules=tuple(
                CapsuleSpec(c["name"], c["frame"], tuple(c["a"]), tuple(c["b"]), c["radius"])
                for c in cfg.get("capsules", ())
            ),
            jerk_limits=tuple(cfg["jerk_limits"]),
            acceleration_limits=(
                tuple(cfg["acceleration_limits"]) if cfg.get("acceleration_limits") else None
            ),
            reference=tuple(cfg["reference"]) if cfg.get("reference") else None,
            locked_joints=tuple(cfg.get("locked_joints", {}).items()),
            limit_sources=tuple(cfg.get("limit_sources", {}).items()),
            segments=cfg.get("segments"),
        )
    except (KeyError, TypeError, OSError) as e:
        raise RobotModelError(f"robot {name}: {type(e).__name__}: {e}", "robot") from None


def _builtin(name: str) -> Callable[[], Robot]:
    def make() -> Robot:
        cfg = json.loads((DATA / f"{name}.json").read_text())
        return URDFArm(description_of(name, cfg, example_robot_data() / "robots"))

    return make


_FACTORIES: dict[str, Callable[[], Robot]] = {"pa10": PA10}
_FACTORIES.update({p.stem: _builtin(p.stem) for p in sorted(DATA.glob("*.json"))})


def load_directory(folder: str | pathlib.Path) -> tuple[str, ...]:
    """Add every NAME.json of ``folder`` as robot NAME (its URDF relative to the folder)."""
    root = pathlib.Path(folder)
    added = []
    for path in sorted(root.glob("*.json")):
        cfg = json.loads(path.read_text())

        def make(name=path.stem, cfg=cfg) -> Robot:
            return URDFArm(description_of(name, cfg, root))

        _FACTORIES[path.stem] = make
        _INSTANCES.pop(path.stem, None)
        added.append(path.stem)
    return tuple(added)


_CUSTOM: OrderedDict[str, Robot] = OrderedDict()
_CUSTOM_LOCK = threading.Lock()
CUSTOM_ROBOTS = 8  # custom robot models kept (each with its NLPs), least recently used evicted


def custom(desc: ArmDescription) -> tuple[Robot, bool]:
    """The robot of a request's own description, one instance per description hash (so that
    its NLP shapes are built once); returns (robot, cached). RobotModelError names the fault."""
    key = desc.digest
    with _CUSTOM_LOCK:
        robot = _CUSTOM.get(key)
        if robot is not None:
            _CUSTOM.move_to_end(key)
            return robot, True
    robot = URDFArm(replace(desc, name=f"{desc.name}-{key[:8]}"))
    with _CUSTOM_LOCK:
        robot = _CUSTOM.setdefault(key, robot)
        while len(_CUSTOM) > CUSTOM_ROBOTS:
            _CUSTOM.popitem(last=False)
    return robot, False


def names() -> tuple[str, ...]:
    return tuple(sorted(_FACTORIES))


_INSTANCES: dict[str, Robot] = {}


def get(name: str) -> Robot:
    """The robot ``name`` (one shared instance); KeyError lists the known names."""
    robot = _INSTANCES.get(name)
    if robot is not None:
        return robot
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise KeyError(f"unknown robot {name!r}; known: {', '.join(names())}") from None
    with _CUSTOM_LOCK:
        return _INSTANCES.setdefault(name, factory())

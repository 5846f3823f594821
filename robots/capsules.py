"""Link capsules that enclose a robot's collision geometry, and the script that writes them.

``python -m robots.capsules`` refits every built-in URDF robot of robots/data/*.json from its
URDF's collision geometry (meshes, cylinders, spheres, boxes; pinocchio loads them) and writes
the ``capsules`` of each file, printing each capsule's size and the largest protrusion of the
geometry beyond it (0 by construction, to the sampling of curved primitives).

Fit of one link (all its collision geometry in the link's frame): the axis is the principal
direction of the points, through the centre of their bounding box across it; for a radius r
each point p at axial t and radial distance d, with a radius rho of its own (a sphere's), needs
the segment to reach t -+ sqrt((r - rho)^2 - d^2); the radius minimising the capsule's volume
over a grid is kept. A capsule is convex, so a mesh (the convex hull of its vertices' triangles)
lies inside once its vertices do; a cylinder's rims are sampled at CIRCLE points and inflated
by the chord sag.
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np

CIRCLE = 96  # samples of a cylinder's rim
DATA = pathlib.Path(__file__).parent / "data"


def fit(
    points: np.ndarray, radii: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """The smallest-volume capsule (over the three principal directions and a grid of radii)
    that contains every ball (points (n, 3) [m], radii (n,) [m], default 0). Returns a, b, r."""
    p = np.asarray(points, dtype=float)
    rho = np.zeros(len(p)) if radii is None else np.asarray(radii, dtype=float)
    _, _, vt = np.linalg.svd(p - p.mean(axis=0), full_matrices=True)
    fits = [_fit_along(p, rho, vt[k], vt[(k + 1) % 3], vt[(k + 2) % 3]) for k in range(3)]
    _, a, b, r = min(fits, key=lambda f: f[0])
    return a, b, r


def _fit_along(p, rho, u, v, w):
    """(volume, a, b, r) of the best capsule along the direction u."""
    # centre across the axis: the middle of the extents (inflated by the ball radii)
    cv = 0.5 * (np.max(p @ v + rho) + np.min(p @ v - rho))
    cw = 0.5 * (np.max(p @ w + rho) + np.min(p @ w - rho))
    origin = cv * v + cw * w
    rel = p - origin
    t = rel @ u
    d = np.linalg.norm(rel - np.outer(t, u), axis=1)
    r_min = float(np.max(d + rho))
    best = None
    for r in np.linspace(r_min, max(2.0 * r_min, r_min + 0.05), 400):
        reach = np.sqrt(np.maximum((r - rho) ** 2 - d**2, 0.0))
        t1, t0 = float(np.max(t - reach)), float(np.min(t + reach))
        length = max(t1 - t0, 0.0)
        volume = math.pi * r**2 * length + 4.0 / 3.0 * math.pi * r**3
        if best is None or volume < best[0]:
            mid = 0.5 * (t0 + t1)
            lo, hi = (t0, t1) if t1 >= t0 else (mid, mid)
            best = (volume, origin + lo * u, origin + hi * u, float(r))
    return best


def protrusion(points, radii, a, b, r) -> float:
    """Largest distance [m] by which a ball sticks out of the capsule (<= 0 inside)."""
    p = np.asarray(points, dtype=float)
    rho = np.zeros(len(p)) if radii is None else np.asarray(radii)
    d = b - a
    u = np.clip((p - a) @ d / max(float(d @ d), 1e-24), 0.0, 1.0)
    dist = np.linalg.norm(p - a - u[:, None] * d, axis=1)
    return float(np.max(dist + rho - r))


def _primitive_points(geom, placement) -> tuple[np.ndarray, np.ndarray]:
    """Points (n, 3) and ball radii (n,) of one collision object, in its parent frame."""
    kind = type(geom).__name__
    rot, pos = placement.rotation, placement.translation
    if kind == "Sphere":
        return pos[None], np.array([geom.radius])
    if kind == "Cylinder":
        ang = np.linspace(0, 2 * math.pi, CIRCLE, endpoint=False)
        sag = geom.radius * (1 / math.cos(math.pi / CIRCLE) - 1)
        ring = np.stack([geom.radius * np.cos(ang), geom.radius * np.sin(ang)], 1) * (1 + sag)
        half = geom.halfLength
        local = np.vstack([np.c_[ring, np.full(CIRCLE, z)] for z in (-half, half)])
    elif kind == "Box":
        h = geom.halfSide
        local = np.array(
            [
                [sx * h[0], sy * h[1], sz * h[2]]
                for sx in (-1, 1)
                for sy in (-1, 1)
                for sz in (-1, 1)
            ]
        )
    elif kind.startswith("BVHModel") or kind == "Convex":
        local = np.asarray(geom.vertices(), dtype=float)
    else:
        raise ValueError(f"collision geometry {kind} is not supported")
    return local @ rot.T + pos, np.zeros(len(local))


def link_geometry(urdf: str, package_dirs: list[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every link's collision geometry as balls in its frame: {frame name: (points, radii)}.
    ``urdf``: the URDF text; meshes are looked up under ``package_dirs``."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    geom = pin.buildGeomFromUrdfString(
        model, urdf, pin.GeometryType.COLLISION, package_dirs=package_dirs
    )
    out: dict[str, list] = {}
    for obj in geom.geometryObjects:
        frame = model.frames[obj.parentFrame]
        if obj.parentJoint != frame.parentJoint:
            raise ValueError(f"{obj.name}: geometry and frame on different joints")
        # obj.placement is in its parent joint's frame; the capsule is kept in the link's frame
        pts, rho = _primitive_points(obj.geometry, frame.placement.inverse() * obj.placement)
        out.setdefault(frame.name, []).append((pts, rho))
    return {
        k: (np.vstack([p for p, _ in v]), np.concatenate([r for _, r in v])) for k, v in out.items()
    }


def fitted(urdf: str, links: list[str], package_dirs: list[str] | None = None) -> list[dict]:
    """A capsule per link of ``links`` that has collision geometry: [{name, frame, a, b,
    radius}] in the link's frame [m]; ValueError names a link whose mesh cannot be loaded."""
    try:
        geometry = link_geometry(urdf, package_dirs or [])
    except (RuntimeError, ValueError) as e:
        raise ValueError(f"the collision geometry could not be loaded ({e}); give capsules") from e
    out = []
    for link in links:
        if link not in geometry:
            continue
        pts, rho = geometry[link]
        a, b, r = fit(pts, rho)
        out.append(
            {
                "name": link,
                "frame": link,
                "a": np.round(a, 6).tolist(),
                "b": np.round(b, 6).tolist(),
                "radius": round(r + 1e-6, 6),
                "protrusion": protrusion(pts, rho, a, b, r),
            }
        )
    return out


def refit(name: str) -> list[dict]:
    """Refit the capsules of robots/data/NAME.json from its URDF's collision geometry."""
    from robots.registry import example_robot_data

    path = DATA / f"{name}.json"
    cfg = json.loads(path.read_text())
    root = example_robot_data()
    urdf = (root / "robots" / cfg["collision_urdf"]).read_text()
    capsules = fitted(urdf, cfg["capsule_links"], [str(root.parent)])
    for c in capsules:
        length = np.linalg.norm(np.subtract(c["b"], c["a"]))
        print(
            f"{name:6s} {c['name']:22s} length {length:.3f} m radius {c['radius']:.3f} m "
            f"largest protrusion {c.pop('protrusion') * 1000:+.3f} mm"
        )
    cfg["capsules"] = capsules
    path.write_text(json.dumps(cfg, indent=2) + "\n")
    return capsules


if __name__ == "__main__":
    for f in sorted(DATA.glob("*.json")):
        refit(f.stem)

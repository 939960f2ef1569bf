"""Catalogue shapes as closed trimesh meshes plus an exact or near-exact convex decomposition.

Every shape is built in its own frame: z up, centre of the bounding box at x = y = 0, lowest
point at z = 0 (the scene format's reference point). Lengths in metres.

Convex shapes (box, cylinder, sphere, capsule, superquadric) are their own single convex part.
Revolved vessels (bottle, mug, bowl, pitcher) are decomposed analytically: the wall is cut into
angular sectors and vertical bands, each sector's piece being convex (its corner hull), the
bottom is a disc, and the handle is a chain of boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

WALL_THICKNESS = 0.005  # metres, for mug, bowl, pitcher
WALL_SECTORS = 12
SECTIONS = 32  # facets around revolved meshes


@dataclass
class ShapeMesh:
    """A closed visual/voxelisation mesh and its convex collision parts, both in the shape frame."""

    mesh: trimesh.Trimesh
    convex_parts: list[trimesh.Trimesh]


def rest_on_origin(mesh: trimesh.Trimesh, parts: list[trimesh.Trimesh]) -> ShapeMesh:
    """Translate mesh and parts together so the mesh's bounding box is centred in x and y and
    its lowest point lies at z = 0 (the scene format's reference point)."""
    lo, hi = mesh.bounds
    offset = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    mesh = mesh.copy()
    mesh.apply_translation(offset)
    moved = []
    for p in parts:
        p = p.copy()
        p.apply_translation(offset)
        moved.append(p)
    return ShapeMesh(mesh, moved)


def _revolved_profile(radius_of_z: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """Closed solid of revolution about z from an outer profile r(z) (both (N,), metres)."""
    line = np.column_stack([np.r_[0.0, radius_of_z, 0.0], np.r_[z[0], z, z[-1]]])
    mesh = trimesh.creation.revolve(line, sections=SECTIONS)
    mesh.fix_normals()
    return mesh


def _open_vessel(outer_r: np.ndarray, z: np.ndarray) -> tuple[trimesh.Trimesh, list]:
    """An open-top vessel (bowl, mug, pitcher) with walls WALL_THICKNESS thick and a floor.

    outer_r, z: (N,) outer profile from bottom to rim. Returns (closed mesh, convex parts).
    """
    t = WALL_THICKNESS
    inner_r = np.maximum(outer_r - t, 1e-4)
    floor = z[0] + t
    keep = z > floor
    inner_z = np.r_[floor, z[keep]]
    inner = np.r_[np.interp(floor, z, inner_r), inner_r[keep]]
    # polygon (r, z): axis bottom -> outer profile up -> rim -> inner profile down -> axis floor
    poly = np.vstack([
        [0.0, z[0]],
        np.column_stack([outer_r, z]),
        np.column_stack([inner[::-1], inner_z[::-1]]),
        [0.0, floor],
    ])
    mesh = trimesh.creation.revolve(poly, sections=SECTIONS)
    mesh.merge_vertices()
    mesh.fix_normals()
    parts = [trimesh.creation.cylinder(radius=float(outer_r[0]), height=t,
                                       sections=SECTIONS).apply_translation([0, 0, z[0] + t / 2])]
    angles = np.linspace(0, 2 * np.pi, WALL_SECTORS + 1)
    for k in range(len(inner_z) - 1):
        z0, z1 = inner_z[k], inner_z[k + 1]
        ro0, ro1 = np.interp(z0, z, outer_r), np.interp(z1, z, outer_r)
        ri0, ri1 = inner[k], inner[k + 1]
        for a0, a1 in zip(angles[:-1], angles[1:], strict=True):
            pts = []
            for a in (a0, a1):
                c, s = np.cos(a), np.sin(a)
                for r, zz in ((ro0, z0), (ro1, z1), (ri0, z0), (ri1, z1)):
                    pts.append([r * c, r * s, zz])
            parts.append(trimesh.convex.convex_hull(np.array(pts)))
    return mesh, parts


def _handle(radius: float, height: float, z_low: float, z_high: float) -> list[trimesh.Trimesh]:
    """A C-shaped handle on the +x side: a chain of boxes from z_low to z_high, (M,) parts."""
    reach = max(0.3 * radius, 0.02)
    thickness = 0.012
    centre_z = (z_low + z_high) / 2
    half = (z_high - z_low) / 2
    parts = []
    angles = np.linspace(-np.pi / 2, np.pi / 2, 6)
    pts = np.column_stack([radius - 0.003 + reach * np.cos(angles),
                           centre_z + half * np.sin(angles)])
    for p0, p1 in zip(pts[:-1], pts[1:], strict=True):
        seg = p1 - p0
        length = float(np.hypot(*seg)) + thickness
        box = trimesh.creation.box(extents=[length, thickness * 1.5, thickness])
        angle = np.arctan2(seg[1], seg[0])
        rot = trimesh.transformations.rotation_matrix(-angle, [0, 1, 0])
        box.apply_transform(rot)
        mid = (p0 + p1) / 2
        box.apply_translation([mid[0], 0.0, mid[1]])
        parts.append(box)
    return parts


def build_shape(shape: str, params: dict) -> ShapeMesh:
    """Build a catalogue shape (see scene-format.md) resting on z = 0, centred in x and y."""
    if shape == "box":
        mesh = trimesh.creation.box(extents=params["size"])
        return rest_on_origin(mesh, [mesh])
    if shape == "cylinder":
        mesh = trimesh.creation.cylinder(radius=params["radius"], height=params["height"],
                                         sections=SECTIONS)
        return rest_on_origin(mesh, [mesh])
    if shape == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=params["radius"])
        return rest_on_origin(mesh, [mesh])
    if shape == "capsule":
        r, length = params["radius"], params["length"]
        mesh = trimesh.creation.capsule(height=max(length - 2 * r, 1e-4), radius=r,
                                        count=[SECTIONS, SECTIONS // 2])
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        return rest_on_origin(mesh, [mesh])
    if shape == "superquadric":
        return rest_on_origin(*_superquadric(params["size"], params["exponents"]))
    if shape == "bottle":
        r, h, nr, nh = (params[k] for k in ("radius", "height", "neck_radius", "neck_height"))
        body_h = max(h - nh, 0.01)
        shoulder = min(0.25 * body_h, r)
        z = np.array([0.0, body_h - shoulder, body_h, h])
        radius = np.array([r, r, nr, nr])
        mesh = _revolved_profile(radius, z)
        body = trimesh.creation.cylinder(radius=r, height=body_h - shoulder, sections=SECTIONS)
        body.apply_translation([0, 0, (body_h - shoulder) / 2])
        cone_pts = []
        for a in np.linspace(0, 2 * np.pi, SECTIONS, endpoint=False):
            c, s = np.cos(a), np.sin(a)
            cone_pts += [[r * c, r * s, body_h - shoulder], [nr * c, nr * s, body_h]]
        shoulder_part = trimesh.convex.convex_hull(np.array(cone_pts))
        neck = trimesh.creation.cylinder(radius=nr, height=nh, sections=SECTIONS)
        neck.apply_translation([0, 0, body_h + nh / 2])
        return rest_on_origin(mesh, [body, shoulder_part, neck])
    if shape == "bowl":
        r, h = params["radius"], params["height"]
        s = np.linspace(0, 1, 4)
        z = h * s
        outer = 0.55 * r + 0.45 * r * np.sqrt(s)
        mesh, parts = _open_vessel(outer, z)
        return rest_on_origin(mesh, parts)
    if shape in ("mug", "pitcher"):
        r, h = params["radius"], params["height"]
        if shape == "mug":
            z = np.array([0.0, h])
            outer = np.array([r, r])
        else:
            s = np.linspace(0, 1, 4)
            z = h * s
            outer = r * (1.0 - 0.18 * s**2)
        mesh, parts = _open_vessel(outer, z)
        if params.get("handle", True):
            rim_r = float(outer[-1])
            handle = _handle(rim_r, h, 0.25 * h, 0.85 * h)
            parts += handle
            mesh = trimesh.boolean.union([mesh, *handle], engine="manifold")
        return rest_on_origin(mesh, parts)
    raise ValueError(f"unknown shape {shape!r}")


def _superquadric(semi_axes, exponents, n: int = 24) -> tuple[trimesh.Trimesh, list]:
    """Convex superellipsoid with semi-axes (a, b, c) and exponents (e1, e2) <= 2."""
    a, b, c = semi_axes
    e1, e2 = exponents
    eta = np.linspace(-np.pi / 2, np.pi / 2, n)
    omega = np.linspace(-np.pi, np.pi, 2 * n, endpoint=False)
    eta, omega = np.meshgrid(eta, omega, indexing="ij")

    def spow(x, e):
        return np.sign(x) * np.abs(x) ** e

    x = a * spow(np.cos(eta), e1) * spow(np.cos(omega), e2)
    y = b * spow(np.cos(eta), e1) * spow(np.sin(omega), e2)
    z = c * spow(np.sin(eta), e1)
    points = np.unique(np.round(np.column_stack([x.ravel(), y.ravel(), z.ravel()]), 9), axis=0)
    mesh = trimesh.convex.convex_hull(points)
    return mesh, [mesh]

"""A small renderer of triangle meshes into an RGB image: an orthographic camera, a light,
the triangles painted far to near with Pillow (matplotlib's own dependency).

matplotlib's 3D Axes spends most of a scene figure's time projecting, sorting and laying out
(about 0.15 s for the paper's 5,120 triangles, and a 3D Axes has no scale bar). Painted here
(about 0.05 s) and shown on a plain Axes with ``imshow``, a scale bar and labels cost nothing.
Triangles are sorted by their centroids' depth (the painter's algorithm): exact for the convex
pieces of a fine mesh, approximate where two surfaces cross.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

__all__ = ["Camera", "render"]

#: the light, in camera coordinates (right, up, towards the viewer): from the upper left
LIGHT = np.array([-0.35, 0.5, 0.79]) / np.linalg.norm([-0.35, 0.5, 0.79])
#: the mesh's edges are drawn in the face's colour times this
EDGE_DARKENING = 0.8


@dataclass(frozen=True)
class Camera:
    """An orthographic view: ``view`` = (elevation, azimuth) in degrees (matplotlib's
    convention), looking at ``centre``; ``scale`` pixels per scene unit; image ``width`` x
    ``height`` pixels."""

    view: tuple[float, float]
    centre: np.ndarray
    scale: float
    width: int
    height: int

    @classmethod
    def fit(cls, points: np.ndarray, view, width: int, height: int, margin: float = 0.04):
        """The camera that shows all of ``points`` (n, 3) with ``margin`` (a share of the image)
        left free on each side."""
        flat = cls._axes(view)[:2] @ np.asarray(points, dtype=float).reshape(-1, 3).T
        lo, hi = flat.min(axis=1), flat.max(axis=1)
        span = np.maximum(hi - lo, 1e-12)
        scale = float(min(width * (1 - 2 * margin) / span[0], height * (1 - 2 * margin) / span[1]))
        middle = (lo + hi) / 2.0
        centre = cls._axes(view)[:2].T @ middle  # a point projecting to the middle
        return cls(tuple(map(float, view)), centre, scale, int(width), int(height))

    @staticmethod
    def _axes(view) -> np.ndarray:
        """Rows: the screen's right, up and towards-the-viewer unit vectors in scene space."""
        elevation, azimuth = np.radians(view[0]), np.radians(view[1])
        right = [-np.sin(azimuth), np.cos(azimuth), 0.0]
        up = [-np.sin(elevation) * np.cos(azimuth), -np.sin(elevation) * np.sin(azimuth),
              np.cos(elevation)]  # fmt: skip
        towards = [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                   np.sin(elevation)]  # fmt: skip
        return np.array([right, up, towards])

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """``(n, 3)`` scene points -> ``(n, 3)``: column, row (down) in pixels and the distance
        towards the viewer (larger is nearer)."""
        local = (np.asarray(points, dtype=float).reshape(-1, 3) - self.centre) @ self._axes(
            self.view
        ).T
        column = self.width / 2 + self.scale * local[:, 0]
        row = self.height / 2 - self.scale * local[:, 1]
        return np.stack((column, row, local[:, 2]), axis=1)

    def normals(self, points: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """Unit normals of the triangles in camera coordinates (right, up, towards)."""
        tri = np.asarray(points, dtype=float)[faces] @ self._axes(self.view).T
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def render(points: np.ndarray, faces: np.ndarray, colours: np.ndarray, camera: Camera, *,
           back_shade: float = 0.55, edges: bool = True,
           ambient: float = 0.3) -> np.ndarray:  # fmt: skip
    """The triangles ``points[faces]`` painted far to near: ``(height, width, 4)`` uint8 RGBA,
    opaque white where nothing is drawn (RGBA: matplotlib shows it without converting it).

    Parameters
    ----------
    points : (n, 3) float
    faces : (f, 3) int
    colours : (f, 3) float in [0, 1]
        One colour per face, shaded by a light from the upper left (both sides lit).
    camera : Camera
    back_shade : float
        Faces seen from behind (the inside of a closed surface that a cut-away opens) are
        darkened by this factor.
    edges : bool
        Outline the triangles (the mesh) in a darker shade of their colour.
    ambient : float
        The light every face gets; the rest, ``1 - ambient``, by its angle to the light (a
        higher ambient keeps colours that carry values readable).
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    colours = np.asarray(colours, dtype=float).reshape(-1, 3)
    image = Image.new("RGBA", (camera.width, camera.height), "white")
    if not len(faces):
        return np.asarray(image)
    corners = camera.pixels(points)[faces]  # (f, 3, 3)
    normal = camera.normals(points, faces)
    shade = ambient + (1.0 - ambient) * np.abs(normal @ LIGHT)
    shade = np.where(normal[:, 2] >= 0, shade, shade * back_shade)  # < 0: seen from inside
    fill = np.clip(colours * shade[:, None] * 255.0, 0, 255).astype(np.uint8)
    outline = (fill * EDGE_DARKENING).astype(np.uint8) if edges else fill
    opaque = np.full((len(fill), 1), 255, dtype=np.uint8)
    fill, outline = np.hstack((fill, opaque)), np.hstack((outline, opaque))
    draw = ImageDraw.Draw(image)
    xy = corners[:, :, :2].tolist()
    fills, outlines = list(map(tuple, fill.tolist())), list(map(tuple, outline.tolist()))
    for f in np.argsort(corners[:, :, 2].mean(axis=1), kind="stable").tolist():
        draw.polygon(xy[f], fill=fills[f], outline=outlines[f])
    return np.asarray(image)

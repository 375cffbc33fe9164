"""Camera and light projection matrices (numpy, row-major: clip = M @ [x, y, z, 1])."""

from __future__ import annotations

import math

import numpy as np


def look_at(eye, target, up) -> np.ndarray:
    """World -> view matrix (right-handed, camera looks down -Z)."""
    eye, target, up = (np.asarray(a, np.float64) for a in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    if abs(np.dot(f, up / np.linalg.norm(up))) > 0.999:
        up = np.array([0.0, 0.0, 1.0]) if abs(f[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic(left, right, bottom, top, near, far) -> np.ndarray:
    m = np.eye(4)
    m[0, 0] = 2 / (right - left)
    m[1, 1] = 2 / (top - bottom)
    m[2, 2] = -2 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


class View:
    """A camera pose + lens for one frame: matrices and clip planes fitted to the scene bounds."""

    def __init__(self, position, target, up, fov_y: float, aspect: float, bounds, jitter_ndc=(0.0, 0.0)):
        self.position = np.asarray(position, np.float64)
        self.target = np.asarray(target, np.float64)
        self.up = np.asarray(up, np.float64)
        self.fov_y = float(fov_y)
        self.aspect = float(aspect)
        lo, hi = bounds
        centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
        dist = float(np.linalg.norm(centre - self.position))
        self.far = max(dist + radius, 1e-3) * 1.01
        self.near = max(self.far * 1e-4, min(0.01 * radius, 0.05))
        self.view = look_at(self.position, self.target, self.up)
        self.proj = perspective(self.fov_y, self.aspect, self.near, self.far)
        if jitter_ndc[0] or jitter_ndc[1]:  # a sub-pixel shift of the image (NDC units) after the divide
            shift = np.eye(4)
            shift[0, 3], shift[1, 3] = jitter_ndc
            self.proj = shift @ self.proj
        self.view_proj = self.proj @ self.view
        self.inv_view_proj = np.linalg.inv(self.view_proj)

    def project(self, points: np.ndarray, width: int, height: int) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2), x right, y down (top row 0), centres at .5."""
        p = np.c_[np.asarray(points, np.float64), np.ones(len(points))] @ self.view_proj.T
        ndc = p[:, :2] / p[:, 3:4]
        x = (ndc[:, 0] * 0.5 + 0.5) * width
        y = (1.0 - (ndc[:, 1] * 0.5 + 0.5)) * height
        return np.c_[x, y]


def directional_light_matrix(direction, bounds) -> tuple[np.ndarray, float]:
    """Orthographic view-projection for a directional light enclosing the scene's bounding sphere.

    Returns (matrix, width of the square footprint in metres).
    """
    lo, hi = bounds
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3) * 1.01
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    eye = centre + d * radius * 2.0
    up = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    view = look_at(eye, centre, up)
    proj = orthographic(-radius, radius, -radius, radius, radius * 0.5, radius * 3.5)
    return proj @ view, 2 * radius


def spot_light_matrix(position, direction, cutoff_deg, bounds) -> np.ndarray:
    lo, hi = bounds
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)
    centre = (lo + hi) / 2
    far = float(np.linalg.norm(centre - position)) + radius * 1.1
    near = max(far * 1e-3, 0.02)
    d = np.asarray(direction, np.float64)
    up = np.array([0.0, 1.0, 0.0]) if abs(d[1] / np.linalg.norm(d)) < 0.99 else np.array([0.0, 0.0, 1.0])
    view = look_at(position, np.asarray(position) + d, up)
    return perspective(min(2 * cutoff_deg + 2.0, 170.0), 1.0, near, far) @ view

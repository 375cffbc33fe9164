"""Camera and light projection matrices (numpy, row-major: clip = M @ [x, y, z, 1])."""

from __future__ import annotations

import math

import numpy as np

FOV_DEG = (1.0, 179.0)  # the vertical field of view a camera may have, from a flag, a scene file or a path


UP_ALONG_VIEW = 1e-6  # |view x up| under this x |up| (view a unit vector): no image up (the sine of 0.2 arc seconds)


def up_along_view(view, up) -> bool:
    """Whether `up` is parallel to the direction `view` (either need not be unit): the one case
    where it gives no image up. The loader and the camera flags refuse it; look_at makes one up
    only then (it did within 2.6 degrees, where the up still gives one: a camera 0.2 m off
    straight down from 5 m, under the default up, was drawn upside down against one 0.5 m off)."""
    view, up = np.asarray(view, np.float64), np.asarray(up, np.float64)
    return bool(np.linalg.norm(np.cross(view / np.linalg.norm(view), up)) < UP_ALONG_VIEW * max(np.linalg.norm(up), 1e-300))


def look_at(eye, target, up) -> np.ndarray:
    """World -> view matrix (right-handed, camera looks down -Z)."""
    eye, target, up = (np.asarray(a, np.float64) for a in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    if up_along_view(f, up):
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


def _look_at_rows(eye: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """look_at for N poses at once: eye, forward (need not be unit) and up are (N, 3); (N, 4, 4)."""
    f = forward / np.linalg.norm(forward, axis=1, keepdims=True)
    u0 = up / np.linalg.norm(up, axis=1, keepdims=True)
    near_up = np.linalg.norm(np.cross(f, u0), axis=1) < UP_ALONG_VIEW  # look_at's fallback up for a view along up
    if np.any(near_up):
        up = up.copy()
        up[near_up] = np.where((np.abs(f[near_up, 2]) < 0.9)[:, None], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    s = np.cross(f, up)
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    u = np.cross(s, f)
    m = np.zeros((len(eye), 4, 4))
    m[:, 0, :3], m[:, 1, :3], m[:, 2, :3], m[:, 3, 3] = s, u, -f, 1.0
    m[:, :3, 3] = -np.einsum("nij,nj->ni", m[:, :3, :3], eye)
    return m


def _light_up(d: np.ndarray) -> np.ndarray:
    """The up vector of a light's map looking along the rows of d: +Y, or +Z when d is within ~8
    degrees of vertical."""
    vertical = np.abs(d[:, 1] / np.linalg.norm(d, axis=1)) >= 0.99
    return np.where(vertical[:, None], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])


def directional_light_matrices(directions, bounds) -> tuple[np.ndarray, float]:
    """Orthographic view-projections (N, 4, 4) for directional lights along the rows of
    `directions` (N, 3), each enclosing the scene's bounding sphere, and the width of their square
    footprint in metres. (One numpy evaluation for all: a sky of 32 dome lights took ~5 ms a frame
    one matrix at a time.)"""
    lo, hi = bounds
    centre = (np.asarray(lo, np.float64) + hi) / 2
    radius = max(float(np.linalg.norm(np.asarray(hi, np.float64) - lo)) / 2, 1e-3) * 1.01
    d = np.asarray(directions, np.float64).reshape(-1, 3)
    if not len(d):
        return np.zeros((0, 4, 4)), 2 * radius
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    eye = centre + d * radius * 2.0
    view = _look_at_rows(eye, centre - eye, _light_up(d))
    proj = orthographic(-radius, radius, -radius, radius, radius * 0.5, radius * 3.5)
    return proj @ view, 2 * radius


SPOT_MAP_MAX_FOV_DEG = 170.0  # one perspective map is at most this wide


def spot_map_fov_deg(cutoff_deg):
    """A spot map's field of view (degrees) for a cone of `cutoff_deg` (scalar or array): 2
    cutoff + 2 degrees, at most SPOT_MAP_MAX_FOV_DEG."""
    return np.minimum(2 * np.asarray(cutoff_deg, np.float64) + 2.0, SPOT_MAP_MAX_FOV_DEG)


def spot_light_matrices(positions, directions, cutoffs_deg, bounds, ups=None) -> np.ndarray:
    """Perspective view-projections (N, 4, 4) for spot lights at the rows of `positions` looking
    along `directions` (N, 3), a field of view of spot_map_fov_deg(cutoff) each, their far
    planes past the scene's bounding sphere and their near planes at a thousandth of that. ups:
    the maps' up vectors (N, 3), _light_up's by default."""
    lo, hi = bounds
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)
    centre = (lo + hi) / 2
    pos = np.asarray(positions, np.float64).reshape(-1, 3)
    if not len(pos):
        return np.zeros((0, 4, 4))
    d = np.asarray(directions, np.float64).reshape(-1, 3)
    far = np.linalg.norm(centre - pos, axis=1) + radius * 1.1
    # a ratio, not a length: a fixed 2 cm left out a blocker a centimetre from the light (an
    # emitter's fixture, a lamp shade) and, in a scene of centimetres, the whole scene
    near = far * 1e-3
    view = _look_at_rows(pos, d, _light_up(d) if ups is None else np.asarray(ups, np.float64).reshape(-1, 3))
    fov = spot_map_fov_deg(np.broadcast_to(np.asarray(cutoffs_deg, np.float64), far.shape))
    f = 1.0 / np.tan(np.radians(fov) / 2)
    proj = np.zeros((len(pos), 4, 4))
    proj[:, 0, 0] = proj[:, 1, 1] = f
    proj[:, 2, 2] = (far + near) / (near - far)
    proj[:, 2, 3] = 2 * far * near / (near - far)
    proj[:, 3, 2] = -1.0
    return proj @ view

"""A synthetic-photo renderer for the measure tests, independent of moldgen.measure: its own
scene, its own pinhole projection with radial distortion, its own silhouette, its own marker
drawing. Nothing here imports moldgen.measure.

Scene (mm): the actuator's axis is the world z axis, the axis plane is y = 0 (x to the right,
z up); the camera stands at y = -D in front of the actuator, (dx, dz) off its centre, and is
turned about its own centre by yaw, pitch and roll. The body is rendered as the union of its
diametral sections at many azimuths (each a filled polygon), which is its silhouette; the
marker (ArUco 4x4_50, cells from OpenCV's dictionary) lies in the plane y = 0 beside it on a
white card. Radial distortion k1 (OpenCV's convention: on image coordinates normalised by the
focal length) is applied to every projected vertex (edges densified), then the picture is
drawn 4-8x supersampled (Pillow's polygon fill, anti-aliased; 56 samples per mm: 4x at 7 px/mm leaves a slope error of ~0.4 deg on a short edge
at a slope of 1:3 to the pixel grid, where the coverage steps beat with the edge), blurred,
noised and JPEG-encoded (OpenCV's encoder).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np



# --- bodies -------------------------------------------------------------------------------
def cap_section(phi_deg: float, R0: float, t: float, n: int = 200) -> np.ndarray:
    """Diametral section of a plate of thickness t whose mid-surface is a spherical cap of arc
    half-length R0 and rim slope phi (positive: top convex); rim faces along the normals.
    Closed polygon (s, z), apex of the mid-surface at z = 0."""
    phi = math.radians(phi_deg)
    sgn = 1.0 if phi >= 0 else -1.0
    a = abs(phi)
    beta = np.linspace(-1.0, 1.0, n) * a if a > 1e-9 else np.linspace(-1.0, 1.0, n)
    if a > 1e-9:
        rho = R0 / a
        top = np.c_[(rho + t / 2) * np.sin(beta), (rho + t / 2) * np.cos(beta) - rho]
        bot = np.c_[(rho - t / 2) * np.sin(beta), (rho - t / 2) * np.cos(beta) - rho]
    else:
        s = beta * R0
        top = np.c_[s, np.full(n, t / 2)]
        bot = np.c_[s, np.full(n, -t / 2)]
    poly = np.r_[top, bot[::-1]]
    poly[:, 1] *= sgn
    return poly


def cap_truth(phi_deg: float, R0: float, t: float) -> dict:
    """phi (the rim face's rotation) and the convex face's rise above its rim corners."""
    a = abs(math.radians(phi_deg))
    rise = (R0 / a + t / 2) * 2 * math.sin(a / 2) ** 2 if a > 1e-12 else 0.0
    return {"phi_deg": phi_deg, "dome_height_mm": math.copysign(rise, phi_deg),
            "convex_face": "top" if phi_deg > 0 else "bottom"}


def axisymmetric(section: np.ndarray):
    return lambda theta: section


def rings_of(section: np.ndarray, step: float = 1.0, frac: float = 0.0) -> list:
    """Circles (r, z) at the section's vertices with r >= frac of the largest (densified)."""
    sec = densify(section, step)
    rmax = np.max(np.abs(sec[:, 0]))
    return [(float(s), float(z)) for s, z in sec if s >= frac * rmax]


def cylindrical(kappa: float, R: float, t: float, n: int = 200):
    """A disk of radius R bent into a cylinder about the y axis (curvature kappa, mid-surface
    z = -kappa x^2 / 2, thickness t vertical): its diametral section at azimuth theta."""
    def section(theta):
        s = np.linspace(-R, R, n)
        x = s * math.cos(theta)
        zm = -0.5 * kappa * x ** 2
        return np.r_[np.c_[s, zm + t / 2], np.c_[s, zm - t / 2][::-1]]
    return section


def densify(poly: np.ndarray, step: float) -> np.ndarray:
    """The closed polygon with its edges cut into pieces of at most ``step``."""
    nxt = np.roll(poly, -1, axis=0)
    k = np.maximum(1, np.ceil(np.linalg.norm(nxt - poly, axis=1) / step).astype(int))
    idx = np.repeat(np.arange(len(poly)), k)
    frac = np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)
    frac = (frac / np.repeat(k, k))[:, None]
    return poly[idx] + (nxt[idx] - poly[idx]) * frac


# --- camera ----------------------------------------------------------------------------------
def _rot(axis: str, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass
class Camera:
    width: int
    height: int
    f_px: float
    centre: np.ndarray           # world mm
    R: np.ndarray                # world -> camera rotation
    k1: float = 0.0

    def project(self, X: np.ndarray) -> np.ndarray:
        Xc = (X - self.centre) @ self.R.T
        xn, yn = Xc[:, 0] / Xc[:, 2], Xc[:, 1] / Xc[:, 2]
        r2 = xn ** 2 + yn ** 2
        g = 1.0 + self.k1 * r2
        return np.c_[self.f_px * xn * g + (self.width - 1) / 2,
                     self.f_px * yn * g + (self.height - 1) / 2]


def camera(width, height, f_px, target, D, yaw=0.0, pitch=0.0, roll=0.0, dx=0.0, dz=0.0,
           k1=0.0) -> Camera:
    # base: camera x = world x, camera y = -world z (image down), camera z = world y (forward)
    base = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    R = _rot("z", roll) @ _rot("x", pitch) @ _rot("y", yaw) @ base
    C = np.array([target[0] + dx, -D, target[1] + dz])
    return Camera(width, height, f_px, C, R, k1)


# --- scene -----------------------------------------------------------------------------------
@dataclass
class Scene:
    body: object                 # theta -> closed section polygon (s, z)
    marker_mm: float = 30.0
    marker_at: tuple = (0.0, 0.0)   # (x, z) of the marker's centre in the plane y = 0
    marker_id: int = 7
    actuator_grey: float = 55.0
    card_grey: float = 200.0
    white: float = 240.0
    black: float = 25.0
    view_deg: float = 0.0        # the body turned about its axis (a second view: +90)
    n_theta: int = 180
    #: azimuths of the diametral sections, about the view's plane
    theta_half_range_deg: float = 90.0
    #: (r, z) circles of the body's surface drawn filled (an axisymmetric body): the union of
    #: diametral sections leaves slits between neighbouring azimuths where the silhouette is
    #: made by a circle (the rim's lowest circle, the chord); every circle of the surface is in
    #: the body's silhouette, and so is the inside of its projection for these shapes (the
    #: view being near edge-on, each projects to a thin band across the silhouette).
    rings: list = field(default_factory=list)


def marker_cells(marker_id: int) -> np.ndarray:
    import cv2

    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    img = cv2.aruco.generateImageMarker(d, marker_id, 6, borderBits=1)
    return img > 127        # 6x6, True = white, row 0 at the top


def render(scene: Scene, cam: Camera, *, blur=1.0, noise=3.0, quality=90, seed=0,
           draw_marker=True, path=None) -> bytes:
    """JPEG bytes (also written to ``path`` if given)."""
    from PIL import Image, ImageDraw
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    polys = []                   # (pixel polygon, grey)
    if draw_marker:
        s = scene.marker_mm
        cell = s / 6
        mx, mz = scene.marker_at
        m = s / 2 + 1.5 * cell
        card = densify(np.array([[mx - m, mz + m], [mx + m, mz + m], [mx + m, mz - m],
                                 [mx - m, mz - m]]), 1.0)
        polys.append((card, scene.white))
        bits = marker_cells(scene.marker_id)
        for i in range(6):
            for j in range(6):
                if not bits[i, j]:
                    x0, z0 = mx - s / 2 + j * cell, mz + s / 2 - i * cell
                    q = densify(np.array([[x0, z0], [x0 + cell, z0], [x0 + cell, z0 - cell],
                                          [x0, z0 - cell]]), cell / 4)
                    polys.append((q, scene.black))
        polys = [(cam.project(np.c_[p[:, 0], np.zeros(len(p)), p[:, 1]]), g) for p, g in polys]
    body = []
    hr = math.radians(scene.theta_half_range_deg)
    for th in np.linspace(-hr, hr, scene.n_theta, endpoint=hr < math.pi / 2 - 1e-9):
        sec = densify(scene.body(th), 0.5)
        a = th + math.radians(scene.view_deg)
        X = np.c_[sec[:, 0] * math.cos(a), sec[:, 0] * math.sin(a), sec[:, 1]]
        body.append(cam.project(X))
    ang = np.linspace(0.0, 2 * math.pi, 180, endpoint=False)
    for r, z in scene.rings:
        X = np.c_[r * np.cos(ang), r * np.sin(ang), np.full(len(ang), z)]
        body.append(cam.project(X))
    allp = np.vstack([p for p, _ in polys] + body)
    x0, y0 = np.floor(allp.min(axis=0)).astype(int) - 8
    x1, y1 = np.ceil(allp.max(axis=0)).astype(int) + 8
    if x0 < 0 or y0 < 0 or x1 >= cam.width or y1 >= cam.height:
        raise ValueError("scene leaves the frame")
    # supersampling: 8x at 7 px/mm, less where the photo is finer (the coverage steps' slope
    # error falls with the pixel size; the canvas grows with its square)
    SS = int(np.clip(math.ceil(56.0 / (cam.f_px / abs(cam.centre[1]))), 4, 8))
    W, H = (x1 - x0) * SS, (y1 - y0) * SS
    canvas = Image.new("L", (W, H), int(round(scene.card_grey)))
    draw = ImageDraw.Draw(canvas)

    def xy(p):
        return ((p - [x0, y0] + 0.5) * SS - 0.5).ravel().tolist()
    for p, g in polys:
        draw.polygon(xy(p), fill=int(round(g)))
    for p in body:
        draw.polygon(xy(p), fill=int(round(scene.actuator_grey)))
    a = np.asarray(canvas).reshape(H, W // SS, SS).sum(axis=2, dtype=np.uint16)
    crop = a.reshape(H // SS, SS, W // SS).sum(axis=1, dtype=np.uint32).astype(np.float32)
    crop /= SS * SS
    img = np.full((cam.height, cam.width), scene.card_grey, dtype=np.float32)
    img[y0:y1, x0:x1] = crop
    if blur > 0:    # the card is uniform: blurring the drawn crop (and a margin) is enough
        m = int(math.ceil(4 * blur)) + 2
        ya, yb, xa, xb = max(0, y0 - m), y1 + m, max(0, x0 - m), x1 + m
        img[ya:yb, xa:xb] = gaussian_filter(img[ya:yb, xa:xb], blur, mode="nearest")
    img += rng.standard_normal(img.shape, dtype=np.float32) * np.float32(noise)
    import cv2

    ok, enc = cv2.imencode(".jpg", np.clip(np.round(img), 0, 255).astype(np.uint8),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    data = enc.tobytes()
    if path is not None:
        with open(path, "wb") as fh:
            fh.write(data)
    return data


def random_case(rng: np.random.Generator) -> dict:
    """One random edge-on render of a cap within the issue's faults."""
    phi = float(rng.uniform(5.0, 72.0)) * (1 if rng.random() < 0.75 else -1)
    R0 = float(rng.uniform(20.0, 40.0))
    t = float(rng.uniform(5.0, 10.0))
    width = int(rng.integers(2000, 4001))
    height = int(round(width * 2 / 3))
    D = float(rng.uniform(400.0, 800.0))
    marker = 30.0
    gap = 16.0           # rim to the marker's edge (the card's margin is 1.5 cells of it)
    mx = R0 + t + gap + marker / 2
    # the scene (actuator + marker) spans ~2 R0 + gap + 1.5 marker: frame it at 45-65 % of the
    # width, allowing for an 8 deg turn of the camera
    scene_w = 2 * R0 + t + gap + 1.5 * marker + 8
    frac = float(rng.uniform(0.45, 0.6))
    f = frac * width * D / scene_w
    # the camera may turn by up to 8 deg and keep the scene in the frame: horizontally the
    # scene's half-width, vertically its half-height (marker card ~ 0.7 marker, dome) aside
    half_h = (0.75 * marker + 0.5 * R0 + t) * f / D
    max_yaw = math.degrees(math.atan((0.5 - frac / 2 - 0.02) * width / f))
    max_pitch = math.degrees(math.atan((0.5 * height - half_h - 0.02 * height) / f))
    lim = min(8.0, max_yaw, max_pitch)
    yaw = float(rng.uniform(-lim, lim))
    pitch = float(rng.uniform(-lim, lim))
    roll = float(rng.uniform(-3.0, 3.0))
    k1 = float(rng.uniform(-0.04, 0.0))
    cam = camera(width, height, f, target=(mx / 2, 0.0), D=D, yaw=yaw, pitch=pitch,
                 roll=roll, dx=float(rng.uniform(-2, 2)), dz=float(rng.uniform(-2, 2)), k1=k1)
    sec = cap_section(phi, R0, t)
    scene = Scene(body=axisymmetric(sec), marker_mm=marker, rings=rings_of(sec),
                  marker_at=(mx, 0.0), marker_id=int(rng.integers(0, 50)))
    return {"scene": scene, "camera": cam, "truth": cap_truth(phi, R0, t),
            "blur": float(rng.uniform(0.8, 2.0)), "noise": float(rng.uniform(2.0, 6.0)),
            "quality": int(rng.integers(75, 96)), "R0": R0, "t": t, "D": D,
            "yaw": yaw, "pitch": pitch, "k1": k1, "width": width}


def fe_section(loop) -> np.ndarray:
    """The diametral section (s, z) of an FE outline loop ((r...), (z...)) of a solid disk
    (bottom from the axis to the rim, the rim, the top back to the axis, the axis)."""
    r, z = (np.asarray(v, dtype=float) for v in loop)
    top = next(i for i in range(1, len(r)) if r[i] < 1e-9)
    half = np.c_[r[: top + 1], z[: top + 1]]
    mirror = np.c_[-half[-2:0:-1, 0], half[-2:0:-1, 1]]
    return np.r_[half, mirror]


def framed_camera(R: float, t: float, width: int = 3000, D: float = 600.0, frac: float = 0.5,
                  marker: float = 30.0, gap: float = 16.0, **kw):
    """A camera framing an actuator of radius ~R and a marker beside it; (camera, marker x)."""
    mx = R + t + gap + marker / 2
    f = frac * width * D / (2 * R + t + gap + 1.5 * marker + 8)
    return camera(width, int(round(width * 2 / 3)), f, target=(mx / 2, 0.0), D=D, **kw), mx

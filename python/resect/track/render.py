"""Rendered test sequences: the markers of a map (and its ChArUco board) imaged through a pinhole camera at known
poses, with blur, pixel noise and occluding blocks. Seeded: the same seed gives the same frames."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..camera import Camera
from ..pose import Pose
from . import _opencv
from .markers import Charuco, Marker, MarkerMap

_F64 = NDArray[np.float64]
_F32 = NDArray[np.float32]


@dataclass(frozen=True)
class RenderSettings:
    """How frames are rendered: the image size and focal length (px) of the pinhole camera, supersampling (each
    pixel is the mean of ``supersample``² samples), the background, the Gaussian blur (px) and pixel noise (gray
    levels, of 255), the share of frames with an occluding block over a corner of one marker and the block's side
    as a share of that marker's side in the image."""

    width: int = 640
    height: int = 480
    focal_px: float = 600.0
    supersample: int = 3
    background: Literal["textured", "plain"] = "textured"
    blur_sigma_px: float = 0.7
    noise_sigma: float = 2.0
    occlusion_rate: float = 0.0
    occlusion_size: float = 0.45
    marker_pixels: int = 96

    def camera(self) -> Camera:
        """The pinhole camera of the frames, principal point at the image centre."""
        return Camera.pinhole(self.focal_px, self.focal_px, (self.width - 1) / 2, (self.height - 1) / 2,
                              self.width, self.height)


@dataclass
class RenderedSequence:
    """Frames (8-bit gray) with the true pose (object -> camera) of each, the camera and the map; per frame the
    markers fully in view and the markers an occluding block covers."""

    frames: list[NDArray[np.uint8]]
    poses: list[Pose]
    camera: Camera
    marker_map: MarkerMap
    visible: list[tuple[int, ...]] = field(default_factory=list)
    occluded: list[tuple[int, ...]] = field(default_factory=list)
    fps: float = 30.0


def _look_at(center: _F64, target: _F64, up: _F64, roll_rad: float) -> Pose:
    """The pose of a camera at ``center`` looking at ``target``, its image y axis along ``-up`` (the object
    upright in the image), turned by ``roll_rad`` about the line of sight."""
    z = target - center
    z /= np.linalg.norm(z)
    y = -up + (up @ z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    x, y = c * x + s * y, -s * x + c * y
    return Pose.from_center(np.vstack([x, y, z]), center)


def front_and_up(marker_map: MarkerMap) -> tuple[_F64, _F64]:
    """The direction the map's printed faces look to on average (a marker's +z, a ChArUco board's -z) and the
    upward direction of its first face (a marker's +y, a board's -y), orthogonal to it."""
    faces = [(m.R[:, 2], m.R[:, 1]) for m in marker_map.markers]
    if marker_map.charuco is not None:
        faces.append((-marker_map.charuco.R[:, 2], -marker_map.charuco.R[:, 1]))
    front = np.sum([f for f, _ in faces], axis=0)
    front = front / np.linalg.norm(front) if np.linalg.norm(front) > 1e-9 else faces[0][0]
    up = faces[0][1] - (faces[0][1] @ front) * front
    if np.linalg.norm(up) < 1e-9:  # the first face looks sideways: any direction across the front will do
        up = np.cross(front, [1.0, 0.0, 0.0]) if abs(front[0]) < 0.9 else np.cross(front, [0.0, 1.0, 0.0])
    return front, up / np.linalg.norm(up)


def orbit_poses(n_frames: int, rng: np.random.Generator, target: _F64, distance: float,
                max_tilt_deg: float = 45.0, max_roll_deg: float = 20.0, front: _F64 | None = None,
                up: _F64 | None = None) -> list[Pose]:
    """A smooth camera path in front of the object (on the side of ``front``, default +z): the camera looks at
    ``target`` from ``distance`` (varying by 20 %), tilted from ``front`` by up to ``max_tilt_deg``, at a slowly
    turning azimuth and roll about the upright (``up``, default +y); phases and rates drawn from ``rng``."""
    n = np.array([0.0, 0.0, 1.0]) if front is None else np.asarray(front, dtype=np.float64)
    v = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, dtype=np.float64)
    u = np.cross(v, n)
    k = np.arange(n_frames) / max(n_frames - 1, 1)
    p = rng.uniform(0, 2 * np.pi, size=4)
    rate = rng.uniform(0.6, 1.4, size=4)
    tilt = np.radians(max_tilt_deg) * (0.55 + 0.45 * np.sin(2 * np.pi * rate[0] * k + p[0]))
    azimuth = p[1] + 2 * np.pi * rate[1] * k
    dist = distance * (1.0 + 0.2 * np.sin(2 * np.pi * rate[2] * k + p[2]))
    roll = np.radians(max_roll_deg) * np.sin(2 * np.pi * rate[3] * k + p[3])
    poses = []
    for th, ph, d, r in zip(tilt, azimuth, dist, roll):
        direction = np.sin(th) * (np.cos(ph) * u + np.sin(ph) * v) + np.cos(th) * n
        poses.append(_look_at(target + d * direction, target, v, float(r)))
    return poses


def _supersampled_K(settings: RenderSettings) -> _F64:
    """The calibration matrix of the supersampled image: a pixel centre x of the frame is s (x + 0.5) - 0.5 there
    (pixel centres at integers in both), so that averaging s x s blocks gives the frame."""
    s, f = settings.supersample, settings.focal_px
    cx, cy = (settings.width - 1) / 2, (settings.height - 1) / 2
    return np.array([[s * f, 0.0, s * (cx + 0.5) - 0.5], [0.0, s * f, s * (cy + 0.5) - 0.5], [0.0, 0.0, 1.0]])


def _plane_homography(K: _F64, pose: Pose, R_plane: _F64, t_plane: _F64, face: float = 1.0) -> _F64 | None:
    """The homography from the z = 0 plane of a frame placed on the object by (R_plane, t_plane) to the image,
    or None when the plane turns its back to the camera (its printed face looks along ``face`` times its z)."""
    R = pose.R @ R_plane
    t = pose.R @ t_plane + pose.t
    if face * (R[:, 2] @ t) >= 0:  # the face's normal points away from the camera: its back is seen
        return None
    return K @ np.column_stack([R[:, 0], R[:, 1], t])


def _marker_texture(marker: Marker, dictionary: str, pixels: int) -> tuple[_F32, _F64]:
    """A marker's image with a white quiet zone, and the map from its pixels to the marker frame (y up)."""
    cv2 = _opencv.cv2()
    margin = max(pixels // 5, 2)
    image = cv2.aruco.generateImageMarker(_opencv.dictionary(dictionary), marker.id, pixels)
    texture = np.pad(image, margin, constant_values=255).astype(np.float32)
    # the black square spans pixel edges margin - 0.5 .. margin + pixels - 0.5 (centres at integers)
    a = marker.size / pixels
    offset = (margin - 0.5) * a
    to_marker = np.array([[a, 0.0, -offset - marker.size / 2], [0.0, -a, offset + marker.size / 2],
                          [0.0, 0.0, 1.0]])
    return texture, to_marker


def _board_texture(board: Charuco, pixels_per_square: int) -> tuple[_F32, _F64]:
    """A ChArUco board's image and the map from its pixels to the board frame (OpenCV's: y down)."""
    aruco = _opencv.cv2().aruco
    cv_board = aruco.CharucoBoard((board.squares_x, board.squares_y), board.square_length, board.marker_length,
                                  _opencv.dictionary(board.dictionary))
    size = (board.squares_x * pixels_per_square, board.squares_y * pixels_per_square)
    image = cv_board.generateImage(size, marginSize=0, borderBits=1)
    a = board.square_length / pixels_per_square
    to_board = np.array([[a, 0.0, 0.5 * a], [0.0, a, 0.5 * a], [0.0, 0.0, 1.0]])
    return image.astype(np.float32), to_board


def _composite(canvas: _F32, texture: _F32, H: _F64) -> None:
    """Warp ``texture`` into ``canvas`` by the homography ``H`` (texture pixels -> canvas pixels), in place."""
    cv2 = _opencv.cv2()
    size = (canvas.shape[1], canvas.shape[0])
    warped = cv2.warpPerspective(texture, H, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                                 borderValue=0.0)
    cover = cv2.warpPerspective(np.ones_like(texture), H, size, flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
    canvas *= 1.0 - cover
    canvas += warped


def _background(shape: tuple[int, int], kind: str, rng: np.random.Generator) -> _F32:
    """A plain mid-gray canvas, or smooth random texture (blobs of a few tens of frame pixels) around it."""
    if kind == "plain":
        return np.full(shape, 128.0, dtype=np.float32)
    cv2 = _opencv.cv2()
    coarse = rng.normal(0.0, 1.0, size=(max(shape[0] // 48, 2), max(shape[1] // 48, 2))).astype(np.float32)
    smooth = cv2.resize(coarse, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)
    fine = cv2.resize(rng.normal(0.0, 1.0, size=(shape[0] // 8, shape[1] // 8)).astype(np.float32),
                      (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    out: NDArray[np.float32] = np.clip(128.0 + 35.0 * smooth + 12.0 * fine, 20.0, 235.0).astype(np.float32)
    return out


def _in_image(pixels: _F64, width: int, height: int) -> bool:
    return bool(np.all(np.isfinite(pixels)) and np.all(pixels >= 0) and np.all(pixels[:, 0] <= width - 1)
                and np.all(pixels[:, 1] <= height - 1))


def _occlude(canvas: _F32, corners_px: _F64, share: float, rng: np.random.Generator) -> None:
    """A block of uniform gray over one corner of a marker (``corners_px`` in canvas pixels), its side ``share``
    of the marker's side in the image."""
    cv2 = _opencv.cv2()
    side = share * float(np.mean(np.linalg.norm(corners_px - np.roll(corners_px, 1, axis=0), axis=1)))
    corner = corners_px[rng.integers(4)]
    inward = corners_px.mean(axis=0) - corner
    centre = corner + 0.25 * inward
    half = side / 2
    block = np.array([centre + [-half, -half], centre + [half, -half], centre + [half, half], centre + [-half, half]])
    cv2.fillConvexPoly(canvas, np.round(block).astype(np.int32), float(rng.uniform(60, 200)))


def render_frame(marker_map: MarkerMap, pose: Pose, rng: np.random.Generator, settings: RenderSettings,
                 occlude: bool = False, textures: dict[Any, tuple[_F32, _F64]] | None = None
                 ) -> tuple[NDArray[np.uint8], tuple[int, ...], tuple[int, ...]]:
    """One frame of the map seen from ``pose``: the image, the markers fully in view and the marker occluded
    (when ``occlude`` and one is in view)."""
    cv2 = _opencv.cv2()
    s = settings.supersample
    K = _supersampled_K(settings)
    textures = {} if textures is None else textures
    canvas = _background((settings.height * s, settings.width * s), settings.background, rng)
    camera = settings.camera()
    board = marker_map.charuco
    if board is not None:
        if "board" not in textures:
            textures["board"] = _board_texture(board, max(settings.marker_pixels // 2, 24))
        H = _plane_homography(K, pose, board.R, board.t, face=-1.0)  # OpenCV's board frame: z into the board
        if H is not None:
            texture, to_board = textures["board"]
            _composite(canvas, texture, H @ to_board)
    visible: list[tuple[int, _F64]] = []
    for marker in marker_map.markers:
        H = _plane_homography(K, pose, marker.R, marker.t)
        if H is None:
            continue
        assert marker_map.dictionary is not None
        if marker.id not in textures:
            textures[marker.id] = _marker_texture(marker, marker_map.dictionary, settings.marker_pixels)
        texture, to_marker = textures[marker.id]
        _composite(canvas, texture, H @ to_marker)
        corners = camera.project(pose.transform(marker.corners))
        if _in_image(corners, settings.width, settings.height):
            visible.append((marker.id, corners))
    occluded: tuple[int, ...] = ()
    if occlude and visible:
        marker_id, corners = visible[rng.integers(len(visible))]
        _occlude(canvas, s * (corners + 0.5) - 0.5, settings.occlusion_size, rng)
        occluded = (marker_id,)
    frame = cv2.resize(canvas, (settings.width, settings.height), interpolation=cv2.INTER_AREA)
    if settings.blur_sigma_px > 0:
        frame = cv2.GaussianBlur(frame, (0, 0), settings.blur_sigma_px)
    if settings.noise_sigma > 0:
        frame = frame + rng.normal(0.0, settings.noise_sigma, size=frame.shape).astype(np.float32)
    image = np.clip(np.round(frame), 0, 255).astype(np.uint8)
    return image, tuple(m for m, _ in visible), occluded


def default_distance(marker_map: MarkerMap, settings: RenderSettings) -> float:
    """A viewing distance at which the map's points span about 40 % of the image width."""
    points = marker_map.points
    radius = float(np.max(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    return radius * settings.focal_px / (0.2 * settings.width)


def render_sequence(marker_map: MarkerMap, n_frames: int, seed: int = 0, settings: RenderSettings | None = None,
                    poses: list[Pose] | None = None, max_tilt_deg: float = 45.0,
                    distance: float | None = None) -> RenderedSequence:
    """``n_frames`` frames of the map along a seeded orbit (``orbit_poses`` at ``distance``, default
    ``default_distance``; or along ``poses``), with the true poses. ``settings.occlusion_rate`` of the frames,
    drawn at random, get a block over a corner of one marker."""
    settings = RenderSettings() if settings is None else settings
    rng = np.random.default_rng(seed)
    if poses is None:
        front, up = front_and_up(marker_map)
        d = default_distance(marker_map, settings) if distance is None else distance
        poses = orbit_poses(n_frames, rng, marker_map.points.mean(axis=0), d, max_tilt_deg, front=front, up=up)
    occluding = rng.random(len(poses)) < settings.occlusion_rate
    textures: dict[Any, tuple[_F32, _F64]] = {}
    seq = RenderedSequence([], list(poses), settings.camera(), marker_map)
    for pose, occlude in zip(poses, occluding):
        image, visible, occluded = render_frame(marker_map, pose, rng, settings, bool(occlude), textures)
        seq.frames.append(image)
        seq.visible.append(visible)
        seq.occluded.append(occluded)
    return seq

"""Frames in, overlays out: frames from a video file, a folder of images or a glob pattern, and a writer of
overlay frames (the object's axes and the detected corners) to a video file or a folder of images."""

from __future__ import annotations

import glob
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from .._validate import input_error
from ..camera import Camera
from ..pose import Pose
from . import _opencv
from .detect import Detection

#: The file name endings read as images; anything else is opened as a video.
IMAGE_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")
#: The endings an overlay path is written as a video with; any other path is a folder of PNG images.
VIDEO_SUFFIXES: tuple[str, ...] = (".avi", ".mp4", ".m4v", ".mov", ".mkv")
#: The codecs tried for each video ending, in order.
CODECS: dict[str, tuple[str, ...]] = {".avi": ("MJPG", "XVID"), ".mp4": ("mp4v", "avc1"), ".m4v": ("mp4v",),
                                      ".mov": ("mp4v",), ".mkv": ("MJPG", "mp4v")}


@dataclass(frozen=True)
class Frame:
    """One frame: its index in the sequence, its time (s; None when the source has none), the image (as OpenCV
    reads it: BGR or gray, 8 bit) and where it came from."""

    index: int
    time_s: float | None
    image: NDArray[np.uint8]
    name: str


def _natural_key(path: Path) -> list[Any]:
    """Sort key that orders ``frame2.png`` before ``frame10.png``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def _is_glob(text: str) -> bool:
    return any(c in text for c in "*?[")


class FrameSource:
    """The frames of a video file, of the images of a folder (in natural name order), of the files a glob pattern
    matches, or of one image. ``len`` is the number of frames (a video's own count, which some containers only
    estimate); iterating yields :class:`Frame` objects and can be repeated."""

    def __init__(self, source: str | Path) -> None:
        self.source = str(source)
        self.images: list[Path] = []
        self.fps: float | None = None
        self._count = 0
        path = Path(self.source)
        if _is_glob(self.source) and not path.exists():
            self.images = sorted((Path(p) for p in glob.glob(self.source) if Path(p).is_file()), key=_natural_key)
            if not self.images:
                raise input_error(f"no file matches {self.source}", argument="video")
        elif path.is_dir():
            self.images = sorted((p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES),
                                 key=_natural_key)
            if not self.images:
                raise input_error(f"{self.source}: the folder holds no images ({', '.join(IMAGE_SUFFIXES)})",
                                  argument="video")
        elif not path.exists():
            raise input_error(f"cannot open {self.source}: no such file or folder", argument="video")
        elif path.suffix.lower() in IMAGE_SUFFIXES:
            self.images = [path]
        else:
            self._open_video().release()  # checks that OpenCV can read it, and reads its rate and length
        self._count = len(self.images) if self.images else self._count

    def _open_video(self) -> Any:
        cv2 = _opencv.cv2()
        capture = cv2.VideoCapture(self.source)
        if not capture.isOpened():
            raise input_error(f"cannot open {self.source}: not a video OpenCV can read", argument="video")
        fps = float(capture.get(cv2.CAP_PROP_FPS))
        self.fps = fps if np.isfinite(fps) and fps > 0 else None
        self._count = max(int(capture.get(cv2.CAP_PROP_FRAME_COUNT)), 0)
        return capture

    @property
    def is_video(self) -> bool:
        return not self.images

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[Frame]:
        return self._video_frames() if self.is_video else self._image_frames()

    def _image_frames(self) -> Iterator[Frame]:
        cv2 = _opencv.cv2()
        for index, path in enumerate(self.images):
            image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if image is None:
                raise input_error(f"cannot read the image {path}", argument="video")
            if image.dtype != np.uint8:  # 16-bit images: keep the high byte
                image = (image // 256).astype(np.uint8) if image.dtype == np.uint16 else image.astype(np.uint8)
            yield Frame(index, None, image, str(path))

    def _video_frames(self) -> Iterator[Frame]:
        capture = self._open_video()
        try:
            index = 0
            while True:
                ok, image = capture.read()
                if not ok:
                    return
                time_s = None if self.fps is None else index / self.fps
                yield Frame(index, time_s, image, f"{self.source}#{index}")
                index += 1
        finally:
            capture.release()


def open_frames(source: str | Path) -> FrameSource:
    """The frames of ``source``: a video file, a folder of images, a glob pattern (``'shots/*.jpg'``) or one
    image; a missing or unreadable source raises InputError naming it."""
    return FrameSource(source)


def _bgr(image: NDArray[Any]) -> NDArray[np.uint8]:
    cv2 = _opencv.cv2()
    img = np.asarray(image, dtype=np.uint8)
    if img.ndim == 2:
        converted: NDArray[np.uint8] = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        return converted
    if img.shape[2] == 4:
        converted = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
        return converted
    return img.copy()


def _fixed(points: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Pixels as the integer coordinates of OpenCV's drawing with 4 fractional bits (``shift=4``)."""
    return [(int(round(16 * x)), int(round(16 * y))) for x, y in points]


def draw_overlay(image: NDArray[Any], camera: Camera, pose: Pose | None, detection: Detection | None = None,
                 axis_length: float = 1.0, label: str = "") -> NDArray[np.uint8]:
    """A BGR copy of ``image`` with the detected corners (small circles) and, with a pose, the object's axes
    (x red, y green, z blue, ``axis_length`` long in the map's units) projected through ``camera``."""
    cv2 = _opencv.cv2()
    out = _bgr(image)
    scale = max(out.shape[:2]) / 640
    if detection is not None:
        for p in _fixed(detection.image_points):
            cv2.circle(out, p, int(16 * 3 * scale), (0, 255, 255), max(int(scale), 1), cv2.LINE_AA, shift=4)
    if pose is not None:
        ends = np.vstack([np.zeros(3), axis_length * np.eye(3)])
        px = camera.project(pose.transform(ends))
        if np.all(np.isfinite(px)) and np.all(np.abs(px) < 1e5):
            origin, *axes = _fixed(px)
            for end, colour in zip(axes, ((0, 0, 255), (0, 255, 0), (255, 0, 0))):
                cv2.line(out, origin, end, colour, max(int(2 * scale), 1), cv2.LINE_AA, shift=4)
    text = label if pose is not None else f"{label} no pose".strip()
    if text:
        cv2.putText(out, text, (int(8 * scale), int(22 * scale)), cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale,
                    (0, 255, 255), max(int(scale), 1), cv2.LINE_AA)
    return out


def _say(message: str) -> None:
    print(f"resect: {message}", file=sys.stderr)


class OverlayWriter:
    """Writes frames to ``path``: a video when it ends in one of :data:`VIDEO_SUFFIXES` (the codecs of
    :data:`CODECS` are tried in turn, then MJPG in an ``.avi`` beside it, then a folder of PNG images named after
    it, each fallback announced through ``notify``), else a folder of PNG images (``frame_000000.png``, ...).
    ``written_to`` says where the frames went."""

    def __init__(self, path: str | Path, fps: float = 30.0, notify: Callable[[str], None] = _say) -> None:
        self.path = Path(path)
        self.fps = fps if fps > 0 else 30.0
        self.notify = notify
        self.written_to: Path = self.path
        self.frames = 0
        self._video: Any = None
        self._folder: Path | None = None
        if self.path.suffix.lower() not in VIDEO_SUFFIXES:
            self._folder = self._make_folder(self.path)

    @staticmethod
    def _make_folder(path: Path) -> Path:
        path.mkdir(parents=True, exist_ok=True)
        return path

    def _candidates(self) -> list[tuple[Path, str]]:
        suffix = self.path.suffix.lower()
        tries = [(self.path, codec) for codec in CODECS.get(suffix, ())]
        if suffix != ".avi":
            tries.append((self.path.with_suffix(".avi"), "MJPG"))
        return tries

    def _open_video(self, size: tuple[int, int]) -> None:
        cv2 = _opencv.cv2()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for target, codec in self._candidates():
            writer = cv2.VideoWriter(str(target), cv2.VideoWriter_fourcc(*codec), self.fps, size)
            if writer.isOpened():
                if target != self.path:
                    self.notify(f"cannot write {self.path.suffix} video here; the overlay goes to {target} ({codec})")
                self._video, self.written_to = writer, target
                return
            writer.release()
        folder = self.path.with_suffix("")
        self.notify(f"no video codec available for {self.path}; the overlay goes to the folder {folder}")
        self._folder = self._make_folder(folder)

    def write(self, image: NDArray[Any]) -> None:
        cv2 = _opencv.cv2()
        frame = _bgr(image)
        if self._video is None and self._folder is None:
            self._open_video((frame.shape[1], frame.shape[0]))
        if self._video is not None:
            self._video.write(frame)
        else:
            assert self._folder is not None
            self.written_to = self._folder
            name = self._folder / f"frame_{self.frames:06d}.png"
            if not cv2.imwrite(str(name), frame):
                raise OSError(0, "cannot write the image", str(name))
        self.frames += 1

    def close(self) -> None:
        if self._video is not None:
            self._video.release()
            self._video = None

    def __enter__(self) -> OverlayWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_images(frames: Sequence[NDArray[Any]], folder: str | Path, pattern: str = "frame_{:06d}.png") -> list[Path]:
    """Frames as lossless PNG images in ``folder`` (made when missing); the paths in order."""
    cv2 = _opencv.cv2()
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, frame in enumerate(frames):
        path = out / pattern.format(i)
        if not cv2.imwrite(str(path), frame):
            raise OSError(0, "cannot write the image", str(path))
        paths.append(path)
    return paths


def write_video(frames: Sequence[NDArray[Any]], path: str | Path, fps: float = 30.0,
                notify: Callable[[str], None] = _say) -> Path:
    """Frames as a video (as :class:`OverlayWriter` writes it); where they went."""
    with OverlayWriter(path, fps, notify) as writer:
        for frame in frames:
            writer.write(frame)
    return writer.written_to

"""Tracked poses from images of fiducial markers: marker maps, detection (OpenCV ArUco and ChArUco), rendered test
sequences, frames from videos and image folders, overlays, and ``resect track``. Needs the ``track`` extra
(OpenCV), imported when first used."""

from .detect import Detection, Detector
from .markers import Charuco, Marker, MarkerMap, marker_map_from_dict, read_marker_map, write_marker_map
from .pipeline import (CSV_COLUMNS, TRACK_MODES, TrackedFrame, TrackMode, TrackResult, read_camera_file,
                       track_images, track_video, write_poses_csv)
from .render import RenderedSequence, RenderSettings, render_sequence
from .video import FrameSource, OverlayWriter, draw_overlay, open_frames, write_images, write_video

__all__ = [
    "Detection", "Detector", "Charuco", "Marker", "MarkerMap", "marker_map_from_dict", "read_marker_map",
    "write_marker_map", "CSV_COLUMNS", "TRACK_MODES", "TrackedFrame", "TrackMode", "TrackResult", "read_camera_file",
    "track_images", "track_video", "write_poses_csv", "RenderedSequence", "RenderSettings", "render_sequence",
    "FrameSource", "OverlayWriter", "draw_overlay", "open_frames", "write_images", "write_video",
]

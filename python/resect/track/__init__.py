"""Tracked poses from images of fiducial markers: marker maps, detection (OpenCV ArUco and ChArUco), rendered test
sequences, frames from videos and image folders, overlays, and ``resect track``. Needs the ``track`` extra
(OpenCV), imported when first used."""

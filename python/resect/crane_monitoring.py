"""The synthetic monitoring project of the crane, kept at this path for the examples: see
:mod:`resect.measure.crane_monitoring`."""

from __future__ import annotations

from .measure.crane_monitoring import (CAMERA, GIRDER_Z_MM, NOISE_PX, REFERENCE, SAG_MM, SPAN_MM, STATIONS_MM,
                                       displacement, station_pose, synthesize_project, target_points)

__all__ = ["CAMERA", "GIRDER_Z_MM", "NOISE_PX", "REFERENCE", "SAG_MM", "SPAN_MM", "STATIONS_MM", "displacement",
           "station_pose", "synthesize_project", "target_points"]

"""Scenes: what the emulated camera films (markers and other bright objects)."""

from .base import Blobs, Scene
from .builtin import LinearMarkers, MovingMarkers
from .disturb import DisturbedScene, Hide, Tilt, parse_hide, parse_tilt, scene_from_params
from .gait import MARKER_NAMES, GaitParams, GaitScene
from .trace import (TRACE_VERSION, Trace, TraceError, TraceScene, load_trace, record_trace,
                    save_trace)

__all__ = ["Blobs", "Scene", "MovingMarkers", "LinearMarkers", "MARKER_NAMES", "GaitParams", "GaitScene", "DisturbedScene", "Hide",
           "Tilt", "parse_hide", "parse_tilt", "scene_from_params", "TRACE_VERSION", "Trace",
           "TraceError", "TraceScene", "load_trace", "record_trace", "save_trace"]

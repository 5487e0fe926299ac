"""Scenes: what the emulated camera films (markers and other bright objects)."""

from .base import Blobs, Scene
from .gait import MARKER_NAMES, GaitParams, GaitScene

__all__ = ["Blobs", "Scene", "MARKER_NAMES", "GaitParams", "GaitScene"]

"""Scenes: what the emulated camera films (markers and other bright objects)."""

from .base import Blobs, Scene

__all__ = ["Blobs", "Scene"]

"""Contacts: parametric support surfaces and support reaction force models."""

from dhm_posture.contact.forces import FORCE_MODELS, ForceModel
from dhm_posture.contact.surfaces import Cylinder, PlanarRegion, Surface, SurfaceError

__all__ = ["FORCE_MODELS", "Cylinder", "ForceModel", "PlanarRegion", "Surface", "SurfaceError"]

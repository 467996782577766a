"""Workstation geometry: meshes, support features, support selection, collision.

Modules:
    meshes       loading and validating workstation meshes (trimesh) -> :class:`Environment`
    features     the support-feature types (:class:`PlanarFeature`, :class:`CylinderFeature`)
    extraction   planar and cylindrical feature extraction from meshes
    collision    body capsules and body-environment distances (coal)
    selection    support selection (Selvan & Sen 2023, sec. 3)
    regions      maximum-area rectangular support regions inside a planar feature
    alternatives the whole chain: task -> alternative supported postures
"""

from dhm_posture.environment.alternatives import Alternative, PostureSet, find_postures, write_results
from dhm_posture.environment.collision import (
    Capsule,
    CollisionChecker,
    CollisionInputError,
    Penetration,
    SeparatingPlane,
    body_capsules,
)
from dhm_posture.environment.extraction import ExtractionSettings, extract_features
from dhm_posture.environment.features import CylinderFeature, FeatureSet, PlanarFeature
from dhm_posture.environment.meshes import (
    Environment,
    EnvironmentObject,
    MeshError,
    load_environment,
    load_mesh,
)
from dhm_posture.environment.selection import SelectionError, SelectionOptions

__all__ = [
    "Alternative",
    "Capsule",
    "CollisionChecker",
    "CollisionInputError",
    "CylinderFeature",
    "Environment",
    "EnvironmentObject",
    "ExtractionSettings",
    "FeatureSet",
    "MeshError",
    "Penetration",
    "PlanarFeature",
    "PostureSet",
    "SelectionError",
    "SelectionOptions",
    "SeparatingPlane",
    "body_capsules",
    "extract_features",
    "find_postures",
    "load_environment",
    "load_mesh",
    "write_results",
]

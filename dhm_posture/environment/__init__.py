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

from dhm_posture.environment.features import CylinderFeature, FeatureSet, PlanarFeature

__all__ = ["CylinderFeature", "FeatureSet", "PlanarFeature"]

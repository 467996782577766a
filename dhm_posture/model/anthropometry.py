"""Anthropometry: segment lengths, masses, centres of mass and radii of gyration of a manikin.

A manikin is described by its sex, stature and body mass. Segment parameters come from
de Leva (1996) Table 4 (``data/segments.toml``); segment lengths scale with stature, masses with
body mass. Alternatively a population percentile (ANSUR II) or explicit joint-centre distances
(e.g. measured by motion capture, as in Selvan & Sen 2023 sec. 2.1) can be given.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from statistics import NormalDist
from types import MappingProxyType
from typing import Literal

from dhm_posture.errors import AnthropometryError
from dhm_posture.model._data import load_table

#: the standard normal distribution (stdlib: scipy.stats would cost ~1.5 s of import time)
_Z = NormalDist()

__all__ = ["LENGTH_KEYS", "SEGMENT_TYPES", "Anthropometry", "SegmentParameters", "Sex"]

Sex = Literal["male", "female"]

#: Segment types of the de Leva table, in the order used by the manikin.
SEGMENT_TYPES: tuple[str, ...] = (
    "pelvis", "abdomen", "thorax", "head", "upper_arm", "forearm", "hand", "thigh", "shank", "foot",
)

#: Keys accepted by :meth:`Anthropometry.from_segment_lengths` (all in metres).
LENGTH_KEYS: tuple[str, ...] = SEGMENT_TYPES + (
    "neck_gap", "ankle_height", "shoulder_width", "hip_width", "foot_breadth",
)

STATURE_RANGE_M = (1.2, 2.3)
MASS_RANGE_KG = (25.0, 250.0)


@dataclass(frozen=True)
class SegmentParameters:
    """Inertial parameters of one segment type (one side).

    Attributes:
        length: joint-centre (or landmark) distance [m].
        mass: segment mass [kg].
        com_fraction: COM position as a fraction of ``length`` from the first endpoint.
        gyration: radii of gyration about the segment's (x, y, z) axes as fractions of ``length``
            (x antero-posterior, y medio-lateral, z longitudinal; see ``segments.toml``).
        endpoints: the two de Leva landmarks that bound the segment.
    """

    length: float
    mass: float
    com_fraction: float
    gyration: tuple[float, float, float]
    endpoints: tuple[str, str]


def _check_sex(sex: str) -> Sex:
    if sex not in ("male", "female"):
        raise AnthropometryError("sex", sex, "must be 'male' or 'female'")
    return sex  # type: ignore[return-value]


def _check_range(name: str, value: float, lo: float, hi: float, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise AnthropometryError(name, value, f"must be a number in [{lo}, {hi}] {unit}") from None
    if not math.isfinite(v) or not lo <= v <= hi:
        raise AnthropometryError(name, value, f"must be a finite number in [{lo}, {hi}] {unit}")
    return v


@dataclass(frozen=True)
class Anthropometry:
    """Dimensions and inertial parameters of one manikin (SI units).

    Build it with :meth:`from_stature_mass`, :meth:`from_percentile` or
    :meth:`from_segment_lengths`; the constructor itself takes already-checked values.

    Attributes:
        sex: ``"male"`` or ``"female"``; selects the de Leva columns, ROM and strength.
        stature: standing height [m] (for explicit lengths: the height the lengths add up to).
        mass: body mass [kg].
        segments: per segment type, its :class:`SegmentParameters`.
        dims: lateral dimensions and heights [m]: ``ankle_height``, ``neck_gap`` (CERV above
            SUPR), ``shoulder_width`` (shoulder-joint-centre separation), ``sc_width``
            (sterno-clavicular separation), ``shoulder_drop`` (SUPR above the shoulder joint
            centres), ``hip_width`` (hip-joint-centre separation), ``foot_breadth``.
        source: how the manikin was scaled (for reports).
    """

    sex: Sex
    stature: float
    mass: float
    segments: Mapping[str, SegmentParameters]
    dims: Mapping[str, float]
    source: str = ""
    percentile: float | None = field(default=None)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_stature_mass(cls, sex: str, stature_m: float, mass_kg: float) -> Anthropometry:
        """Scale the de Leva mean subject to a stature and body mass.

        Args:
            sex: ``"male"`` or ``"female"``.
            stature_m: standing height [m], 1.2-2.3.
            mass_kg: body mass [kg], 25-250.

        Raises:
            AnthropometryError: a value is outside its range.
        """
        sex = _check_sex(sex)
        stature = _check_range("stature_m", stature_m, *STATURE_RANGE_M, "m")
        mass = _check_range("mass_kg", mass_kg, *MASS_RANGE_KG, "kg")
        lengths = _default_lengths(sex, stature)
        return cls._build(sex, mass, lengths, source=f"de Leva 1996 scaled to H={stature:.4f} m")

    @classmethod
    def from_percentile(
        cls, sex: str, percentile: float, *, mass_percentile: float | None = None
    ) -> Anthropometry:
        """Manikin of a stature percentile of the ANSUR II population.

        Stature is ``mean + z(p) * SD`` (normal approximation of the ANSUR II data). Body mass is
        the same way at ``mass_percentile`` if given, otherwise the population's mean BMI times
        stature squared (a body of ordinary build for that stature).

        Args:
            sex: ``"male"`` or ``"female"``.
            percentile: stature percentile, strictly between 0 and 100.
            mass_percentile: optional body-mass percentile, strictly between 0 and 100.
        """
        sex = _check_sex(sex)
        pop = load_table("anthropometry")["population"]["ansur2"][sex]
        p = _check_range("percentile", percentile, 0.0, 100.0, "%")
        if p in (0.0, 100.0):
            raise AnthropometryError("percentile", percentile, "must lie strictly inside (0, 100)")
        stature = pop["stature_mean_m"] + _Z.inv_cdf(p / 100.0) * pop["stature_sd_m"]
        if mass_percentile is None:
            mass = pop["bmi_mean"] * stature**2
        else:
            mp = _check_range("mass_percentile", mass_percentile, 0.0, 100.0, "%")
            if mp in (0.0, 100.0):
                raise AnthropometryError(
                    "mass_percentile", mass_percentile, "must lie strictly inside (0, 100)"
                )
            mass = pop["mass_mean_kg"] + _Z.inv_cdf(mp / 100.0) * pop["mass_sd_kg"]
        a = cls.from_stature_mass(sex, stature, mass)
        return cls(
            a.sex, a.stature, a.mass, a.segments, a.dims,
            source=f"ANSUR II P{p:g} stature ({a.source})", percentile=p,
        )

    @classmethod
    def from_segment_lengths(
        cls, sex: str, mass_kg: float, lengths: Mapping[str, float], *, stature_m: float | None = None
    ) -> Anthropometry:
        """Manikin from explicit joint-centre distances (e.g. motion capture), others scaled.

        Lengths not given are scaled from ``stature_m`` (required then) or, if every long-axis
        length is given, from the stature they add up to.

        Args:
            sex: ``"male"`` or ``"female"``.
            mass_kg: body mass [kg].
            lengths: metres, keys from :data:`LENGTH_KEYS` (segment types plus ``neck_gap``,
                ``ankle_height``, ``shoulder_width``, ``hip_width``, ``foot_breadth``).
            stature_m: stature used to scale the lengths that are not given.
        """
        sex = _check_sex(sex)
        mass = _check_range("mass_kg", mass_kg, *MASS_RANGE_KG, "kg")
        for key, value in lengths.items():
            if key not in LENGTH_KEYS:
                raise AnthropometryError(
                    "lengths", key, f"unknown length; valid keys are: {', '.join(LENGTH_KEYS)}"
                )
            _check_range(f"lengths[{key!r}]", value, 0.0 if key == "neck_gap" else 1e-3, 1.5, "m")
        if stature_m is None:
            vertical = ("ankle_height", "shank", "thigh", "pelvis", "abdomen", "thorax", "neck_gap", "head")
            missing = [k for k in vertical if k not in lengths]
            if missing:
                raise AnthropometryError(
                    "stature_m", None,
                    f"needed to scale the lengths not given ({', '.join(missing)}); give stature_m "
                    "or all of them",
                )
            stature = sum(float(lengths[k]) for k in vertical)
        else:
            stature = _check_range("stature_m", stature_m, *STATURE_RANGE_M, "m")
        base = _default_lengths(sex, stature)
        base.update({k: float(v) for k, v in lengths.items()})
        h = (base["ankle_height"] + base["shank"] + base["thigh"] + base["pelvis"] + base["abdomen"]
             + base["thorax"] + base["neck_gap"] + base["head"])
        _check_range("stature (sum of the given lengths)", h, *STATURE_RANGE_M, "m")
        return cls._build(sex, mass, base, source="explicit segment lengths")

    # ------------------------------------------------------------------ helpers
    @classmethod
    def _build(cls, sex: Sex, mass: float, lengths: dict[str, float], *, source: str) -> Anthropometry:
        table = load_table("segments")["segments"]
        layout = load_table("anthropometry")["layout"]
        raw = {t: table[t]["mass_pct"][sex] for t in SEGMENT_TYPES}
        # Both sides of the limb segments count twice; normalise so the masses add up exactly.
        total = sum(raw[t] * (2 if t in _BILATERAL else 1) for t in SEGMENT_TYPES)
        segs = {}
        for t in SEGMENT_TYPES:
            row = table[t]
            segs[t] = SegmentParameters(
                length=lengths[t],
                mass=mass * raw[t] / total,
                com_fraction=row["com_pct"][sex] / 100.0,
                gyration=(row["r_sag_pct"][sex] / 100.0, row["r_trans_pct"][sex] / 100.0,
                          row["r_long_pct"][sex] / 100.0),
                endpoints=(row["endpoints"][0], row["endpoints"][1]),
            )
        trunk = lengths["pelvis"] + lengths["abdomen"] + lengths["thorax"]
        deleva_trunk = sum(table[t]["length_mm"][sex] for t in ("pelvis", "abdomen", "thorax"))
        mids = layout["mids_midh_mm"][sex] / deleva_trunk * trunk
        stature = (lengths["ankle_height"] + lengths["shank"] + lengths["thigh"] + trunk
                   + lengths["neck_gap"] + lengths["head"])
        dims = {
            "ankle_height": lengths["ankle_height"],
            "neck_gap": lengths["neck_gap"],
            "shoulder_width": lengths["shoulder_width"],
            "sc_width": 2.0 * layout["sc_half_width"] * stature,
            "shoulder_drop": trunk - mids,
            "hip_width": lengths["hip_width"],
            "foot_breadth": lengths["foot_breadth"],
        }
        return cls(sex, stature, mass, MappingProxyType(segs), MappingProxyType(dims), source=source)

    def segment(self, segment_type: str) -> SegmentParameters:
        """Parameters of a segment type (``"thigh"``, ...), raising a clear error if unknown."""
        try:
            return self.segments[segment_type]
        except KeyError:
            from dhm_posture.errors import UnknownSegment

            raise UnknownSegment(segment_type, SEGMENT_TYPES) from None

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON description (SI units)."""
        return {
            "sex": self.sex,
            "stature_m": self.stature,
            "mass_kg": self.mass,
            "percentile": self.percentile,
            "source": self.source,
            "dims_m": dict(self.dims),
            "segments": {
                k: {"length_m": s.length, "mass_kg": s.mass, "com_fraction": s.com_fraction,
                    "gyration_fraction_xyz": list(s.gyration), "endpoints": list(s.endpoints)}
                for k, s in self.segments.items()
            },
        }


_BILATERAL = frozenset({"upper_arm", "forearm", "hand", "thigh", "shank", "foot"})


def _default_lengths(sex: Sex, stature: float) -> dict[str, float]:
    """Lengths [m] of the de Leva mean subject scaled to ``stature``.

    The long-axis chain (ankle height, shank, thigh, pelvis, abdomen, thorax, neck gap, head)
    adds up to the stature exactly: ``neck_gap`` (CERV above SUPR) takes the remainder.
    """
    table = load_table("segments")
    layout = load_table("anthropometry")["layout"]
    h_sample = table["sample_stature_mm"][sex]
    out = {t: table["segments"][t]["length_mm"][sex] / h_sample * stature for t in SEGMENT_TYPES}
    out["ankle_height"] = layout["ankle_height"][sex] * stature
    chain = sum(out[t] for t in ("shank", "thigh", "pelvis", "abdomen", "thorax", "head"))
    out["neck_gap"] = stature - out["ankle_height"] - chain
    out["shoulder_width"] = layout["shoulder_jc_fraction"] * layout["biacromial"][sex] * stature
    out["hip_width"] = layout["hip_jc_fraction"] * layout["hip_breadth"] * stature
    out["foot_breadth"] = layout["foot_breadth"][sex] * stature
    return out

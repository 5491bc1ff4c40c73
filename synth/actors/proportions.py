"""Body shape parameters and the rest skeleton they imply.

Segment lengths follow the classic stature fractions of Drillis & Contini (1966) as
tabulated in Winter, "Biomechanics and Motor Control of Human Movement" (4th ed.,
Fig. 4.1): knee height 0.285 H, hip (greater trochanter) 0.530 H, shoulder 0.818 H,
upper arm 0.186 H, forearm 0.146 H, hand 0.108 H, foot length 0.152 H, ankle 0.039 H.
``femininity`` moves shoulder and hip widths between typical male and female values;
``arm_scale``/``leg_scale`` stretch the limbs; the whole skeleton is finally scaled so
that floor-to-head-top stature equals ``height`` exactly.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from mhhi.skeleton import JOINTS, Skeleton


@dataclass(frozen=True)
class ShapeParams:
    """A handful of numbers that describe one body.

    height : stature, metres (floor to top of the head), 1.4 .. 2.1.
    build : 0 slim .. 1 heavy (girths of torso and limbs; the mesh generator reads it).
    arm_scale, leg_scale : limb lengths relative to the average proportions, 0.85 .. 1.15.
    femininity : 0 typical male .. 1 typical female proportions (shoulders, hips, chest).
    """

    height: float = 1.75
    build: float = 0.5
    arm_scale: float = 1.0
    leg_scale: float = 1.0
    femininity: float = 0.0

    _RANGES = {
        "height": (1.4, 2.1),
        "build": (0.0, 1.0),
        "arm_scale": (0.85, 1.15),
        "leg_scale": (0.85, 1.15),
        "femininity": (0.0, 1.0),
    }

    def __post_init__(self) -> None:
        for f in fields(self):
            lo, hi = self._RANGES[f.name]
            v = getattr(self, f.name)
            if not (lo <= float(v) <= hi):
                raise ValueError(f"ShapeParams.{f.name} must lie in [{lo}, {hi}], got {v}")

    @classmethod
    def random(cls, rng: np.random.Generator, *, femininity: float | None = None) -> "ShapeParams":
        """A plausible random body; ``femininity`` fixed when given."""
        fem = float(rng.uniform(0, 1) < 0.5) if femininity is None else femininity
        h_mean = 1.78 - 0.14 * fem
        return cls(
            height=float(np.clip(rng.normal(h_mean, 0.07), 1.5, 2.0)),
            build=float(rng.uniform(0.15, 0.85)),
            arm_scale=float(rng.uniform(0.94, 1.06)),
            leg_scale=float(rng.uniform(0.94, 1.06)),
            femininity=float(fem),
        )

    def to_dict(self) -> dict:
        return asdict(self)


def skeleton_from_shape(shape: ShapeParams) -> Skeleton:
    """Rest skeleton (T-pose, facing +Y, soles on z = 0, pelvis above the origin)."""
    f = shape.femininity
    leg = shape.leg_scale
    arm = shape.arm_scale
    ankle_z = 0.039
    knee_z = ankle_z + (0.285 - 0.039) * leg
    hip_z = knee_z + (0.500 - 0.285) * leg  # hip joint centre, a little below the trochanter
    up = hip_z - 0.500  # the trunk rides on the legs
    pelvis_z = 0.530 + up
    spine_z = 0.630 + up
    neck_z = 0.818 + up
    top_z = 1.000 + up
    shoulder_x = 0.129 - 0.012 * f
    hip_x = 0.050 + 0.008 * f
    clav_x = 0.018
    upper, fore, hand = 0.186 * arm, 0.146 * arm, 0.108 * arm
    shoulder_z = neck_z - 0.005
    elbow_x = shoulder_x + upper
    wrist_x = elbow_x + fore
    j = {
        "pelvis": (0.0, 0.0, pelvis_z),
        "spine": (0.0, -0.010, spine_z),
        "neck": (0.0, -0.012, neck_z),
        "clavicle_l": (-clav_x, 0.010, neck_z - 0.020),
        "shoulder_l": (-shoulder_x, -0.005, shoulder_z),
        "elbow_l": (-elbow_x, -0.010, shoulder_z),
        "wrist_l": (-wrist_x, -0.005, shoulder_z),
        "hip_l": (-hip_x, 0.010, hip_z),
        "knee_l": (-hip_x, 0.012, knee_z),
        "ankle_l": (-hip_x, -0.010, ankle_z),
    }
    for name in list(j):
        if name.endswith("_l"):
            x, y, z = j[name]
            j[name[:-2] + "_r"] = (-x, y, z)
    rest = np.array([j[name] for name in JOINTS], dtype=np.float64)
    ends = {
        "head_top": np.array([0.0, 0.0, top_z]),
        "fingertip_l": np.array([-(wrist_x + hand), -0.005, shoulder_z]),
        "fingertip_r": np.array([wrist_x + hand, -0.005, shoulder_z]),
        "toe_l": np.array([-hip_x - 0.01, 0.115, 0.012]),
        "toe_r": np.array([hip_x + 0.01, 0.115, 0.012]),
    }
    scale = shape.height / top_z
    return Skeleton(rest * scale, {k: v * scale for k, v in ends.items()})

"""A signed-distance description of a human body around its rest skeleton.

:func:`body_sdf` turns a rest :class:`~mhhi.skeleton.Skeleton` (T-pose facing +Y, +X is the
person's right, Z up, metres, soles on z = 0) and :class:`~mhhi.synth.actors.proportions.ShapeParams` into
a :class:`~mhhi.synth.actors.sdf.BodySDF`: about 85-90 primitives (round cones, ellipsoids,
rounded boxes and one lofted elliptical torso), each tagged with the joint (bone) index it
belongs to, blended as :mod:`mhhi.synth.actors.sdf` describes.

Groups. The trunk, the head with the neck, and one group per limb: each limb is blended with
the trunk only, so the thighs never web together and the T-pose arms stay apart from the chest.
The legs are also cut a few millimetres short of the mid-plane x = 0 (touching thighs would open
a tunnel under the crotch: genus 1), and the four fingers overlap their neighbours by at least
3 mm along their whole length, so only grooves show (a marginal contact lets the grid open
tunnels between them).

Stature. The skull's top is placed at the skeleton's ``head_top`` end site and the feet reach
below the floor before the floor cut, so the surface spans exactly z = 0 .. ``skeleton.stature()``.
"""
from __future__ import annotations

import numpy as np

from mhhi.skeleton import JOINTS, Skeleton
from mhhi.synth.actors.proportions import ShapeParams
from mhhi.synth.actors.sdf import BodySDF, PrimitiveBuilder

_J = {name: i for i, name in enumerate(JOINTS)}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _frame(u, hint=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(3, 3) orthonormal rows: e1 along ``u``, e3 the part of ``hint`` normal to ``u``,
    e2 = e3 x e1 (a right-handed frame; local coordinates are ``rows @ (p - centre)``)."""
    e1 = _unit(u)
    h = np.asarray(hint, dtype=np.float64)
    e3 = h - e1 * (h @ e1)
    if np.linalg.norm(e3) < 1e-9:
        e3 = np.array([0.0, 1.0, 0.0]) - e1 * e1[1]
    e3 = _unit(e3)
    e2 = np.cross(e3, e1)
    return np.stack([e1, e2, e3])


def _rot_x(deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, s], [0, -s, c]])


def body_sdf(skeleton: Skeleton, shape: ShapeParams, rng: np.random.Generator) -> BodySDF:
    """The signed-distance body of ``skeleton`` with girths from ``shape``.

    Parameters
    ----------
    skeleton : rest skeleton (e.g. ``proportions.skeleton_from_shape(shape)``); joint positions
        and end sites place every primitive.
    shape : ``build`` scales girths (0 slim .. 1 heavy); ``femininity`` moves the shoulder, waist
        and hip widths and adds breasts; ``height`` only through the skeleton.
    rng : explicit generator for small seeded variations (head, nose, ears, girths, belly...);
        left and right sides share them.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"body_sdf: rng must be a numpy.random.Generator, got {type(rng).__name__}")
    J = skeleton.rest_joints
    ends = skeleton.end_sites
    for key in ("head_top", "fingertip_l", "fingertip_r", "toe_l", "toe_r"):
        if key not in ends:
            raise ValueError(f"body_sdf: skeleton lacks end site {key!r}; build it with skeleton_from_shape")
    H = skeleton.stature()
    s = H / 1.75
    fem = float(shape.femininity)
    mas = 1.0 - fem
    build = float(shape.build)

    def var(sd=0.04, lim=2.0):
        return float(1.0 + sd * np.clip(rng.standard_normal(), -lim, lim))

    def lerp(a, b):  # male value a, female value b
        return a * mas + b * fem

    girth = (0.88 + 0.24 * build) * var(0.03)
    g_trunk = girth * var(0.03)
    g_arm = girth * var(0.04) * lerp(1.0, 0.9)
    g_leg = girth * var(0.04) * lerp(1.0, 1.04)
    v_shoulder = var(0.04)
    v_hip = var(0.04)
    v_waist = var(0.05)
    belly = max(0.0, (build - 0.35)) * lerp(0.07, 0.04) * var(0.25) * s
    v_chest = var(0.05)
    bust = fem * (0.75 + 0.5 * rng.uniform()) * (0.8 + 0.4 * build)
    v_butt = var(0.08)

    B = PrimitiveBuilder()
    j = lambda n: J[_J[n]].copy()  # noqa: E731
    X, Y, Z = np.eye(3)

    # ------------------------------------------------------------------ trunk (loft)
    hip_z = 0.5 * (J[_J["hip_l"], 2] + J[_J["hip_r"], 2])
    neck = j("neck")
    neck_z = neck[2]
    T = neck_z - hip_z
    zt = lambda t: hip_z + t * T  # noqa: E731
    crotch_z = hip_z - 0.070 * s
    wa = g_trunk * s
    ww = wa * v_waist * (1.0 + 0.15 * (build - 0.5))
    wh = wa * v_hip
    wc = wa * v_chest
    wsh = wa * v_shoulder
    profile = [
        # z, half width, depth front, depth back, y centre
        (zt(-0.13), lerp(0.125, 0.145) * wh, 0.080 * wh, 0.085 * wh, 0.000),
        (zt(0.00), lerp(0.146, 0.168) * wh, 0.090 * wh, 0.088 * wh, 0.005 * s),
        (zt(0.16), lerp(0.146, 0.150) * wh, 0.090 * wh + 0.4 * belly, 0.084 * wh, 0.010 * s),
        (zt(0.34), lerp(0.144, 0.124) * ww, lerp(0.092, 0.082) * ww + belly, 0.078 * ww, 0.012 * s),
        (zt(0.55), lerp(0.150, 0.124) * wc, lerp(0.100, 0.088) * wc + 0.6 * belly, 0.088 * wc, 0.010 * s),
        (zt(0.76), lerp(0.170, 0.136) * wc, lerp(0.108, 0.094) * wc, 0.098 * wc, 0.005 * s),
        (zt(0.92), lerp(0.174, 0.142) * wsh, lerp(0.095, 0.085) * wc, 0.095 * wc, 0.000),
        (zt(1.03), lerp(0.152, 0.128) * wsh, 0.070 * wc, 0.075 * wc, -0.008 * s),
        (zt(1.10), lerp(0.110, 0.095) * wsh, 0.052 * wc, 0.060 * wc, -0.012 * s),
    ]
    z_lo, z_hi = crotch_z, zt(1.10)
    B.loft("torso", z_lo, z_hi, 0.09 * wh, 0.06 * wc, J[_J["spine"], 2] - 0.06 * s, "pelvis", "spine", profile)

    # buttocks, belly, chest, breasts, shoulder yoke (trunk group)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        hj = j("hip_" + side)
        c = np.array([sx * 0.062 * wh, -0.048 * wh * v_butt, hip_z - 0.010 * s])
        B.ell(f"buttock_{side}", c, np.array([0.070 * wh, 0.047 * v_butt * wh * lerp(1.0, 1.15), 0.078 * wh]),
              "pelvis", "trunk", 0.05, R=_rot_x(-10))
        chest_z = zt(0.78)
        B.ell(f"pectoral_{side}", np.array([sx * 0.070 * wc, lerp(0.070, 0.060) * wc, chest_z + 0.02 * s]),
              np.array([0.075, 0.045, 0.060]) * wc, "spine", "trunk", 0.04)
        if bust > 0.05:
            rb = 0.058 * s * bust ** (1 / 3) * wc / s
            B.ell(f"breast_{side}",
                  np.array([sx * 0.078 * wc, 0.080 * wc + 0.35 * rb, chest_z - 0.025 * s - 0.3 * rb]),
                  np.array([rb * 1.05, rb * 0.95, rb]), "spine", "trunk", 0.03)
        sh = j("shoulder_" + side)
        B.cone(f"trapezius_{side}", np.array([sx * 0.030 * s, -0.022 * s, neck_z + 0.040 * s]),
               np.array([sh[0] - sx * 0.035 * s, sh[1] - 0.008 * s, sh[2] + 0.012 * s]),
               0.042 * wsh, 0.040 * wsh, "clavicle_" + side, "trunk", 0.04)
        B.ell(f"scapula_{side}", np.array([sx * 0.080 * wc, -0.068 * wc, zt(0.84)]),
              np.array([0.060, 0.032, 0.080]) * wc, "spine", "trunk", 0.05)
    if belly > 0.004:
        B.ell("belly", np.array([0.0, 0.05 * ww + 0.7 * belly, zt(0.30)]),
              np.array([0.11 * ww, 0.04 * ww + 0.7 * belly, 0.10 * ww + belly]), "pelvis", "trunk", 0.05)

    # ------------------------------------------------------------------ neck and head
    top = ends["head_top"].copy()
    hs = (0.55 + 0.45 * s) * var(0.025) * lerp(1.0, 0.96)
    face = {k: var(sd) for k, sd in (("cranium_w", 0.03), ("cranium_l", 0.03), ("jaw_w", 0.05), ("chin", 0.12),
                                     ("brow", 0.15), ("nose_l", 0.10), ("nose_w", 0.10), ("lips", 0.10),
                                     ("cheeks", 0.10), ("ears", 0.08), ("eyes", 0.10), ("neck", 0.05))}
    yh = top[1] - 0.006 * s
    nw = lerp(0.056, 0.048) * g_trunk ** 0.5 * s * face["neck"]
    B.cone("neck", np.array([0.0, neck[1] - 0.008 * s, neck_z - 0.010 * s]),
           np.array([0.0, yh - 0.012 * hs, top[2] - 0.170 * hs]), nw * 1.08, nw * 0.92, "neck", "head", 0.02)
    rz = 0.104 * hs
    B.ell("cranium", np.array([0.0, yh - 0.008 * hs, top[2] - rz]),
          np.array([0.076 * hs * face["cranium_w"], 0.096 * hs * face["cranium_l"], rz]), "neck", "head", 0.0)
    jaw_w = lerp(1.0, 0.92) * face["jaw_w"]
    B.ell("jaw", np.array([0.0, yh + 0.030 * hs, top[2] - 0.168 * hs]),
          np.array([0.058 * jaw_w, 0.066, 0.062]) * hs, "neck", "head", 0.03, R=_rot_x(-28))
    B.ell("chin", np.array([0.0, yh + 0.074 * hs, top[2] - 0.212 * hs]),
          np.array([0.022 * jaw_w, 0.018 * face["chin"], 0.017]) * hs, "neck", "head", 0.015)
    B.ell("brow", np.array([0.0, yh + 0.078 * hs, top[2] - 0.098 * hs]),
          np.array([0.056, 0.016 * face["brow"], 0.014]) * hs, "neck", "head", 0.02)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        B.ell(f"cheek_{side}", np.array([sx * 0.042 * hs, yh + 0.062 * hs, top[2] - 0.138 * hs]),
              np.array([0.024, 0.026, 0.020]) * hs * face["cheeks"], "neck", "head", 0.02)
        # ear: a flap whose front edge is sunk into the skull, blended with a radius of about
        # 3 voxels so its top and bottom tips merge robustly (a marginal contact would open a
        # tunnel behind the ear)
        ear = face["ears"]
        R_ear = _frame((0.0, 0.0, 1.0), (sx * 1.0, 0.55, 0.0))  # e1 up, e3 outwards-back (~29 deg)
        B.ell(f"ear_{side}", np.array([sx * (0.076 * face["cranium_w"] - 0.002) * hs, yh - 0.012 * hs,
                                       top[2] - 0.112 * hs]),
              np.array([0.030 * ear, 0.019 * ear, 0.011]) * hs, "neck", "head", 0.010 * hs, R=R_ear)
    # eye sockets are carved before the nose is added: carving after it hollowed the face behind
    # the nose bridge and turned the nose into a handle (genus 1 per eye)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        B.ell(f"eye_{side}", np.array([sx * 0.032 * hs, yh + 0.092 * hs, top[2] - 0.118 * hs]),
              np.array([0.016, 0.011 * face["eyes"], 0.010]) * hs, "neck", "head", 0.008, sign=-1)
    nl = face["nose_l"]
    # the nose sits on a wedge sunk into the face: a bare cone from the bridge to the tip left a
    # hole behind it where the face recedes (a handle)
    B.cone("nose_base", np.array([0.0, yh + 0.072 * hs, top[2] - 0.112 * hs]),
           np.array([0.0, yh + 0.084 * hs, top[2] - 0.152 * hs]), 0.010 * hs, 0.013 * hs, "neck", "head", 0.01)
    B.cone("nose", np.array([0.0, yh + 0.088 * hs, top[2] - 0.110 * hs]),
           np.array([0.0, yh + (0.090 + 0.024 * nl) * hs, top[2] - 0.150 * hs]), 0.0075 * hs,
           0.0105 * hs * face["nose_w"], "neck", "head", 0.008)
    B.ell("nostrils", np.array([0.0, yh + 0.097 * hs, top[2] - 0.150 * hs]),
          np.array([0.016 * face["nose_w"], 0.012, 0.009]) * hs, "neck", "head", 0.008)
    # upper jaw between nostrils and lips: one solid muzzle, no gap for the grid to tunnel through
    B.ell("maxilla", np.array([0.0, yh + 0.088 * hs, top[2] - 0.165 * hs]), np.array([0.026, 0.017, 0.022]) * hs,
          "neck", "head", 0.012)
    B.ell("lips", np.array([0.0, yh + 0.093 * hs, top[2] - 0.177 * hs]),
          np.array([0.024, 0.012 * face["lips"], 0.013]) * hs, "neck", "head", 0.012)

    # ------------------------------------------------------------------ arms and hands
    hand_w = var(0.03)
    finger_len = var(0.03)
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        grp = "arm_" + side
        sh, el, wr = j("shoulder_" + side), j("elbow_" + side), j("wrist_" + side)
        tip = ends["fingertip_" + side]
        u = _unit(el - sh)
        ga = g_arm * s
        la = np.linalg.norm(el - sh)
        lf = np.linalg.norm(wr - el)
        Ra = _frame(u, (0, 0, 1))  # e1 along the arm, e2 ~ front/back, e3 up
        B.ell(f"deltoid_{side}", sh + u * 0.018 * s + Z * 0.006 * s, np.array([0.076, 0.057, 0.054]) * ga * v_shoulder,
              "shoulder_" + side, grp, 0.0, R=Ra)
        B.cone(f"upper_arm_{side}", sh + u * 0.02 * s, el, 0.049 * ga, 0.038 * ga, "shoulder_" + side, grp, 0.02)
        B.ell(f"biceps_{side}", sh + u * 0.55 * la + Y * 0.010 * s, np.array([0.48 * la, 0.038 * ga, 0.034 * ga]),
              "shoulder_" + side, grp, 0.02, R=Ra)
        B.ell(f"elbow_{side}", el - Y * 0.004 * s, np.array([0.035, 0.036, 0.034]) * ga, "elbow_" + side, grp, 0.02,
              R=Ra)
        B.cone(f"forearm_{side}", el, wr, 0.036 * ga, 0.025 * ga, "elbow_" + side, grp, 0.02)
        B.ell(f"forearm_muscle_{side}", el + u * 0.30 * lf, np.array([0.36 * lf, 0.041 * ga, 0.036 * ga]),
              "elbow_" + side, grp, 0.025, R=Ra)
        B.ell(f"wrist_{side}", wr - u * 0.012 * s, np.array([0.030 * s, 0.029 * ga, 0.019 * ga]), "elbow_" + side, grp,
              0.012, R=Ra)
        # hand in its own frame: e_u along the hand, e_v towards the thumb (+Y), e_w dorsal (+Z)
        lh = np.linalg.norm(tip - wr)
        hsz = lh / 0.19
        eu = _unit(tip - wr)
        ev = _unit(Y - eu * (Y @ eu))
        ew = np.cross(eu, ev) * (-sx)  # +Z for both hands
        if ew[2] < 0:
            ew = -ew
        Rh = np.stack([eu, ev, ew])

        def hp(uu, vv, ww):
            return wr + hsz * (uu * eu + vv * ev + ww * ew)

        hw = hsz * hand_w
        B.box(f"palm_{side}", hp(0.052, -0.001, 0.000), np.array([0.048 * hsz, 0.038 * hw, 0.0145 * hsz]),
              0.0135 * hsz, "wrist_" + side, grp, 0.012, R=Rh)
        B.ell(f"palm_round_{side}", hp(0.048, 0.0, -0.001), np.array([0.052 * hsz, 0.041 * hw, 0.0150 * hsz]),
              "wrist_" + side, grp, 0.01, R=Rh)
        B.ell(f"heel_of_hand_{side}", hp(0.030, -0.018, -0.006), np.array([0.028, 0.022, 0.012]) * hsz,
              "wrist_" + side, grp, 0.01, R=Rh)
        # four fingers fused side by side: neighbours overlap by at least 3 mm along their whole
        # length (a marginal contact would let the grid open tunnels between them), so only
        # grooves show; index, middle, ring, little
        f_len = np.array([0.072, 0.082, 0.077, 0.062]) * finger_len
        f_rad = np.array([0.0104, 0.0108, 0.0101, 0.0090])
        taper = 0.93
        f_v = np.zeros(4)
        for fi in range(1, 4):
            f_v[fi] = f_v[fi - 1] - (taper * (f_rad[fi - 1] + f_rad[fi]) - 0.0032)
        f_v -= 0.5 * (f_v[0] + f_v[3]) - 0.001
        for fi in range(4):
            a = hp(0.090, f_v[fi], 0.002)
            b = hp(0.090 + f_len[fi], f_v[fi], -0.004)
            B.cone(f"finger{fi + 1}_{side}", a, b, f_rad[fi] * hsz, f_rad[fi] * taper * hsz, "wrist_" + side, grp,
                   0.003)
        B.ell(f"thenar_{side}", hp(0.036, 0.024, -0.006), np.array([0.032, 0.020, 0.013]) * hsz, "wrist_" + side, grp,
              0.012, R=Rh)
        t0, t1, t2 = hp(0.030, 0.034, -0.006), hp(0.062, 0.058, -0.010), hp(0.094, 0.072, -0.012)
        B.cone(f"thumb1_{side}", t0, t1, 0.0125 * hsz, 0.0105 * hsz, "wrist_" + side, grp, 0.006)
        B.cone(f"thumb2_{side}", t1, t2, 0.0105 * hsz, 0.0090 * hsz, "wrist_" + side, grp, 0.004)

    # ------------------------------------------------------------------ legs and feet
    for sx, side in ((-1.0, "l"), (1.0, "r")):
        grp = "leg_" + side
        hj, kn, an = j("hip_" + side), j("knee_" + side), j("ankle_" + side)
        gl = g_leg * s
        lt = np.linalg.norm(kn - hj)
        ls = np.linalg.norm(an - kn)
        # thigh: keep a gap between the inner thighs below the crotch
        top_t = hj + np.array([sx * 0.004 * s, 0.0, 0.005 * s])
        kn_t = kn + Z * 0.04 * s
        r_k = 0.054 * gl
        r_t = 0.080 * gl * lerp(1.0, 1.06)
        zc = crotch_z - 0.02 * s
        tt = (top_t[2] - zc) / (top_t[2] - kn_t[2])
        x_c = abs(top_t[0] + (kn_t[0] - top_t[0]) * tt)
        gap = 0.008 * s
        r_at = r_t + (r_k - r_t) * tt
        if x_c - r_at < gap:
            r_at = x_c - gap
            r_t = (r_at - r_k * tt) / (1.0 - tt)
        B.cone(f"thigh_{side}", top_t, kn_t, r_t, r_k, "hip_" + side, grp, 0.0)
        B.ell(f"quadriceps_{side}", hj + (kn - hj) * 0.45 + Y * 0.018 * s + X * sx * 0.012 * s,
              np.array([0.056 * gl, 0.060 * gl, 0.40 * lt]), "hip_" + side, grp, 0.04)
        gap_x = 0.008 * s
        add_r = np.array([0.045, 0.055, 0.16]) * gl
        add_c = hj + (kn - hj) * 0.28 + Y * 0.004 * s
        add_c[0] = sx * (gap_x + add_r[0] * 1.02)
        B.ell(f"adductor_{side}", add_c, add_r, "hip_" + side, grp, 0.04)
        B.ell(f"knee_{side}", kn + Y * 0.004 * s, np.array([0.046, 0.047, 0.055]) * gl, "knee_" + side, grp, 0.025)
        B.ell(f"kneecap_{side}", kn + Y * 0.036 * s + Z * 0.008 * s, np.array([0.028, 0.018, 0.032]) * gl,
              "knee_" + side, grp, 0.02)
        B.cone(f"shin_{side}", kn, an + Z * 0.035 * s, 0.047 * gl, 0.029 * gl, "knee_" + side, grp, 0.02)
        B.ell(f"calf_{side}", kn - Z * 0.30 * ls - Y * 0.022 * s + X * sx * 0.004 * s,
              np.array([0.046 * gl, 0.050 * gl, 0.30 * ls]), "knee_" + side, grp, 0.03)
        B.ell(f"ankle_{side}", an, np.array([0.034, 0.031, 0.032]) * s, "knee_" + side, grp, 0.02)
        # foot frame: e_u forward along the foot, e_v outwards, up = Z
        toe = ends["toe_" + side].copy()
        lfoot = 0.152 * H
        eu = _unit(np.array([toe[0] - an[0], toe[1] - (an[1] - 0.05 * s), 0.0]))
        ev = np.cross(eu, Z) * (-sx)
        if ev[0] * sx < 0:
            ev = -ev
        tip = np.array([toe[0], toe[1], 0.0]) + eu * 0.012 * s
        heel = tip - eu * lfoot
        fs = lfoot / 0.266
        Rf = np.stack([eu, ev, Z])

        def fp(uu, vv, zz):
            return heel + fs * (uu * eu + vv * ev) + zz * fs * Z

        B.ell(f"heel_{side}", fp(0.040, 0.0, 0.038), np.array([0.040, 0.033, 0.041]) * fs, "ankle_" + side, grp,
              0.02, R=Rf)
        B.ell(f"midfoot_{side}", fp(0.118, 0.008, 0.034), np.array([0.085, 0.040, 0.036]) * fs, "ankle_" + side, grp,
              0.02, R=Rf)
        B.ell(f"forefoot_{side}", fp(0.190, -0.002, 0.024), np.array([0.050, 0.050, 0.027]) * fs, "ankle_" + side,
              grp, 0.015, R=Rf)
        B.ell(f"toes_{side}", fp(0.236, -0.008, 0.017), np.array([0.030, 0.045, 0.018]) * fs, "ankle_" + side, grp,
              0.01, R=Rf)
        B.cone(f"instep_{side}", an + Z * 0.005 * s, fp(0.160, -0.004, 0.032), 0.034 * s, 0.020 * fs,
               "ankle_" + side, grp, 0.035)

    half_gap = 0.006 * s
    no_clip = (0.0, 0.0, 0.0, -1e3)
    return B.build(group_blend=[
        (0.0,) + no_clip,  # trunk
        (0.02 * s,) + no_clip,  # head and neck
        (0.022 * s,) + no_clip,  # arms
        (0.022 * s,) + no_clip,
        (0.045 * s, 1.0, 0.0, 0.0, half_gap),  # left leg: x <= -half_gap
        (0.045 * s, -1.0, 0.0, 0.0, half_gap),  # right leg: x >= half_gap
    ])

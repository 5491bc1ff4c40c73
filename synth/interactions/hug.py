"""``hug``: walk in, lean in from the ankles until the chests touch, wrap the arms round the
partner's back, sway, release.

The gap at which the chests touch comes from the two bodies' front profiles (:func:`_touch_gap`).
The taller person (A on a tie) opens the arms high and wraps them over the partner's shoulders,
the other opens low and wide and wraps round the partner's waist, so the arms pass at different
heights. The hold arm angles are searched once against the partner's skinned body
(:func:`_hold_arm`: wrist near a target on the back, arm outside the partner, hand on the
back); wrists are pushed away where the bodies still interpenetrate
(:func:`mhhi.synth.interactions.ik.clear_pair`). The pair sways slowly about its centre; clips
of >= 2.4 s end with the release.

Parameters: ``approach`` (m added to the touching gap before and after the hold), ``sway_hz``,
``sway_deg`` (the sway about the vertical axis), ``spread`` (m between the hand targets and the
back's midline; twice that for the person wrapping round the waist).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from mhhi.geometry import vertex_normals
from mhhi.skeleton import JOINTS, LOWER, PARTS, UPPER, clamp_to_limits
from mhhi.skinning import skin_vertices

from .common import D, arm_length, breathe, facing, ground, heading, smoothstep, window
from .ik import ARM, clear_pair, ik, wrist


def _part_vertices(actor, pose, parts):
    """Vertices of body ``parts`` of ``actor`` at ``pose`` (39,) with the pelvis moved to x = y = 0."""
    p = np.array(pose, dtype=np.float64)
    p[:2] = 0.0
    v = actor.skin(p[None])[0]
    return v[np.isin(actor.vertex_parts, [PARTS.index(n) for n in parts])]


def _touch_gap(actors, pa, pb, parts=("pelvis", "torso", "head", "thigh_l", "thigh_r")):
    """Pelvis distance along X at which A (facing +X, pose ``pa`` (39,)) and B (facing -X,
    ``pb``) first touch with ``parts``: the largest sum of their front extents over 2 cm (y, z)
    cells that both occupy."""
    ext = []
    for actor, pose, sgn in ((actors[0], pa, 1.0), (actors[1], pb, -1.0)):
        v = _part_vertices(actor, pose, parts)
        key = np.round(v[:, 1] / 0.02).astype(np.int64) * 100000 + np.round(v[:, 2] / 0.02).astype(np.int64)
        order = np.argsort(key)
        k, x = key[order], sgn * v[order, 0]
        starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
        ext.append(dict(zip(k[starts], np.maximum.reduceat(x, starts))))
    common = ext[0].keys() & ext[1].keys()
    return max(ext[0][c] + ext[1][c] for c in common)


def _back_depth(actor, lo="spine", hi="neck"):
    """Distance (m) from the spine-neck line back to the skin of the back, at rest."""
    j = actor.skeleton.rest_joints
    z0, z1 = j[JOINTS.index(lo), 2], j[JOINTS.index(hi), 2]
    v = actor.vertices[actor.vertex_parts == PARTS.index("torso")]
    v = v[(v[:, 2] > z0) & (v[:, 2] < z1) & (np.abs(v[:, 0]) < 0.06)]
    return float(j[JOINTS.index(lo), 1] - v[:, 1].min())


def _arm_radii(actor, side):
    """Radii (m) of ``actor``'s upper arm, forearm and hand about their bones at rest (85th
    percentile of the vertices' distances to the bone segment)."""
    j = actor.skeleton.rest_joints
    ch = [JOINTS.index(f"{n}_{side}") for n in ("shoulder", "elbow", "wrist")]
    out = []
    for (p0, p1), part in zip(((j[ch[0]], j[ch[1]]), (j[ch[1]], j[ch[2]]), (j[ch[2]], 2 * j[ch[2]] - j[ch[1]])),
                              ("upper_arm", "forearm", "hand")):
        v = actor.vertices[actor.vertex_parts == PARTS.index(f"{part}_{side}")]
        d = p1 - p0
        s = np.clip((v - p0) @ d / (d @ d), 0, 1)
        out.append(float(np.percentile(np.linalg.norm(v - p0 - s[:, None] * d, axis=1), 85)))
    return out


def _arm_points(J, side, n=8):
    """(G, 3n, 3) points along the upper arm, forearm and hand (0.45 forearm lengths past the
    wrist) of joint sets ``J (G, 17, 3)``; returns the points and the segment index of each."""
    s, e, w = (J[:, JOINTS.index(f"{k}_{side}")] for k in ("shoulder", "elbow", "wrist"))
    h = w + 0.45 * (w - e)
    f = np.linspace(0.15, 1.0, n)[None, :, None]
    pts = np.concatenate([s[:, None] + f * (e - s)[:, None], e[:, None] + f * (w - e)[:, None], w[:, None] + f * (h - w)[:, None]], 1)
    return pts, np.repeat(np.arange(3), n)


def _hold_arm(me, pose, side, verts, normals, target, pref, clearance=-0.002):
    """Arm angles (raise, swing, elbow, twist; radians, (4,)) of ``me`` at ``pose`` (39,) for a
    hug hold: the wrist near ``target`` (3,) with the arm ``clearance`` outside the partner's
    surface ``verts``/``normals`` (N, 3), near the designed ``pref`` (4,). A coarse grid
    search with the arm as capsules (:func:`_arm_radii`), then a local refinement with the
    skinned vertices of the arm."""
    dofs = ARM[side]
    lo, hi = LOWER[dofs], UPPER[dofs]
    rad3 = _arm_radii(me, side)
    rad = np.repeat(np.asarray(rad3), 8) + 0.01
    arm = np.flatnonzero(np.isin(me.vertex_parts, [PARTS.index(f"{p}_{side}") for p in ("upper_arm", "forearm", "hand")]))[::2]
    is_hand = me.vertex_parts[arm] == PARTS.index(f"hand_{side}")
    sh = me.joints(pose[None])[0, JOINTS.index(f"shoulder_{side}")]
    within = np.linalg.norm(verts - sh, axis=1) < 1.1 * arm_length(me, side) + 0.2  # the partner within reach
    verts, normals = verts[within], normals[within]
    tree = cKDTree(verts, balanced_tree=False, compact_nodes=False)

    def signed(pts):
        d, i = tree.query(pts.reshape(-1, 3), distance_upper_bound=0.1)
        far = ~np.isfinite(d)  # farther than 10 cm from the surface: taken as outside
        i = np.minimum(i, len(verts) - 1)
        inside = (np.einsum("ij,ij->i", pts.reshape(-1, 3) - verts[i], normals[i]) < 0) & ~far
        return np.where(far, 0.1, np.where(inside, -d, d)).reshape(pts.shape[:-1])

    def cost(Q, exact):
        P = np.repeat(pose[None], len(Q), 0)
        P[:, dofs] = Q
        J = me.joints(P)
        on_back = 0.0
        if exact:
            sd = signed(skin_vertices(me.skeleton, me.weights[arm], me.vertices[arm], P, method=me.skinning))
            pen = np.maximum(clearance - sd, 0.0)
            on_back = np.maximum(sd[:, is_hand].min(1) - 0.005, 0.0) ** 2  # the hand lies on the partner
            # and the partner's surface inside the arm (the arm as capsules)
            ch = [J[:, JOINTS.index(f"{n}_{side}")] for n in ("shoulder", "elbow", "wrist")]
            segs = ((ch[0], ch[1]), (ch[1], ch[2]), (ch[2], ch[2] + 0.45 * (ch[2] - ch[1])))
            for (p0, p1), r_ in zip(segs, rad3):
                d = (p1 - p0)[:, None]
                x = verts[None] - p0[:, None]
                u = np.clip(np.einsum("gnk,gnk->gn", x, d) / np.einsum("gnk,gnk->gn", d, d), 0, 1)
                dist = np.linalg.norm(x - u[..., None] * d, axis=-1)
                pen = np.concatenate([pen, np.maximum(r_ + clearance - dist, 0.0)], 1)
        else:
            pen = np.maximum(rad + clearance - signed(_arm_points(J, side)[0]), 0.0)
        err = np.linalg.norm(J[:, JOINTS.index(f"wrist_{side}")] - target, axis=1)
        return err ** 2 + 50.0 * (pen ** 2).sum(1) / (1.0 if exact else 0.1 * len(arm) / 24) + 2e-3 * ((Q - pref) ** 2).sum(1) + 8.0 * on_back

    g = np.meshgrid(*[np.deg2rad(np.arange(a, b + 1e-9, st)) for a, b, st in
                      ((-75, 75, 15), (0, 135, 15), (20, 140, 20), (-90, 90, 30))], indexing="ij")
    Q = np.clip(np.stack([x.ravel() for x in g], 1), lo, hi)
    c = np.concatenate([cost(Q[i:i + 4000], False) for i in range(0, len(Q), 4000)])
    best = Q[np.argmin(c)]
    step = np.deg2rad(np.array([7.5, 7.5, 10.0, 15.0]))
    offs = np.stack(np.meshgrid(*[[-1, 0, 1]] * 4, indexing="ij"), -1).reshape(-1, 4)
    for _ in range(4):
        for _ in range(3):
            cand = np.clip(best + offs * step, lo, hi)
            cc = cost(cand, True)
            if np.argmin(cc) == 40:  # the centre of the 3^4 stencil
                break
            best = cand[np.argmin(cc)]
        step = step / 2
    return best


def choreography(actors, t, rng, params):
    """(T, 2, 39) poses of the hug at times ``t`` (T,) s, in the local frame of
    :func:`~.common.facing` (see the module doc); ``params`` complete."""
    a, b = actors
    T = len(t)
    dur = t[-1] + (t[1] - t[0])
    tempo = rng.uniform(0.85, 1.15)
    deg = np.deg2rad
    pa, pb = facing(actors, T, 1.0)
    pa, pb = breathe(pa, t, rng, 1.0), breathe(pb, t, rng, 1.0)
    # approach -> hold with a sway -> release (clips of >= 2.4 s; shorter ones end in the hold)
    t_in, ramp = 0.05, 0.6 / tempo
    t_out = dur - 0.05 if dur >= 2.4 else dur + 10.0
    w = window(t, t_in, t_out, ramp)
    for p in (pa, pb):
        p[:, D("pelvis_pitch")] += deg(rng.uniform(6, 9)) * w  # lean in from the ankles: the feet stay apart
        p[:, D("clavicle_l_protract")] += deg(20) * w  # shoulders forward, round the partner
        p[:, D("clavicle_r_protract")] += deg(20) * w
        p[:, D("neck_twist")] += deg(40) * w  # each head turned to its left, beside the partner's
        p[:, D("spine_lateral")] -= deg(3) * w
    # the taller person goes over the partner's shoulders (shoulders raised), the other under
    # the partner's arms (shoulders lowered)
    over = 0 if a.skeleton.stature() >= b.skeleton.stature() else 1
    under = 1 - over
    for k, p in enumerate((pa, pb)):
        for s_ in "lr":
            p[:, D(f"clavicle_{s_}_elevate")] += deg(12.0 if k == over else -12.0) * w
    # gap: chests touching in the hold (from the hold poses' front profiles), apart before
    pa, pb = ground(a, pa), ground(b, pb)  # (the height does not depend on x)
    k_hold = int(np.argmax(w))
    g_touch = _touch_gap(actors, pa[k_hold], pb[k_hold])
    gap = (g_touch + params["approach"]) * (1 - w) + (g_touch + rng.uniform(0.0, 0.005)) * w
    pa[:, 0], pb[:, 0] = -gap / 2, gap / 2
    # sway: the pair rocks about the vertical axis through its centre, weight shifting
    sway = w * deg(params["sway_deg"]) * rng.uniform(0.8, 1.2) * np.sin(2 * np.pi * params["sway_hz"] * tempo * (t - t_in) + rng.uniform(-0.5, 0.5))
    c, s = np.cos(sway), np.sin(sway)
    for p in (pa, pb):
        x, y = p[:, 0].copy(), p[:, 1].copy()
        p[:, 0], p[:, 1] = c * x - s * y, s * x + c * y
        p[:, D("pelvis_yaw")] += sway
    # arms: hanging -> open -> round the partner -> open -> hanging. The taller person
    # ("over") opens high, arms above horizontal, and wraps over the partner's shoulders onto
    # the upper back; the other ("under") opens low and wide and wraps under the partner's
    # arms round the waist / lower back, so during the approach the two people's arms pass
    # at different heights. The hold arm poses are searched on the hold frame
    # (:func:`_hold_arm`): the under arms clear of the partner's body, then the over arms
    # clear of the partner's body and arms. Open -> hold is interpolated in angle space.
    w_open = window(t, t_in, t_out, 0.6 * ramp)
    w_close = window(t, t_in + 0.4 * ramp, t_out - 0.4 * ramp, 0.6 * ramp)
    base = [pa.copy(), pb.copy()]
    roles = {over: dict(open=np.array([12.0, 40.0, 50.0, 0.0]), wrap=np.array([25.0, 75.0, 100.0, -35.0]),
                        height=0.5, spread=params["spread"]),
             under: dict(open=np.array([-55.0, 35.0, 35.0, 0.0]), wrap=np.array([-45.0, 65.0, 100.0, -10.0]),
                         height=0.1, spread=2 * params["spread"])}
    arm_parts = [PARTS.index(f"{p}_{s}") for p in ("upper_arm", "forearm", "hand") for s in "lr"]

    def frame(k, P):
        """``k``'s partner at poses P (T, 39): spine, neck, forward, right."""
        J = actors[1 - k].joints(P)
        fwd_o, right_o = heading(P)
        return J[:, JOINTS.index("spine")], J[:, JOINTS.index("neck")], fwd_o, right_o

    hold = {}  # (k, side) -> hold arm angles
    held = [base[0][k_hold].copy(), base[1][k_hold].copy()]
    for h_ in held:
        h_[[D("wrist_l_deviate"), D("wrist_r_deviate")]] = deg(-30.0)  # as in the hold (below)
    for k in (under, over):
        me, other, R = actors[k], actors[1 - k], roles[k]
        po = held[1 - k]
        v = other.skin(po[None])[0]
        f = np.asarray(other.faces)
        n = vertex_normals(v, f)
        keep = ~np.isin(other.vertex_parts, arm_parts) if k == under else np.ones(len(v), bool)
        sp, nk, fwd_o, right_o = (x[0] for x in frame(k, po[None]))
        for side, sgn in (("r", 1.0), ("l", -1.0)):
            target = sp + R["height"] * (nk - sp) - (_back_depth(other) + 0.03) * fwd_o - sgn * R["spread"] * right_o
            q = _hold_arm(me, held[k], side, v[keep], n[keep], target, deg(R["wrap"] * [1, 1, 1, sgn]))
            hold[k, side] = q
            held[k][ARM[side]] = q

    # the arm trajectories, designed in angle space (the IK then only applies the pushes
    # of :func:`clear_pair`: its targets are the designed wrist positions, moved away from
    # the partner where the bodies interpenetrate)
    refs = {}
    for k in (0, 1):
        for side, sgn in (("r", 1.0), ("l", -1.0)):
            hang = base[k][:, ARM[side]]
            open_ = deg(roles[k]["open"] * [1, 1, 1, sgn])[None]
            refs[k, side] = hang + w_open[:, None] * (open_ - hang) + smoothstep(w_close)[:, None] * (hold[k, side][None] - open_)

    spines = [frame(k, base[1 - k])[0] for k in (0, 1)]  # the partner's spine joint (T, 3)

    def solve(push):
        out = [base[0].copy(), base[1].copy()]
        for k in (0, 1):
            p = out[k]
            sp = spines[k]
            for side in "lr":
                p[:, ARM[side]] = refs[k, side]
            p = clamp_to_limits(p)
            if push is not None:
                for side in "lr":
                    x = wrist(actors[k], p, side)
                    away = x - sp
                    away[:, 2] = 0.0
                    away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
                    away[:, 2] = 1.0 if k == over else -0.5
                    p = ik(actors[k], p, side, x + push[:, None] * away, ref=refs[k, side])
            for side in "lr":
                p[:, D(f"wrist_{side}_deviate")] = deg(-30.0) * w_close  # the hand follows the curve of the back
            out[k] = clamp_to_limits(p)
        return out[0], out[1]

    pa, pb = clear_pair(actors, solve)
    return np.stack([pa, pb], 1)

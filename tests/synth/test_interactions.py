"""The procedural two-person interactions (mhhi.synth.interactions): shape, joint limits,
floor contact, smoothness, interpenetration within tolerance, determinism, and each
interaction's own choreography (the hug's hold, the strikes, the vault)."""
import numpy as np
import pytest

from mhhi.skeleton import JOINTS, within_limits
from mhhi.synth.contact import PENETRATION_TOLERANCE, interpenetration
from mhhi.synth.interactions import INTERACTIONS, MotionClip, generate_interaction, interaction_names

FPS = 44.0
N = 40
#: long clips (2.7 s at 22 fps): every phase of every interaction, including the releases
#: (the tests on them, and on the hug of other pairs, are marked slow: a minute of generation).
#: The choreography is timed in seconds, so half the frame rate samples the same phases at
#: half the generation cost; the thresholds below are in seconds where they count frames.
N_LONG, LONG_FPS = 60, 22.0
#: joint speed bound (m/s) between consecutive frames; fast arm moves stay below ~4 m/s
MAX_JOINT_SPEED = 5.0
#: the interactions generated from their defaults alone (``bvh`` needs recorded files)
GENERATED = [n for n in interaction_names() if not INTERACTIONS[n].required]
CONTACT = [n for n in GENERATED if INTERACTIONS[n].contact]


# ----------------------------------------------------------------------------- generators
@pytest.fixture(scope="module")
def actors():
    from mhhi.synth.actors.generator import generate_actor
    from mhhi.synth.actors.proportions import ShapeParams

    return (generate_actor("A", ShapeParams(height=1.80, build=0.55, femininity=0.0), seed=1),
            generate_actor("B", ShapeParams(height=1.66, build=0.40, femininity=1.0), seed=2))


@pytest.fixture(scope="module")
def clips(actors):
    return {n: generate_interaction(n, actors, N, fps=FPS, seed=0) for n in GENERATED}


@pytest.fixture(scope="module")
def long_clips(actors):
    return {n: generate_interaction(n, actors, N_LONG, fps=LONG_FPS, seed=1) for n in GENERATED}


@pytest.mark.parametrize("name", GENERATED)
def test_clip_shape_within_limits_and_on_the_floor(name, clips, actors):
    c = clips[name]
    assert isinstance(c, MotionClip) and c.name == name and c.fps == FPS and c.seed == 0
    assert c.poses.shape == (N, 2, 39) and c.poses.dtype == np.float64
    assert c.penetration_mm.shape == (N,) and c.contact_mm.shape == (N,)
    _check_limits_floor(name, c, actors)


def _airborne(zmin):
    """(T,) bool: frames of one contiguous block where the lowest point is above 2 cm."""
    up = zmin > 0.02
    if up.any():
        i = np.flatnonzero(up)
        assert np.all(up[i[0]:i[-1] + 1]), "airborne frames are not one contiguous flight"
    return up


def _check_limits_floor(name, c, actors):
    assert np.all(within_limits(c.poses))
    for k, actor in enumerate(actors):
        zmin = actor.skin(c.poses[:, k])[..., 2].min(axis=-1)
        assert zmin.min() >= -0.01, f"{name}: actor {k} below the floor ({zmin.min():.3f} m)"
        # only the vaulter of the leapfrog leaves the ground, in one flight
        grounded = ~_airborne(zmin) if (name, k) == ("leapfrog", 0) else np.ones(len(zmin), bool)
        assert zmin[grounded].max() <= 0.02, f"{name}: actor {k} floats ({zmin[grounded].max():.3f} m)"


@pytest.mark.parametrize("name", GENERATED)
def test_clip_moves_below_the_joint_speed_bound(name, clips, actors):
    c = clips[name]
    _check_speed(name, c, actors)
    # the generated motion actually moves
    assert np.abs(np.diff(c.poses[:, :, 3:], axis=0)).max() > 1e-3


def _check_speed(name, c, actors):
    for k, actor in enumerate(actors):
        J = actor.joints(c.poses[:, k])
        speed = np.linalg.norm(np.diff(J, axis=0), axis=-1) * c.fps
        f, j = np.unravel_index(speed.argmax(), speed.shape)
        assert speed.max() < MAX_JOINT_SPEED, f"{name}: actor {k} {JOINTS[j]} at {speed.max():.2f} m/s (frame {f})"


@pytest.mark.parametrize("name", GENERATED)
def test_recorded_penetration_is_the_measured_one_within_tolerance(name, clips, actors):
    c = clips[name]
    a, b = actors
    depth, dist = interpenetration(a, a.skin(c.poses[:, 0]), b, b.skin(c.poses[:, 1]))
    np.testing.assert_allclose(c.penetration_mm, depth * 1000)
    np.testing.assert_allclose(c.contact_mm, dist * 1000)
    assert np.all(c.penetration_mm <= PENETRATION_TOLERANCE * 1000 + 1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", GENERATED)
def test_long_clip_every_phase_within_limits_speed_and_tolerance(name, long_clips, actors):
    """2.7 s: every phase (the releases, B's full turn in the dance, the leapfrog's
    landing) within the limits, on the floor, below the joint speed bound, within tolerance."""
    c = long_clips[name]
    assert c.poses.shape == (N_LONG, 2, 39)
    _check_limits_floor(name, c, actors)
    _check_speed(name, c, actors)
    assert np.all(c.penetration_mm <= PENETRATION_TOLERANCE * 1000 + 1e-9)
    if INTERACTIONS[name].contact:
        assert c.contact_mm.min() < 50.0


@pytest.mark.parametrize("name", CONTACT)
def test_contact_interactions_touch(name, clips):
    c = clips[name]
    assert c.contact_mm.min() < 50.0, f"{name}: bodies never closer than {c.contact_mm.min():.1f} mm"


def test_walk_around_keeps_distance(clips):
    c = clips["walk-around"]
    assert c.contact_mm.min() > 100.0
    # they walk: each pelvis travels at a walking pace
    v = np.linalg.norm(np.diff(c.poses[:, :, :2], axis=0), axis=-1) * c.fps
    assert 0.4 < v.mean() < 1.5


@pytest.mark.parametrize("name", GENERATED)
def test_same_seed_same_clip_other_seed_other_clip(name, actors):
    x = generate_interaction(name, actors, 8, seed=3)
    y = generate_interaction(name, actors, 8, seed=3)
    z = generate_interaction(name, actors, 8, seed=4)
    np.testing.assert_array_equal(x.poses, y.poses)
    assert not np.allclose(x.poses, z.poses)


# ----------------------------------------------------------------------------- hug, martial arts, leapfrog
def _part_vertices(actor, verts, parts):
    from mhhi.skeleton import PARTS

    return verts[..., np.isin(actor.vertex_parts, [PARTS.index(p) for p in parts]), :]


def _nearest(p, q):
    """(T,) smallest distance between point sets p (T, n, 3) and q (T, m, 3)."""
    from scipy.spatial import cKDTree

    return np.array([cKDTree(q[f]).query(p[f])[0].min() for f in range(len(p))])


HANDS = ("hand_l", "hand_r")


def _forward(poses):
    yaw = poses[:, 3]
    return np.stack([-np.sin(yaw), np.cos(yaw), np.zeros(len(yaw))], 1)


@pytest.mark.slow
def test_hug_chests_touch_and_hands_on_the_partners_back(long_clips, actors):
    c = long_clips["hug"]
    t = np.arange(N_LONG) / LONG_FPS
    hold = (t > 0.9) & (t < 1.8)  # approach done by ~0.75 s, release starts after ~1.95 s
    assert np.mean(c.contact_mm[hold] <= 30.0) >= 0.8, np.round(c.contact_mm[hold])
    assert c.contact_mm[0] > 100.0 and c.contact_mm[-1] > 100.0  # apart before and after
    J = [actors[k].joints(c.poses[:, k]) for k in range(2)]
    V = [actors[k].skin(c.poses[:, k]) for k in range(2)]
    for k in range(2):
        o = 1 - k
        fwd = _forward(c.poses[:, o])
        chest = J[o][:, JOINTS.index("spine")]
        for side in "lr":
            hand = _part_vertices(actors[k], V[k], [f"hand_{side}"])
            d = _nearest(hand[hold], V[o][hold])
            # A's hands lie on B's upper back; B's (shorter) arms round A's broader torso end
            # a little short of the skin
            limit = 0.04 if k == 0 else 0.10
            assert np.median(d) < limit, f"actor {k} {side} hand {np.median(d) * 1000:.0f} mm from the partner"
            # ... on the partner's back: behind the partner's spine joint
            centre = hand.mean(axis=1)
            behind = np.einsum("ij,ij->i", centre - chest, fwd)[hold]
            assert np.all(behind < -0.03), f"actor {k} {side} hand not behind the partner ({behind.max():.3f} m)"


@pytest.mark.slow
def test_martial_arts_strikes_reach_the_partner(long_clips, actors):
    c = long_clips["martial-arts"]
    assert c.contact_mm.min() < 100.0
    V = [actors[k].skin(c.poses[:, k]) for k in range(2)]
    # a striking hand (or foot) gets within 10 cm of the partner's body, in several exchanges
    near = np.zeros(N_LONG, bool)
    for k in range(2):
        limbs = _part_vertices(actors[k], V[k], HANDS + ("foot_l", "foot_r"))
        near |= _nearest(limbs, V[1 - k]) < 0.10
    episodes = np.count_nonzero(np.diff(near.astype(int)) == 1) + int(near[0])
    assert episodes >= 2, f"only {episodes} strike(s) reach the partner"
    # while they stay apart otherwise (no clinch): most frames the bodies are > 10 cm apart
    assert np.mean(c.contact_mm > 100.0) > 0.4


@pytest.mark.slow
def test_leapfrog_vault_clears_the_back(long_clips, actors):
    from scipy.spatial import cKDTree

    c = long_clips["leapfrog"]
    a, b = actors
    va, vb = a.skin(c.poses[:, 0]), b.skin(c.poses[:, 1])
    zmin = va[..., 2].min(axis=-1)
    fly = _airborne(zmin)
    assert fly.sum() / LONG_FPS >= 0.45, f"flight of only {fly.sum() / LONG_FPS:.2f} s"
    i = np.flatnonzero(fly)
    assert i[0] > 0 and i[-1] < N_LONG - 1  # take-off and landing inside the clip
    # pelvis height: a single arc over the flight, higher than at take-off by > 15 cm
    z = c.poses[i, 0, 2]
    assert z.max() - z[0] > 0.15 and 0 < np.argmax(z) < len(z) - 1
    assert np.all(np.diff(np.sign(np.diff(z)))[np.abs(np.diff(z))[1:] > 1e-3] <= 0)
    # B stays crouched (pelvis low) and grounded (generic floor check)
    assert c.poses[:, 1, 2].max() < 0.8 * b.skeleton.rest_joints[0, 2]
    # A starts behind B and ends in front of B (B's facing)
    fwd = _forward(c.poses[:, 1])
    along = np.einsum("ij,ij->i", c.poses[:, 0, :3] - c.poses[:, 1, :3], fwd)
    assert along[0] < -0.4 and along[-1] > 0.4
    # A's legs and body (the hands aside, they push on the back): wherever they pass over
    # B's back (within 4 cm horizontally) they are above it, by > 3 cm; the legs astride
    # pass beside it, the pelvis over it
    legs_body = _part_vertices(a, va, ["pelvis", "torso", "head", "thigh_l", "thigh_r", "shin_l", "shin_r", "foot_l", "foot_r"])
    back = _part_vertices(b, vb, ["torso", "pelvis", "head"])
    over = 0
    for f in i:
        tree = cKDTree(back[f, :, :2])
        for p, n in zip(legs_body[f], tree.query_ball_point(legs_body[f, :, :2], 0.04)):
            if n:
                over += 1
                assert p[2] > back[f, n, 2].max() + 0.03, f"frame {f}: A ({p[2]:.2f} m) not above B's back"
    assert over / LONG_FPS > 100 / FPS, over / LONG_FPS  # A really passes over B (> 100 vertex-frames at 44 fps)


@pytest.mark.slow
def test_leapfrog_hands_on_the_back(long_clips, actors):
    c = long_clips["leapfrog"]
    a, b = actors
    va, vb = a.skin(c.poses[:, 0]), b.skin(c.poses[:, 1])
    i = np.flatnonzero(_airborne(va[..., 2].min(axis=-1)))
    # A's hands push on B's back in the first half of the flight: on B's torso, from above
    hands = _part_vertices(a, va, HANDS)
    torso = _part_vertices(b, vb, ["torso"])
    plant = i[: len(i) // 2]
    d = _nearest(hands[plant], torso[plant])
    on = plant[d < 0.04]
    assert len(on) / LONG_FPS >= 0.11, np.round(d * 1000)  # hands on the back for > 0.1 s
    assert np.all(hands[on].mean(axis=1)[:, 2] > torso[on][..., 2].mean(axis=1))


@pytest.fixture(scope="module")
def hug_pairs():
    """The suite's default pair (similar heights) and two seeded random pairs, the first
    actor taller in one and shorter in the other (heights 1.55-1.95 m)."""
    from mhhi.synth.actors.generator import generate_actor
    from mhhi.synth.actors.proportions import ShapeParams
    from mhhi.synth.pipeline import SynthConfig, generate_actors

    pairs = {"default": tuple(generate_actors(SynthConfig(texture_size=64)))}
    rng = np.random.default_rng(7)
    for k in range(2):
        sh = [ShapeParams(height=rng.uniform(1.55, 1.95), build=rng.uniform(0.2, 0.8), femininity=rng.uniform(0, 1))
              for _ in range(2)]
        pairs[f"rand{k}"] = (generate_actor("A", sh[0], seed=10 + k, target_faces=15000, texture_size=64),
                             generate_actor("B", sh[1], seed=20 + k, target_faces=15000, texture_size=64))
    h = {n: [p.skeleton.stature() for p in pair] for n, pair in pairs.items()}
    assert h["rand0"][0] > h["rand0"][1] + 0.1 and h["rand1"][0] < h["rand1"][1] - 0.1  # both orders
    return pairs


@pytest.mark.slow
@pytest.mark.parametrize("pair, seed", [("default", 0), ("rand0", 1), ("rand1", 2)])
def test_hug_any_pair_within_tolerance_and_touching(hug_pairs, pair, seed):
    """The hug (approach, hold, release: 60 frames at 22 fps = 2.7 s) for pairs of other
    heights and builds: no unresolvable interpenetration, within tolerance, the bodies touch
    in the hold and are apart before and after, smooth."""
    actors = hug_pairs[pair]
    fps = 22.0
    c = generate_interaction("hug", actors, 60, fps=fps, seed=seed)
    assert c.penetration_mm.max() <= PENETRATION_TOLERANCE * 1000 + 1e-9
    t = np.arange(60) / fps
    hold = (t > 0.9) & (t < 1.8)
    assert np.all(c.contact_mm[hold] <= 30.0), np.round(c.contact_mm[hold])
    assert c.contact_mm[0] > 100.0 and c.contact_mm[-1] > 100.0
    _check_limits_floor("hug", c, actors)
    _check_speed("hug", c, actors)

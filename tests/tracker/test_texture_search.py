"""Colour search over the head's twist (tracker/texture_search.py)."""
import numpy as np
import pytest

from mhhi.camera import Camera
from mhhi.raster import depth_map
from mhhi.sequence import Sequence
from mhhi.skeleton import dof_index
from mhhi.tracker.texture_search import colour_cost, learn_vertex_colours, moved_vertices, search_rotation


def _camera():
    """Looks down the world -y axis from y = 3 (so +y normals face it), 100x80 pixels."""
    R = np.array([[-1.0, 0, 0], [0, 0, -1], [0, -1, 0]])  # forward -y, image up +z
    t = -R @ np.array([0.0, 3.0, 0.0])
    return Camera(name="c", K=np.array([[100.0, 0, 49.5], [0, 100.0, 39.5], [0, 0, 1]]), dist=np.zeros(5), R=R, t=t,
                  width=100, height=80)


def test_colour_cost_by_hand():
    """Four vertices in front of one camera: two visible (colour error 10 and 200 -> truncated
    to 150), one facing away, one behind the scene's depth. s = (10 + 150) / 2."""
    cam = _camera()
    img = np.zeros((80, 100, 3), np.uint8)
    img[...] = (100, 50, 0)
    X = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    N = np.array([[0.0, 1, 0], [0, 1, 0], [0, -1, 0], [0, 1, 0]])  # the third faces away
    from mhhi.tracker.texture_search import VertexColours

    model = VertexColours(np.array([[90.0, 50, 0], [100, 250, 0], [100, 50, 0], [100, 50, 0]]), np.ones(4, bool))
    scene = np.full((80, 100), np.inf)
    iu, iv = np.rint(cam.project(X[3:])[0]).astype(int)
    scene[iv, iu] = 1.0  # something 1 m from the camera in front of the fourth vertex (3 m)
    cost, count = colour_cost(X[None], N[None], np.arange(4), model, [cam], [img], [scene])
    assert count[0] == 2
    assert cost[0] == pytest.approx((10 + 150) / 2)
    # a vertex the model never saw is not scored
    model.known[0] = False
    cost, count = colour_cost(X[None], N[None], np.arange(4), model, [cam], [img], [scene])
    assert count[0] == 1 and cost[0] == pytest.approx(150)


def test_learned_colours_are_the_pixels_under_visible_vertices():
    """A square facing the camera on a two-coloured image: each vertex learns the colour of
    its pixel; with an occluder in front of everything nothing is learned."""
    cam = _camera()
    g = np.linspace(-0.3, 0.3, 7)
    xx, zz = np.meshgrid(g, g)
    V = np.stack([xx.ravel(), np.zeros(xx.size), zz.ravel()], 1)
    idx = np.arange(49).reshape(7, 7)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    from mhhi.geometry import vertex_normals

    if (vertex_normals(V, faces)[:, 1] < 0).any():  # wind the square towards the camera (+y)
        faces = faces[:, ::-1].copy()
    img = np.zeros((80, 100, 3), np.uint8)
    img[:, :50] = (200, 0, 0)
    img[:, 50:] = (0, 0, 200)
    m = learn_vertex_colours(V, faces, [cam], [img])
    u = cam.project(V)[:, 0]
    assert m.known.all()
    np.testing.assert_array_equal(m.colours[u < 49.0], [[200, 0, 0]] * int((u < 49.0).sum()))
    np.testing.assert_array_equal(m.colours[u > 50.0], [[0, 0, 200]] * int((u > 50.0).sum()))
    m = learn_vertex_colours(V, faces, [cam], [img], [np.full((80, 100), 0.5)])
    assert not m.known.any()


def test_moved_vertices_of_the_neck_twist_are_the_head(capsule_actor):
    from mhhi.skeleton import PARTS

    moved = moved_vertices(capsule_actor, capsule_actor.rest_pose(), "neck_twist")
    head = capsule_actor.vertex_parts == PARTS.index("head")
    assert moved[head].all()
    assert not moved[capsule_actor.vertex_parts == PARTS.index("pelvis")].any()


@pytest.fixture(scope="module")
def rendered(small_sequence):
    seq = Sequence.open(small_sequence)
    P = seq.gt.poses()
    cams, actors = seq.cameras, seq.actors
    images = {f: [seq.image(c, f) for c in range(seq.n_cameras)] for f in (0, 3)}
    occ = {f: [[depth_map(c, actors[1 - k].skin(P[f, 1 - k]), actors[1 - k].faces) for c in cams] for k in range(2)]
           for f in (0, 3)}
    models = [learn_vertex_colours(actors[k].skin(P[0, k]), actors[k].faces, cams, images[0], occ[0][k]) for k in range(2)]
    return dict(seq=seq, P=P, cams=cams, actors=actors, images=images, occ=occ, models=models)


@pytest.mark.slow
def test_the_true_twist_has_the_lowest_colour_cost_on_a_mitsuba_render(rendered):
    """On the Mitsuba-rendered fixture (4 views at 324x243), colours learned on frame 0 from
    the true poses score the true twist of frame 3 lower than twists 30 degrees off."""
    r = rendered
    for k in range(2):
        actor = r["actors"][k]
        _, info = search_rotation(actor, r["P"][3, k], "neck_twist", r["models"][k], r["cams"], r["images"][3],
                                  r["occ"][3][k])
        off, cost = info["offsets_deg"], info["costs"]
        c0 = cost[np.argmin(np.abs(off))]
        for o in (-30, 30):
            i = np.argmin(np.abs(off - o))
            if abs(off[i] - o) < 1 and np.isfinite(cost[i]):  # inside the joint limits
                assert c0 < cost[i], (k, o, c0, cost[i])
        assert info["samples"] >= 30


@pytest.mark.slow
@pytest.mark.parametrize("offset_deg", [-35.0, 30.0])
def test_search_recovers_a_twisted_head(rendered, offset_deg):
    """Started 30-35 degrees off the true twist, the search lands within 8 degrees of it."""
    r = rendered
    j = dof_index("neck_twist")
    for k in range(2):
        start = r["P"][3, k].copy()
        start[j] += np.radians(offset_deg)
        out, info = search_rotation(r["actors"][k], start, "neck_twist", r["models"][k], r["cams"], r["images"][3],
                                    r["occ"][3][k])
        assert abs(np.degrees(out[j] - r["P"][3, k, j])) < 8.0, (k, info["chosen_deg"])
        np.testing.assert_array_equal(np.delete(out, j), np.delete(start, j))  # only the searched DOF moves


@pytest.mark.slow
def test_a_hidden_head_keeps_its_pose(rendered):
    r = rendered
    wall = [np.full((c.height, c.width), 0.01) for c in r["cams"]]  # something in front of everything
    start = r["P"][3, 0].copy()
    start[dof_index("neck_twist")] += 0.5
    out, info = search_rotation(r["actors"][0], start, "neck_twist", r["models"][0], r["cams"], r["images"][3], wall)
    assert info["samples"] == 0 and info["chosen_deg"] == 0.0
    np.testing.assert_array_equal(out, start)


def test_tracker_names_an_unknown_texture_dof():
    from mhhi.tracker.interface import TrackerError
    from mhhi.tracker.registry import make_tracker

    with pytest.raises(TrackerError, match="texture_dofs: unknown DOF 'nose_wiggle'"):
        make_tracker("liu2011", texture_dofs="neck_twist, nose_wiggle", n_samples=20)

"""The interaction registry (mhhi.synth.interactions.registry): names, descriptions, validation
of a call, every entry generating a clip, and recorded BVH motion through the registry."""
import numpy as np
import pytest

from mhhi.skeleton import within_limits
from mhhi.synth.bvh_io import read_bvh, write_bvh
from mhhi.synth.interactions import (
    INTERACTIONS,
    MotionClip,
    generate_interaction,
    get_interaction,
    interaction_description,
    interaction_names,
)
from mhhi.synth.retarget import CMU_SCALE, retarget

CMU_FIXTURE = "mocap/cmu_19_01.bvh"
#: the order of ``mhhi synth --help``
CLI_ORDER = ["dance", "martial-arts", "hug", "handshake", "leapfrog", "walk-around", "bvh"]


@pytest.fixture(scope="module")
def actors():
    from mhhi.synth.actors.generator import generate_actor

    return [generate_actor("A", seed=11, target_faces=5000), generate_actor("B", seed=12, target_faces=5000)]


@pytest.fixture(scope="module")
def cmu_file():
    from conftest import shared_fixture

    return shared_fixture(CMU_FIXTURE)


def test_names_in_the_command_line_order():
    assert interaction_names() == CLI_ORDER
    assert list(INTERACTIONS) == CLI_ORDER


@pytest.mark.parametrize("name", CLI_ORDER)
def test_every_entry_has_a_one_line_description(name):
    entry = get_interaction(name)
    assert entry.name == name
    d = interaction_description(name)
    assert d == entry.description and d.strip() and "\n" not in d


@pytest.mark.parametrize("name", CLI_ORDER)
def test_every_registered_name_generates_a_clip_of_its_shape(name, actors, cmu_file):
    params = {"files": [cmu_file, cmu_file]} if name == "bvh" else {}
    clip = generate_interaction(name, actors, 6, fps=22.0, seed=5, **params)
    assert isinstance(clip, MotionClip) and clip.name == name and clip.fps == 22.0 and clip.seed == 5
    assert clip.poses.shape == (6, 2, 39) and clip.poses.dtype == np.float64
    assert clip.penetration_mm.shape == (6,) and clip.contact_mm.shape == (6,)
    assert np.all(within_limits(clip.poses))
    # the clip records every parameter: the defaults with the caller's overrides
    assert set(clip.params) == set(get_interaction(name).defaults)


def test_unknown_name_is_one_error_naming_every_valid_one(actors):
    with pytest.raises(ValueError) as e:
        generate_interaction("tango", actors, 4)
    msg = str(e.value)
    assert "'tango'" in msg and all(n in msg for n in CLI_ORDER), msg
    with pytest.raises(ValueError, match="'tango'"):
        interaction_description("tango")


def test_unknown_parameter_is_named_with_the_valid_ones(actors):
    with pytest.raises(ValueError, match="'wobble'.*valid: gap, pat, shake_hz"):
        generate_interaction("handshake", actors, 4, wobble=1)
    with pytest.raises(ValueError, match="'speed'.*valid: files, start"):
        generate_interaction("bvh", actors, 4, speed=1.0)


def test_bad_actor_count_frames_and_fps_are_refused(actors):
    with pytest.raises(ValueError, match="exactly 2 actors"):
        generate_interaction("dance", actors[:1], 4)
    with pytest.raises(ValueError, match="n_frames must be >= 2"):
        generate_interaction("dance", actors, 1)
    with pytest.raises(ValueError, match="fps must be > 0"):
        generate_interaction("walk-around", actors, 4, fps=0.0)


def test_bvh_without_files_names_the_parameter(actors):
    with pytest.raises(ValueError, match="'files'"):
        generate_interaction("bvh", actors, 4)
    with pytest.raises(ValueError, match="two files"):
        generate_interaction("bvh", actors, 4, files=["only_one.bvh"])


def test_bvh_through_the_registry_is_the_retargeted_recording(actors, cmu_file):
    """Each actor's poses are its file retargeted at the nearest recorded frames from ``start``
    on (120 fps recording, 44 fps clip); a one-frame clip is allowed for recorded motion."""
    clip = generate_interaction("bvh", actors, 9, fps=44.0, files=[cmu_file, cmu_file], start=3)
    m = read_bvh(cmu_file)
    frames = 3 + np.round(np.arange(9) / 44.0 * m.fps).astype(int)
    for k, actor in enumerate(actors):
        np.testing.assert_array_equal(clip.poses[:, k], retarget(m, actor.skeleton, frames=frames))
    assert clip.params == {"files": [str(cmu_file), str(cmu_file)], "start": 3}
    assert generate_interaction("bvh", actors, 1, files=[cmu_file, cmu_file]).poses.shape == (1, 2, 39)
    with pytest.raises(ValueError, match="BVH frames"):
        generate_interaction("bvh", actors, 200, fps=44.0, files=[cmu_file, cmu_file])


def test_bvh_keeps_the_recorded_relation(actors, cmu_file, tmp_path):
    """Two copies of the CMU file, the second shifted 1 m along BVH x: the retargeted pelvises
    stay exactly that far apart (one shared world transform)."""
    m = read_bvh(cmu_file)
    root_x = m.channels[0].index("Xposition")  # the root's channels come first in a motion line
    m.motion[:, root_x] += 1.0 / CMU_SCALE  # one metre in CMU units
    shifted = tmp_path / "shifted.bvh"
    write_bvh(shifted, m)
    clip = generate_interaction("bvh", actors, 12, fps=44.0, files=[cmu_file, shifted])
    d = clip.poses[:, 1, :2] - clip.poses[:, 0, :2]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-4)

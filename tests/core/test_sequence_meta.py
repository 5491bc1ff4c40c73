"""mhhi.sequence_meta: meta.json to JSON and back, its defaults, limits and checks, and the
frame file names (docs/format.md, "meta.json")."""
from __future__ import annotations

import json

import pytest

from mhhi.sequence_meta import (
    FRAME_DIGITS,
    META_FILE,
    STREAMS,
    GeneratorInfo,
    SequenceError,
    SequenceMeta,
    frame_file,
    parse_frame_file,
)

CAMERAS = ("cam00", "cam01", "cam02")


def meta(**kw) -> SequenceMeta:
    d = dict(name="unit", fps=44.0, n_frames=3, cameras=CAMERAS, actors=("A", "B"), has_ground_truth=True,
             generator=GeneratorInfo("tests", "1", {"rig": "tiny", "nested": {"x": [1, 2]}}, 1234),
             created="2025-03-01T12:00:00+00:00", notes="synthetic")
    d.update(kw)
    return SequenceMeta(**d)


@pytest.mark.parametrize("kw", [{}, dict(has_ground_truth=False, generator=None, image_ext="jpg", notes="")])
def test_meta_to_json_and_back_is_exact(tmp_path, kw):
    m = meta(**kw)
    text = m.to_json()
    back = SequenceMeta.from_dict(json.loads(text))
    assert back == m and back.to_json() == text
    (tmp_path / META_FILE).write_text(text, encoding="utf-8")
    assert SequenceMeta.load(tmp_path / META_FILE) == m == SequenceMeta.load(tmp_path)  # the file or its folder


def test_json_keys_are_in_documented_order():
    assert list(meta().to_dict()) == ["format", "format_version", "name", "fps", "n_frames", "units", "cameras",
                                      "actors", "image_ext", "has_ground_truth", "streams", "generator", "created",
                                      "notes"]


def test_omitted_keys_take_the_documented_defaults():
    d = {"format": "mhhi-sequence", "format_version": 1, "name": "real", "fps": 25, "n_frames": 2,
         "cameras": ["c0"], "actors": []}
    m = SequenceMeta.from_dict(d)
    assert (m.image_ext, m.has_ground_truth, m.streams, m.generator, m.created, m.notes, m.units) == (
        "png", False, ("images",), None, "", "", "m")  # created unknown, never "now"
    assert isinstance(m.fps, float) and m.fps == 25.0
    assert SequenceMeta.from_dict({**d, "has_ground_truth": True}).streams == tuple(STREAMS)


def test_streams_are_kept_in_canonical_order():
    m = meta(streams=["gt/frames", "images", "gt/depth", "silhouettes"])
    assert m.streams == ("images", "silhouettes", "gt/depth", "gt/frames")
    assert m.ext_of("images") == "png" and m.ext_of("gt/frames") == "npz"


def test_generator_info_to_dict_and_back():
    g = GeneratorInfo("mhhi.synth", 3, {"a": (1, 2)}, None)
    assert g.version == "3"  # an int version is stored as its string
    d = g.to_dict()
    assert d == {"name": "mhhi.synth", "version": "3", "config": {"a": [1, 2]}, "seed": None}
    assert GeneratorInfo.from_dict(d).to_dict() == d
    with pytest.raises(SequenceError, match="generator.config must be JSON-serialisable"):
        GeneratorInfo("x", "1", {"bad": object()})
    with pytest.raises(SequenceError, match="generator is missing key 'version'"):
        GeneratorInfo.from_dict({"name": "x"})


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(fps=0), "fps"),
        (dict(n_frames=0), "n_frames"),
        (dict(n_frames=10**FRAME_DIGITS), "n_frames must be below 1000000"),
        (dict(cameras=["c0", "c0"]), "duplicated"),
        (dict(cameras=["bad/name"]), "cameras\\[0\\]"),
        (dict(cameras=["cam.0"]), "cameras\\[0\\]"),  # camera names are EasyMocap key suffixes: no dots
        (dict(actors=[f"a{i}" for i in range(256)]), "at most 255 actors"),
        (dict(image_ext="tiff"), "image_ext"),
        (dict(streams=["images", "depth"]), "unknown stream 'depth'"),
        (dict(streams=["silhouettes"]), "must include 'images'"),
        (dict(has_ground_truth=False, streams=["images", "gt/depth"]), "has_ground_truth is false"),
        (dict(streams=["images", "gt/depth"]), "must include 'gt/frames'"),
        (dict(units="mm"), "units"),
        (dict(created="yesterday"), "created"),
        (dict(format_version=2), "unsupported format_version 2"),
    ],
)
def test_meta_values_are_checked(kw, msg):
    with pytest.raises(SequenceError, match=msg):
        meta(**kw)


def test_largest_values_within_the_limits_are_accepted():
    m = meta(n_frames=10**FRAME_DIGITS - 1, actors=[f"a.{i}" for i in range(255)])
    assert m.n_frames == 999999 and m.n_actors == 255


def test_parse_errors_name_the_source():
    d = meta().to_dict()
    with pytest.raises(SequenceError, match=r"^x/meta.json: unknown key 'colour' in meta"):
        SequenceMeta.from_dict({**d, "colour": 1}, source="x/meta.json")
    with pytest.raises(SequenceError, match=r"^x/meta.json: missing key 'fps' in meta"):
        SequenceMeta.from_dict({k: v for k, v in d.items() if k != "fps"}, source="x/meta.json")
    with pytest.raises(SequenceError, match=r"^x/meta.json: fps must be a positive number"):
        SequenceMeta.from_dict({**d, "fps": -1}, source="x/meta.json")


def test_differences_ignore_created_unless_asked():
    a, b = meta(), meta(created="2000-01-01T00:00:00+00:00", fps=25.0)
    assert a.differences(b) == ["fps: 44.0 != 25.0"]
    assert len(a.differences(b, ignore=())) == 2


def test_frame_file_names_round_trip():
    for f in (0, 12, 999999):
        assert parse_frame_file(frame_file(f, "png"), "png") == f
    assert frame_file(12, "npz") == "000012.npz"
    for name in ("12.png", "0000012.png", "000012.jpg", ".000012.png.tmp-0123456789abcdef", "00001a.png"):
        assert parse_frame_file(name, "png") is None

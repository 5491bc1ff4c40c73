"""Sizes are checked before allocation (mhhi.limits): image headers read without decoding,
cameras and synth configs above the stated limits refused with the parameter named."""
import cv2
import numpy as np
import pytest

from mhhi.camera import Camera
from mhhi.limits import MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE
from mhhi.sequence import SequenceError, decode_file, header_size


@pytest.mark.parametrize("ext", ["png", "jpg"])
@pytest.mark.parametrize("w, h", [(1, 1), (37, 23), (1296, 972), (300, 2)])
def test_header_size_agrees_with_the_decoder(ext, w, h):
    img = np.random.default_rng(w * h).integers(0, 255, (h, w, 3), dtype=np.uint8)
    ok, buf = cv2.imencode(f".{ext}", img)
    assert ok
    data = buf.tobytes()
    assert header_size(data, ext) == (w, h) == cv2.imdecode(buf, cv2.IMREAD_COLOR).shape[1::-1]


def test_header_size_of_damaged_headers_is_none():
    assert header_size(b"\x89PNG\r\n\x1a\n", "png") is None
    assert header_size(b"\xff\xd8\x00\x00", "jpg") is None
    assert header_size(b"\xff\xd8", "jpg") is None


def test_decode_file_refuses_another_size_before_decoding(tmp_path, monkeypatch):
    p = tmp_path / "000000.jpg"
    ok, buf = cv2.imencode(".jpg", np.zeros((20, 30, 3), np.uint8))
    p.write_bytes(buf.tobytes())
    monkeypatch.setattr(cv2, "imdecode", lambda *a: pytest.fail("decoded"))
    with pytest.raises(SequenceError, match=r"000000.jpg: image is 30x20 but camera 'c' is 31x20 \(read from the file's header"):
        decode_file(p, "color", expect=((31, 20), "camera 'c'"))


@pytest.mark.parametrize("w, h", [(MAX_IMAGE_SIDE + 1, 10), (10, MAX_IMAGE_SIDE + 1), (10000, MAX_IMAGE_PIXELS // 10000 + 1)])
def test_a_camera_above_the_limits_is_refused_naming_it(w, h):
    with pytest.raises(ValueError, match=rf"camera 'big': image size: {w}x{h} pixels is larger than the suite's limit"):
        Camera.look_at("big", (0, -3, 1), (0, 0, 1), width=w, height=h, fov_x_deg=60)


def test_a_camera_at_the_limits_is_accepted():
    assert Camera.look_at("c", (0, -3, 1), (0, 0, 1), width=MAX_IMAGE_SIDE, height=MAX_IMAGE_PIXELS // MAX_IMAGE_SIDE, fov_x_deg=60).width == MAX_IMAGE_SIDE


@pytest.mark.parametrize("key, value, says", [
    ("n_frames", 1_000_000, "n_frames must be at most 999999"),
    ("texture_size", 60000, "texture_size must be at most 8192"),
    ("texture_size", 66, "texture_size must be a multiple of 4"),
    ("spp", 10**6, "spp must be at most 65536"),
    ("n_cameras", 1000, "n_cameras must be null or an integer in 1..256"),
    ("actor_faces", 10**7, "actor_faces must lie in 5000..20000"),
])
def test_synth_config_limits(key, value, says):
    from mhhi.synth.config import ConfigError, SynthConfig

    with pytest.raises(ConfigError, match=says):
        SynthConfig(**{key: value})

"""mhhi.atomic: files appear complete or not at all; failures leave old content intact."""
from __future__ import annotations

import json
import os

import cv2
import numpy as np
import pytest

from mhhi import atomic
from mhhi.atomic import (
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    is_temp_name,
    temp_name_for,
    write_image_atomic,
    write_json_atomic,
    write_npz_atomic,
)
from mhhi.sequence_meta import parse_frame_file


def listing(d) -> list[str]:
    return sorted(os.listdir(d))


def test_write_bytes_and_text_replace_existing(tmp_path):
    p = tmp_path / "a.bin"
    atomic_write_bytes(p, b"old")
    atomic_write_bytes(p, b"\x00new\xff")
    assert p.read_bytes() == b"\x00new\xff"
    atomic_write_text(tmp_path / "t.txt", "h\u00e9llo\n")
    assert (tmp_path / "t.txt").read_bytes() == "h\u00e9llo\n".encode()
    assert listing(tmp_path) == ["a.bin", "t.txt"]


def test_temp_names_never_look_like_finished_files(tmp_path):
    t = temp_name_for(tmp_path / "000012.png")
    assert t.parent == tmp_path
    assert t.name.startswith(".000012.png.tmp-") and not t.name.endswith(".png")
    assert is_temp_name(t.name) and not is_temp_name("000012.png")
    assert parse_frame_file(t.name, "png") is None
    assert temp_name_for(tmp_path / "x") != temp_name_for(tmp_path / "x")  # random


def test_failure_mid_write_keeps_old_content_and_leaves_no_temp(tmp_path):
    p = tmp_path / "f.dat"
    p.write_bytes(b"old content")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_path(p) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"half of the new")
            raise RuntimeError("boom")
    assert p.read_bytes() == b"old content"
    assert listing(tmp_path) == ["f.dat"]


def test_keyboard_interrupt_is_cleaned_up_too(tmp_path):
    p = tmp_path / "f.dat"
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(p) as tmp:
            tmp.write_bytes(b"x")
            raise KeyboardInterrupt
    assert listing(tmp_path) == []


def test_failing_rename_removes_temp(tmp_path, monkeypatch):
    p = tmp_path / "f.json"
    write_json_atomic(p, {"v": 1})
    before = p.read_bytes()

    def bad_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", bad_replace)
    with pytest.raises(OSError, match="disk full"):
        write_json_atomic(p, {"v": 2})
    monkeypatch.undo()
    assert p.read_bytes() == before
    assert listing(tmp_path) == ["f.json"]


def test_nothing_written_is_an_error(tmp_path):
    p = tmp_path / "f"
    with pytest.raises(FileNotFoundError, match="nothing was written"):
        with atomic_path(p):
            pass
    assert listing(tmp_path) == []


def test_missing_parent_directory_is_an_error_not_created(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        atomic_write_bytes(tmp_path / "no" / "f", b"x")


def test_image_roundtrip_and_encoder_failure(tmp_path, monkeypatch):
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (7, 9, 3), dtype=np.uint8)
    p = tmp_path / "i.png"
    write_image_atomic(p, img)
    assert np.array_equal(cv2.imread(str(p), cv2.IMREAD_UNCHANGED), img)
    d16 = rng.integers(0, 65536, (5, 4), dtype=np.uint16)
    write_image_atomic(tmp_path / "d.png", d16)
    assert np.array_equal(cv2.imread(str(tmp_path / "d.png"), cv2.IMREAD_UNCHANGED), d16)
    before = p.read_bytes()

    def boom(*a, **k):
        raise cv2.error("encoder exploded")

    monkeypatch.setattr(cv2, "imencode", boom)
    with pytest.raises(cv2.error):
        write_image_atomic(p, img[::-1])
    monkeypatch.undo()
    assert p.read_bytes() == before
    with pytest.raises((ValueError, cv2.error)):
        write_image_atomic(tmp_path / "bad.png", np.zeros((3, 3, 7), np.float64))
    assert listing(tmp_path) == ["d.png", "i.png"]


def test_npz_is_written_exactly_at_path(tmp_path):
    a = np.arange(12.0).reshape(3, 4)
    b = np.array([True, False])
    p = tmp_path / "frame.dat"  # np.savez(filename) would append .npz
    write_npz_atomic(p, a=a, b=b)
    assert listing(tmp_path) == ["frame.dat"]
    with np.load(p, allow_pickle=False) as z:
        assert np.array_equal(z["a"], a) and z["a"].dtype == a.dtype
        assert np.array_equal(z["b"], b)
    write_npz_atomic(tmp_path / "c.npz", compress=True, a=a)
    with np.load(tmp_path / "c.npz") as z:
        assert np.array_equal(z["a"], a)
    with pytest.raises(ValueError, match="object"):
        write_npz_atomic(tmp_path / "o.npz", o=np.array([{}, 1], dtype=object))
    assert not (tmp_path / "o.npz").exists()


def test_json_refuses_nan_and_keeps_old(tmp_path):
    p = tmp_path / "m.json"
    write_json_atomic(p, {"a": [1, 2]})
    assert json.loads(p.read_text()) == {"a": [1, 2]} and p.read_text().endswith("\n")
    with pytest.raises(ValueError):
        write_json_atomic(p, {"a": float("nan")})
    assert json.loads(p.read_text()) == {"a": [1, 2]}
    assert listing(tmp_path) == ["m.json"]


def test_directory_swap(tmp_path):
    target = tmp_path / "folder"
    target.mkdir()
    (target / "old.txt").write_text("old")
    with atomic_path(target) as tmp:
        tmp.mkdir()
        (tmp / "new.txt").write_text("new")
    assert listing(target) == ["new.txt"]
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.mkdir()
            (tmp / "half.txt").write_text("x")
            raise RuntimeError
    assert listing(target) == ["new.txt"]
    assert listing(tmp_path) == ["folder"]
    assert atomic.TEMP_MARK in temp_name_for(target).name


def test_remove_stale_temps_removes_only_temporary_names(tmp_path):
    from mhhi.atomic import remove_stale_temps, temp_name_for

    keep = [tmp_path / "a.png", tmp_path / "sub" / ".hidden", tmp_path / "sub" / "b.tmp-x"]
    gone = [temp_name_for(tmp_path / "a.png"), temp_name_for(tmp_path / "sub" / "c.npz")]
    gone_dir = temp_name_for(tmp_path / "sub" / "folder")
    for p in keep + gone:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"x")
    (gone_dir / "inner").mkdir(parents=True)
    assert remove_stale_temps(tmp_path, recursive=False) == [gone[0]]
    assert remove_stale_temps(tmp_path) == sorted([gone[1], gone_dir])
    assert all(p.exists() for p in keep) and not any(p.exists() for p in gone + [gone_dir])
    assert remove_stale_temps(tmp_path / "nothing") == []

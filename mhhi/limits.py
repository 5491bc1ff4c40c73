"""Stated size limits, checked before anything is allocated.

A calibration, a config or an image file can ask for more memory than a machine has (a
camera of 2e6 x 3e6 pixels, ``--frames 100000000``, a 60000 px texture atlas, a 20000 x 20000
PNG). Every reader and config checks its sizes against these numbers first and raises one
ValueError naming the file or parameter and the limit, instead of a MemoryError later.

The limits are generous for motion capture: the paper's cameras are 1296 x 972 (1.26 MP),
8K video is 7680 x 4320 (33 MP).
"""
from __future__ import annotations

#: largest image width or height, pixels
MAX_IMAGE_SIDE = 16384
#: largest image area, pixels (width x height)
MAX_IMAGE_PIXELS = 50_000_000
#: most cameras in one rig or sequence
MAX_CAMERAS = 256
#: frames are numbered with 6 digits (``000000.png``): at most this many
MAX_FRAMES = 999_999
#: largest clothing-atlas texture side of a synthesized actor, pixels
MAX_TEXTURE_SIZE = 8192
#: most samples per pixel of a synthesized colour image
MAX_SPP = 65536


def check_image_size(width: int, height: int, what: str) -> None:
    """ValueError naming ``what`` when ``width x height`` exceeds :data:`MAX_IMAGE_SIDE` or
    :data:`MAX_IMAGE_PIXELS`."""
    if width > MAX_IMAGE_SIDE or height > MAX_IMAGE_SIDE or width * height > MAX_IMAGE_PIXELS:
        raise ValueError(f"{what}: {width}x{height} pixels is larger than the suite's limit "
                         f"({MAX_IMAGE_SIDE} px a side, {MAX_IMAGE_PIXELS / 1e6:g} MP; mhhi.limits)")


__all__ = ["MAX_IMAGE_SIDE", "MAX_IMAGE_PIXELS", "MAX_CAMERAS", "MAX_FRAMES", "MAX_TEXTURE_SIZE", "MAX_SPP",
           "check_image_size"]

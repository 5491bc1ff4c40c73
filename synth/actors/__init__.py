"""Procedural performers: implicit body, watertight mesh, bone-heat rig, UV atlas, clothing."""

"""mhhi package."""

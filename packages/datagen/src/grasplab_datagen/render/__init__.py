"""Rendering: cameras, Open3D ray casting, points and contact mapping, Zarr view shards."""

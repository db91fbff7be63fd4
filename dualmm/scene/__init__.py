"""The scene layer: obstacles, the carried object and their collision geometry (data for the collision limit)."""

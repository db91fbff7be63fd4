"""The scene layer: obstacles, the carried object and their collision geometry (the collision limit's
data)."""

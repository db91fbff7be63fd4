"""Robots by name and from files: loading a URDF into a Robot, the bundled and example robots, the home."""

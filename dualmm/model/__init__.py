"""The robot model layer: URDF checks, the data-only Robot, its spec, mecanum base and actuators."""

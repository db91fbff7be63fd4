"""The robot model layer: descriptions read and expanded before a model is built (xacro)."""

"""The bottom layer: checks, compiled-kernel support, angles, bounds on v, Lie integration, atomic files."""

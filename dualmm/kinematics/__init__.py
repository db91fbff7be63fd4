"""The kinematics layer: a Configuration's tool placements and Jacobians, computed once."""

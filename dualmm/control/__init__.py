"""The control layer: the law of Eq. (10), the controller and the refinement."""

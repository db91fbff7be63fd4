"""Kinematics layer: one configuration's kinematics (Pinocchio) and the compiled kinematics that a
compiled closed loop calls instead of Pinocchio (:mod:`dualmm.kinematics.compiled`)."""

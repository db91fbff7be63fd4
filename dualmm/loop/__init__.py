"""The closed loop: simulate() and what it composes."""

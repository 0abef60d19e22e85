"""Kinematics computed from a validated model: constants once, then any batch of configurations."""

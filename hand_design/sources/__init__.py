"""Model sources: where a :class:`~hand_design.model.HandModel`'s Pinocchio model comes from.

The sources do not import the hand model, and this package module imports nothing.
"""

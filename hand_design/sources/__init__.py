"""Model sources: where a :class:`~hand_design.model.HandModel`'s Pinocchio model comes from.

- :mod:`.urdf`: URDF files and text (mimic couplings, broken mimic tags);
- the paper hand's Xacro template is :mod:`hand_design.urdf`.
"""

"""Model sources: where a :class:`~hand_design.model.HandModel`'s Pinocchio model comes from.

- :mod:`.urdf`: URDF files and text (mimic couplings, broken mimic tags);
- :mod:`.mjcf`: MJCF files (composite joints split into one-DoF joints);
- :mod:`.meshes`: URDF mesh references resolved on disk (``package://``, relative paths);
- :mod:`.models`: real hand models shipped by pip wheels (example-robot-data);
- the paper hand's Xacro template is :mod:`hand_design.urdf`.

Pinocchio is imported only inside the functions that need it.
"""

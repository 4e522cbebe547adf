"""Model sources: where a :class:`~hand_design.model.HandModel`'s Pinocchio model comes from.

- :mod:`.load`: the one dispatch from a model file (URDF, MJCF, or a Xacro template with
  argument values) to a built Pinocchio model (:class:`~.load.HandSource`);
- :mod:`.xacro`: any Xacro template (``*.xacro``), its declared ``xacro:arg`` s and its expansion;
- :mod:`.urdf`: URDF files and text (mimic couplings, broken mimic tags);
- :mod:`.mjcf`: MJCF files (composite joints split into one-DoF joints);
- :mod:`.meshes`: URDF mesh references resolved on disk (``package://``, relative paths);
- :mod:`.models`: real hand models shipped by pip wheels (example-robot-data);
- the paper hand's template is :mod:`hand_design.urdf` (a Xacro template too).

:meth:`hand_design.model.HandModel.load` turns what a source reads into a hand;
the sources do not import the hand model. Pinocchio is imported only inside the
functions that need it. This package module imports nothing (``hand_design.urdf``
uses :mod:`.xacro`, and :mod:`.urdf` uses ``hand_design.urdf``).
"""

"""Hand models from other sources: URDF mesh references resolved on disk (:mod:`.meshes`), MJCF files (:mod:`.mjcf`).

Pinocchio is imported only inside the functions that need it.
"""

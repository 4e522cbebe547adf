"""Visualisation: the meshcat scene of a hand with its workspace clouds and overlap voxels.

``meshcat`` (and IPython with it) is imported only when a scene is shown.
"""

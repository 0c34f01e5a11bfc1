"""Previews: the meshcat stage scene and animations, matplotlib joint plots.

- :func:`stage_scene`, :func:`preview` — the UR5e on its stand with the dancer and the
  audience; animate any ``(t, q)``; ``scene.save(path)`` writes an offline HTML page.
- :func:`plot_joints`, :func:`save_joint_plot` — the six joint curves with the limits.
"""
from .plot import compare_joint, plot_joints, save_joint_plot, update_joint_plot
from .scene import StageScene, preview, stage_scene

__all__ = ["stage_scene", "preview", "StageScene", "plot_joints", "compare_joint", "save_joint_plot", "update_joint_plot"]

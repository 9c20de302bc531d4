"""The BAM's robot description (no ROS import): the URDF generated from ``config/device.yaml``
(masses) and ``config/sim.yaml``
(:func:`robot_description`, the ``urdf`` script) and the RViz config (:func:`rviz_config`).
See :mod:`bam_description.urdf` for the model and where each number comes from."""

from bam_description.urdf import build_urdf, robot_description, rviz_config

__all__ = ["build_urdf", "robot_description", "rviz_config"]

"""Seeing a run: a rerun recording (:mod:`mptc.view.recording`, the ``view`` extra) of the
robot, targets, CoM, DCM, contact forces and Lyapunov curves on one timeline, and the same
markers drawn in ``--video`` frames (:mod:`mptc.view.overlay`).

* :mod:`~mptc.view.geometry` -- the robot's shapes from Pinocchio's geometry model.
* :mod:`~mptc.view.scene` -- targets, CoM, DCM of a tick (shared by both views).
* :mod:`~mptc.view.recording` -- :func:`write_recording`, :func:`read_recording`,
  :class:`RunRecorder`.
* :mod:`~mptc.view.overlay` -- markers added to MuJoCo's scene before a video frame renders.

Importing this package needs neither rerun nor MuJoCo.
"""

from mptc.view.recording import RunRecorder, read_recording, write_recording

__all__ = ["write_recording", "read_recording", "RunRecorder"]

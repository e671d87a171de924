"""See it: a live 3-D view of the robot, its limitations and the sliding, in a browser.

Needs the ``viewer`` extra (``pip install 'qpslide[viewer]'``: viser).

* :class:`Viewer` (:mod:`qpslide.viewer.viewer`): serves the page; call
  ``viewer.update(q, step)`` after each ``controller.step``. Its parts:
  :mod:`~qpslide.viewer.server`, :mod:`~qpslide.viewer.palette`,
  :mod:`~qpslide.viewer.robot_nodes`, :mod:`~qpslide.viewer.scene_nodes`,
  :mod:`~qpslide.viewer.tick_nodes`.
* :class:`LiveSession` (:mod:`qpslide.viewer.live`): the controller run at 100 Hz,
  driven from the page's controls (``qpslide view``).
* :func:`replay`, :func:`record_replay` (an animation to embed in a
  notebook), :func:`configurations_from_path` and :func:`replay_trial`
  (:mod:`qpslide.viewer.replay`): play recorded configurations, e.g. a trial of
  the simulated experiment (``qpslide experiment --view``).
* :mod:`qpslide.viewer.shapes`: the meshes drawn (numpy only).
"""

from qpslide.viewer.live import LiveSession
from qpslide.viewer.replay import (
    PathNotReachedError,
    configurations_from_path,
    record_replay,
    replay,
    replay_trial,
)
from qpslide.viewer.viewer import Viewer, ViewerNotInstalledError

__all__ = [
    "LiveSession",
    "PathNotReachedError",
    "Viewer",
    "ViewerNotInstalledError",
    "configurations_from_path",
    "record_replay",
    "replay",
    "replay_trial",
]

r"""Drive the arm from the page: the controller run live behind a :class:`Viewer`.

:class:`LiveSession` adds controls to the viewer's page and runs
``controller.step`` every :data:`DT` seconds (100 Hz) in a background thread,
integrating :math:`q \leftarrow q \oplus \dot q\, dt` and drawing every
:data:`RENDER_EVERY`-th tick. The user's velocity :math:`v_u` [m/s, base frame]
is set from the page:

* direction buttons ``+x -x +y -y +z -z``: :math:`v_u` = speed x that axis,
  until *stop* or another direction;
* a drag handle on the hand: while it is dragged, :math:`v_u` points from the
  hand to the handle, at most the speed (:data:`HANDLE_GAIN` per metre of lag);
  released, it snaps back to the hand and :math:`v_u` = 0;
* a speed slider (0 ... :data:`MAX_SPEED` m/s), the activation (``paper`` or
  ``damper``, one :class:`~qpslide.controller.SlidingController` each) and
  *reset* (back to the start configuration, :math:`v_u` = 0).

A tick the controller refuses (a singular Jacobian, a configuration outside
the limits) stops the arm (:math:`v_u` = 0) and shows the error in the page.

A live scene (``scene_at``): a function of the session's clock :math:`t` [s]
(``DT`` a tick, back to 0 on *reset*) and the configuration, returning the
scene each tick sees (``controller.step(..., scene=)``: moving obstacles, a
camera's latest cloud); the page draws the scene of the tick it shows.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable

import numpy as np

from qpslide.controller import SlidingController
from qpslide.errors import InvalidInputError, QPSlideError
from qpslide.robot import Robot
from qpslide.scene import Scene
from qpslide.viewer.viewer import Viewer

#: Control period [s] (100 Hz).
DT = 0.01
#: Draw every this many ticks (the page is updated at 1 / (DT RENDER_EVERY) Hz).
RENDER_EVERY = 3
#: Largest speed the slider offers [m/s].
MAX_SPEED = 0.25
#: Initial speed [m/s].
SPEED = 0.1
#: Drag handle: commanded speed per metre between handle and hand [1/s].
HANDLE_GAIN = 4.0
#: The direction buttons' labels and axes (base frame).
DIRECTIONS = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}
ACTIVATIONS = ("paper", "damper")


class LiveSession:
    """The controller at 100 Hz, driven from the viewer's page.

    Args:
        viewer: The page (its robot and scene are the controller's).
        start: Start configuration, shape (nq,); default ``robot.home``.
        activation: Initial activation, ``"paper"`` or ``"damper"``.
        ignore: ``(link, other)`` proximity pairs the controllers skip.
        scene_at: ``scene_at(t, q)``, the scene the tick at time ``t`` [s] and
            configuration ``q`` sees (module docstring), or ``None``: the
            viewer's scene, fixed.

    Raises:
        InvalidInputError: Unknown ``activation``; and as
            :class:`~qpslide.controller.SlidingController`.

    The GUI handles are attributes (``direction``, ``stop_button``, ``speed``,
    ``activation``, ``reset_button``): setting their ``value`` from Python runs
    the same callbacks a click in the page does. :meth:`start` runs the loop in
    a thread, :meth:`stop` ends it; :meth:`tick` runs one tick (what the loop
    calls).
    """

    def __init__(
        self,
        viewer: Viewer,
        *,
        start: np.ndarray | None = None,
        activation: str = "damper",
        ignore: Iterable[tuple[str, str]] = (),
        scene_at: Callable[[float, np.ndarray], Scene] | None = None,
    ) -> None:
        if activation not in ACTIVATIONS:
            raise InvalidInputError(
                "activation", f"expected one of {ACTIVATIONS}, got {activation!r}"
            )
        self.viewer = viewer
        robot: Robot = viewer.robot
        scene: Scene = viewer.scene
        ignore = tuple(ignore)
        self.controllers = {
            mode: SlidingController(robot, scene, activation=mode, ignore=ignore)
            for mode in ACTIVATIONS
        }
        self.start_q = robot.check_configuration(
            robot.home if start is None else start
        ).copy()
        self.q = self.start_q.copy()
        self.ticks = 0
        self.time = 0.0  # the live scene's clock [s]
        self.scene_at = scene_at
        self.last_step = None
        self._axis = np.zeros(3)  # unit direction of the buttons, or 0
        self._dragging = False
        self._still = False
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        self._add_controls(activation)
        viewer.update(self.q)

    # --- the page's controls ------------------------------------------------

    def _add_controls(self, activation: str) -> None:
        gui = self.viewer.server.gui
        with gui.add_folder("drive the hand"):
            self.direction = gui.add_button_group("direction", tuple(DIRECTIONS))
            self.stop_button = gui.add_button("stop")
            self.speed = gui.add_slider(
                "speed [m/s]", min=0.0, max=MAX_SPEED, step=0.01, initial_value=SPEED
            )
            self.activation = gui.add_dropdown(
                "activation", ACTIVATIONS, initial_value=activation
            )
            self.reset_button = gui.add_button("reset")
            self.message = gui.add_markdown("")
        self.direction.on_click(lambda _: self.set_direction(self.direction.value))
        self.stop_button.on_click(lambda _: self.set_direction(None))
        self.reset_button.on_click(lambda _: self.reset())
        self.handle = self.viewer.server.scene.add_transform_controls(
            "/drag",
            scale=0.15,
            disable_rotations=True,
            position=self.viewer.hand,
        )
        self.handle.on_update(self._on_handle)

    def set_direction(self, name: str | None) -> None:
        """Drive along a button's axis (``"+x"`` ...), or stop (``None``)."""
        if name is not None and name not in DIRECTIONS:
            raise InvalidInputError("direction", f"expected one of {tuple(DIRECTIONS)}")
        with self._lock:
            self._axis = np.zeros(3) if name is None else np.array(DIRECTIONS[name])
            self.message.content = ""

    def reset(self) -> None:
        """Back to the start configuration, :math:`v_u` = 0."""
        with self._lock:
            self.q = self.start_q.copy()
            self.time = 0.0
            self._axis = np.zeros(3)
            self.last_step = None
            self._still = False
            self.message.content = ""
        self.viewer.update(self.q)
        self.handle.position = self.viewer.hand

    def _on_handle(self, event: object) -> None:
        phase = getattr(event, "phase", None)
        if phase in ("start", "end"):
            self._drag(phase == "start")

    def _drag(self, on: bool) -> None:
        with self._lock:
            self._dragging = on
            self._axis = np.zeros(3)
        if not on:
            self.handle.position = self.viewer.hand

    def v_user(self) -> np.ndarray:
        """The user's velocity the controls ask for now, shape (3,) [m/s]."""
        speed = float(self.speed.value)
        with self._lock:
            if not self._dragging:
                return speed * self._axis
        lag = np.asarray(self.handle.position, dtype=float) - self.viewer.hand
        v = HANDLE_GAIN * lag
        norm = float(np.linalg.norm(v))
        return v if norm <= speed else v * (speed / norm)

    # --- the loop -------------------------------------------------------------

    def tick(self) -> None:
        """One control tick: step, integrate, draw every ``RENDER_EVERY``-th."""
        controller: SlidingController = self.controllers[self.activation.value]
        robot = self.viewer.robot
        v_u = self.v_user()
        with self._lock:
            q, t = self.q, self.time
        scene = None if self.scene_at is None else self.scene_at(t, q)
        try:
            step = controller.step(q, v_u, DT, scene=scene)
        except QPSlideError as error:
            self.set_direction(None)
            self.message.content = f"**stopped**: {error}"
            return
        q_next = robot.integrate(q, step.qdot, DT)
        with self._lock:
            if self.q is not q:  # reset while this tick ran: keep the reset
                return
            self.q, self.last_step = q_next, step
            self.ticks += 1
            self.time = t + DT
            # a still arm with nothing commanded in a fixed scene is drawn once,
            # not every tick
            still = scene is None and not v_u.any() and np.array_equal(q, q_next)
            draw = self.ticks % RENDER_EVERY == 0 and not (still and self._still)
            if draw:
                self._still = still  # True once the still arm has been drawn
        if draw:
            # the configuration and scene step was computed at
            self.viewer.update(q, step, scene=scene)
            if not self._dragging:
                self.handle.position = self.viewer.hand

    def start(self) -> None:
        """Run the loop at 100 Hz in a background thread (until :meth:`stop`)."""
        if self._thread is not None:
            return
        self._running.set()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        next_time = time.perf_counter()
        while self._running.is_set():
            self.tick()
            next_time += DT
            delay = next_time - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:  # late (a busy machine): do not try to catch up
                next_time = time.perf_counter()

    def stop(self) -> None:
        """End the loop (idempotent); the viewer stays open."""
        self._running.clear()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

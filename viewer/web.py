"""The Kitting Viewer in the browser: the 3D window and its two text windows, served by viser.

This is the one module that uses viser. ``KittingViewer(playback)`` serves:

* the Kitting Viewer window: the workstation in 3D over a floor grid, the gantry robot with its
  end effector, objects moving only when the robot carries them; the robot moves at the
  commanded speed, times an animation speed that changes nothing in the metrics;
* the Metrics & Settings window: every metric after the current command (12 in phase 1, all
  with the score in phase 2), the 13 robot settings and the 2 viewer settings;
* the Command & Messages window: the current (or last) command and its message, then in
  phase 2 each goal object's check and its result;
* the controls: next command (the g key, as in the original, the e key, as its manual says,
  or the button), run to the end, pause, faster (f) and slower (s), restart (a), jump to
  command N (the field follows the playback), save an image (d) or the text of both windows
  (t). After the last command, next checks the next goal object.

The first camera of each browser frames the whole workstation, as the pictures do
(``render.workstation_camera``, for that browser's 3D view's shape).

As in the original, "next" does nothing while an action command is still being animated.
"""

from __future__ import annotations

import contextlib
import errno
import html
import itertools
import math
import re
import socket
import sys
import threading
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from kitpipe import files
from kitpipe.crcl import render_command
from kitpipe.errors import ViewerError
from kitpipe.ontology.pose import Vec3
from kitpipe.viewer.playback import (
    METRIC_LABELS,
    PHASE_ONE_KEYS,
    Check,
    Step,
    Steps,
    format_metric,
    windows_text,
)
from kitpipe.viewer.scene import (
    Matrix,
    Scene,
    SceneBody,
    Stage,
    apply,
    build_scene,
    gantry_moving,
    matmul,
    quaternion_wxyz,
    robot_bodies,
    robot_prefix,
    rotation_of,
    slerp,
    stage_of,
    transpose,
)
from kitpipe.viewer.simulation import PhaseOneMetrics

FRAME_S = 1 / 30
#: the shape (width / height) of the 3D view the server's own first camera is framed for; each
#: browser's first camera is framed again for its own
ASSUMED_ASPECT = 1.0
MAX_COMMANDS_PER_FRAME = 500  # commands that take no time, run to the end in one frame
MIN_SPEED, MAX_SPEED = 0.125, 1024.0


# ==================================================================== animation (no viser)
@dataclass(frozen=True, slots=True)
class Motion:
    """The animation of one command: the controlled point along its path, in simulated time."""

    before: Step
    after: Step
    duration_s: float

    def controlled_at(self, t: float) -> Vec3:
        """The controlled point (mm) ``t`` seconds into the command."""
        path = self.after.path
        if len(path) < 2 or self.duration_s <= 0:
            return self.after.robot.controlled
        legs = [
            sum((b[i] - a[i]) ** 2 for i in range(3)) ** 0.5 for a, b in itertools.pairwise(path)
        ]
        total = sum(legs)
        if total <= 0:
            return self.after.robot.controlled
        covered = max(0.0, min(1.0, t / self.duration_s)) * total
        for (a, b), leg in zip(itertools.pairwise(path), legs, strict=True):
            if covered <= leg and leg > 0:
                f = covered / leg
                return (
                    a[0] + f * (b[0] - a[0]),
                    a[1] + f * (b[1] - a[1]),
                    a[2] + f * (b[2] - a[2]),
                )
            covered -= leg
        return path[-1]

    def rotation_at(self, t: float) -> Matrix:
        """The controlled frame's rotation ``t`` seconds into the command."""
        a, b = self.before.robot, self.after.robot
        end = rotation_of(b.x_axis, b.z_axis)
        if (a.x_axis, a.z_axis) == (b.x_axis, b.z_axis) or self.duration_s <= 0:
            return end
        s = max(0.0, min(1.0, t / self.duration_s))
        return slerp(rotation_of(a.x_axis, a.z_axis), end, s)

    def scene_at(self, stage: Stage, t: float) -> Scene:
        """The scene ``t`` seconds into the command: the robot and what it carries have moved.

        What the gripper carries moves rigidly with the controlled frame: along the path, and
        turning from the start orientation to the commanded one.
        """
        end = build_scene(self.after, stage)
        robot = self.after.robot
        mover = self.after.mover if self.after.robots else None  # one of several robots
        prefix = robot_prefix(mover)
        point = self.controlled_at(t)
        rotation = self.rotation_at(t)
        end_rotation = rotation_of(robot.x_axis, robot.z_axis)
        if point == robot.controlled and rotation == end_rotation:
            return end
        delta = matmul(rotation, transpose(end_rotation))
        pivot = _m(robot.controlled)
        to = _m(point)
        carried = set(robot.held)
        if robot.effector:
            carried.add(robot.effector)
        c = robot.controlled
        quill = apply(delta, (robot.quill[0] - c[0], robot.quill[1] - c[1], robot.quill[2] - c[2]))
        quill_mm = (point[0] + quill[0], point[1] + quill[1], point[2] + quill[2])
        if mover is None:
            bodies: list[SceneBody] = list(robot_bodies(stage, quill_mm))
        else:  # the other robots stand where the command left them
            bodies = list(gantry_moving(stage, quill_mm, mover))
        for body in end.bodies:
            if body.kind == "Robot" and body.name.startswith(prefix):
                continue
            bodies.append(body.turned(pivot, delta, to) if body.name in carried else body)
        return Scene(stage, tuple(bodies))


def _m(v: Vec3) -> Vec3:
    return (v[0] / 1000, v[1] / 1000, v[2] / 1000)


# ==================================================================== panel texts
def _rows(rows: list[tuple[str, str, str]], table_id: str) -> str:
    body = "".join(
        f'<tr data-key="{html.escape(key)}"><td style="padding:1px 8px 1px 0">'
        f'{html.escape(label)}</td><td style="text-align:right;font-family:monospace">'
        f"{html.escape(value)}</td></tr>"
        for key, label, value in rows
    )
    return (
        f'<table id="{table_id}" style="font-size:0.85em;border-collapse:collapse">{body}</table>'
    )


def metrics_html(step: Step, check: Check | None, phase: int, count: int, goals: int) -> str:
    """The Metrics & Settings window."""
    if check is None:
        values = step.metric_values()
        keys = PHASE_ONE_KEYS
    else:
        values = check.metric_values()
        keys = tuple(key for key, _ in METRIC_LABELS)
    labels = dict(METRIC_LABELS)
    metric_rows = [(k, labels[k], format_metric(k, values[k])) for k in keys]
    setting_rows = [(label, label, value) for label, value in step.settings]
    done = check.index if check is not None else 0
    robot = ""
    if step.robots and step.mover is not None:
        robot = f' data-robot="{html.escape(step.mover)}"'
    status = (
        f'<div id="kv-status" data-phase="{phase}" data-command="{step.index}" '
        f'data-commands="{count}" data-checked="{done}" data-goals="{goals}"{robot}>'
        f"<b>phase {phase}</b>: command {step.index} of {count}"
        + (f", goal object {done} of {goals}" if phase == 2 else "")
        + "</div>"
    )
    if not step.robots:
        return (
            status
            + "<b>Metrics</b>"
            + _rows(metric_rows, "kv-metrics")
            + "<b>Settings</b>"
            + _rows(setting_rows[:13], "kv-robot-settings")
            + "<b>Kitting Viewer settings</b>"
            + _rows(setting_rows[13:], "kv-viewer-settings")
        )
    return (
        status
        + "<b>Metrics</b> (the robots together)"
        + _rows(metric_rows, "kv-metrics")
        + "<b>Metrics of each robot</b>"
        + _robot_rows(step)
        + f"<b>Settings</b> ({html.escape(step.mover or '')})"
        + _rows(setting_rows[:13], "kv-robot-settings")
        + "<b>Kitting Viewer settings</b>"
        + _rows(setting_rows[13:], "kv-viewer-settings")
    )


def _robot_rows(step: Step) -> str:
    """The first-phase metrics of each robot: a row per metric, a column per robot."""
    labels = dict(METRIC_LABELS)
    values = [(name, _robot_values(m)) for name, m in step.robot_metrics]
    head = "".join(
        f'<th style="text-align:right;padding:1px 0 1px 8px">{html.escape(name)}</th>'
        for name, _ in values
    )
    rows = "".join(
        f'<tr data-key="{html.escape(key)}"><td style="padding:1px 8px 1px 0">'
        f"{html.escape(labels[key])}</td>"
        + "".join(
            f'<td data-robot="{html.escape(name)}" style="text-align:right;'
            f'font-family:monospace">{html.escape(format_metric(key, v[key]))}</td>'
            for name, v in values
        )
        + "</tr>"
        for key in PHASE_ONE_KEYS
    )
    return (
        '<table id="kv-robot-metrics" style="font-size:0.85em;border-collapse:collapse">'
        f"<tr><th></th>{head}</tr>{rows}</table>"
    )


def _robot_values(metrics: PhaseOneMetrics) -> dict[str, float]:
    values: dict[str, float] = {key: getattr(metrics, key) for key in PHASE_ONE_KEYS[:-1]}
    values["total_errors"] = metrics.errors
    return values


def command_html(step: Step, checks: tuple[Check, ...], executing: bool) -> str:
    """The Command & Messages window."""
    if step.command is None:
        text = "(no command executed yet; press g)"
    else:
        text = render_command(step.command)
    state = "executing" if executing else "last executed"
    head = f"command {step.index}"
    robot = ""
    if step.command is not None and step.robots and step.mover is not None:
        # several robots: the command's robot, and when it runs on their shared timeline
        head += f" ({step.mover}, line {step.command.line})"
        robot = f' data-robot="{html.escape(step.mover)}"'
        end = step.start_s + step.duration_s
        when = f"{step.mover}, from {step.start_s:.2f} s to {end:.2f} s of the timeline"
        text_after = f'<div id="kv-robot">{html.escape(when)}</div>'
    else:
        head += f" (line {step.command.line})" if step.command else ""
        text_after = ""
    parts = [
        f'<div id="kv-command" data-index="{step.index}"{robot}><b>{html.escape(head)}, '
        f'{state}</b><pre style="white-space:pre-wrap;margin:2px 0">{html.escape(text)}</pre>'
        f"{text_after}</div>"
    ]
    if step.message:
        parts.append(f'<div id="kv-message">{html.escape(step.message)}</div>')
    if checks:
        last = checks[-1]
        parts.append(
            f'<div id="kv-last-check"><b>goal object {last.index}</b>: '
            f"{html.escape(last.check.message)}</div>"
        )
        items = "".join(
            f'<li data-object="{html.escape(c.check.name)}" '
            f'data-located="{"true" if c.check.located else "false"}">'
            f"{html.escape(c.check.name)}: {html.escape(c.check.message)}</li>"
            for c in checks
        )
        parts.append(
            '<b>Goal objects</b><ol id="kv-checks" style="margin:2px 0;padding-left:1.4em">'
            f"{items}</ol>"
        )
    return "".join(parts)


# ==================================================================== the server
def check_port_free(host: str, port: int) -> None:
    """Raise a ViewerError if ``host:port`` cannot be listened on (port 0: any free port, and
    the host is still checked: a name that does not resolve, or an address of another machine,
    is an error here rather than a server that never starts)."""
    try:
        found = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as exc:
        reason = exc.strerror if isinstance(exc, socket.gaierror) else "not a host name"
        raise ViewerError(
            f"cannot listen on {host!r}: {reason} (--host takes an address or a name of this "
            "machine, such as 127.0.0.1)"
        ) from None
    family, _, _, _, address = found[0]
    probe = socket.socket(family, socket.SOCK_STREAM)
    try:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        probe.bind(address)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise ViewerError(
                f"port {port} on {host} is already in use; choose another with --port"
            ) from None
        raise ViewerError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    finally:
        probe.close()


def serve(
    playback: Steps,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    speed: float = 1.0,
    dump_dir: str | Path = ".",
    on_ready: Callable[[KittingViewer], None] | None = None,
) -> None:
    """Serve the viewer until interrupted (KeyboardInterrupt goes on to the caller)."""
    viewer = KittingViewer(playback, host=host, port=port, speed=speed, dump_dir=dump_dir)
    try:
        if on_ready is not None:
            on_ready(viewer)
        threading.Event().wait()
    finally:
        viewer.close()


def _same_pose(a: tuple[tuple[float, ...], ...], b: tuple[tuple[float, ...], ...]) -> bool:
    """Two camera poses (position, look-at) within a millimetre."""
    return all(
        abs(x - y) <= 1e-3 for u, v in zip(a, b, strict=True) for x, y in zip(u, v, strict=True)
    )


def _node(name: str, *, robot: bool = False) -> str:
    """The scene node of an object: its name, made safe (and kept distinct) for viser's tree.

    ``robot``: a part of the gantry; a part of one of several robots (``robot/<name>/<part>``)
    is ``/kv/robot/<name>/<part>``, under a node of its robot.
    """
    if robot and name.count("/") >= 2:
        owner, _, part = name.removeprefix("robot/").rpartition("/")
        return f"/kv/robot/{_safe(owner)}/{part}"
    safe = re.sub(r"[^A-Za-z0-9_-]", "_", name)
    if safe != name and not name.startswith("robot/"):
        safe += f"_{zlib.crc32(name.encode('utf-8')):08x}"
    return "/kv/" + safe


def _safe(name: str) -> str:
    """A name made safe for one segment of viser's tree (kept distinct)."""
    safe = re.sub(r"[^A-Za-z0-9_-]", "_", name)
    if safe != name:
        safe += f"_{zlib.crc32(name.encode('utf-8')):08x}"
    return safe


class KittingViewer:
    """A running viewer for one playback (stop it with ``close``): a ``Playback`` of one
    program, or a ``JointPlayback`` of several robots' programs on one timeline (a bridge,
    carriage and quill per robot on the shared rails; the robot that runs the command moves,
    the others stand where the timeline has them)."""

    def __init__(
        self,
        playback: Steps,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        speed: float = 1.0,
        dump_dir: str | Path = ".",
        image_size: tuple[int, int] = (960, 600),
    ) -> None:
        import viser

        check_port_free(host, port)
        try:
            # viser prints its banner on standard output, which belongs to --json
            with contextlib.redirect_stdout(sys.stderr):
                self.server = viser.ViserServer(host=host, port=port, verbose=False)
        except OSError as exc:
            raise ViewerError(f"cannot start the viewer on {host}:{port}: {exc}") from None
        if port and self.server.get_port() != port:
            self._stop_server()
            raise ViewerError(f"port {port} on {host} is already in use; choose another")
        self.host = host
        self.port = self.server.get_port()
        self.pb = playback
        self.stage = stage_of(playback.step)
        self._first_scene = build_scene(playback.step, self.stage)  # what cameras frame
        self._image_camera: Any = None  # of the saved images (d key), framed once
        self.dump_dir = Path(dump_dir)
        self.image_size = image_size  # of the scene in saved images (d key)
        self._dumps = 0
        self._lock = threading.RLock()
        self._phase = 1
        self._checks: tuple[Check, ...] = ()
        self._motion: Motion | None = None
        self._motion_t = 0.0
        self._running = False
        self._speed = max(MIN_SPEED, min(MAX_SPEED, speed))
        self._handles: dict[str, Any] = {}  # scene node handles by node name
        self._placed: dict[str, object] = {}  # the pose last sent for each node
        self._label: Any = None  # the label of the goal object checked last
        self._stop = threading.Event()
        try:
            self._setup_scene()
            self._setup_gui()
            self._show(build_scene(playback.step, self.stage))
            self._refresh_panels()
        except BaseException:
            self._stop_server()  # never leave a half-built server listening
            raise
        self._thread = threading.Thread(target=self._loop, name="kitting-viewer", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def close(self) -> None:
        """Stop the animation and the server."""
        self._stop.set()
        self._thread.join(timeout=5)
        self._stop_server()

    def _stop_server(self) -> None:
        with contextlib.redirect_stdout(sys.stderr):
            self.server.stop()

    # ---------------------------------------------------------------- setup
    def _setup_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        # no image-based lighting and no shadows: cheap enough for software rendering
        scene.configure_environment_map(hdri=None)
        scene.configure_default_lights(enabled=False, cast_shadow=False)
        st = self.stage
        scene.add_light_ambient("/light/ambient", intensity=1.4)
        scene.add_light_directional(
            "/light/sun", intensity=2.2, position=(st.x_min - 4.0, st.y_min - 8.0, 12.0)
        )
        scene.add_grid(
            "/floor",
            width=st.x_max - st.x_min,
            height=st.y_max - st.y_min,
            cell_size=st.grid_step,
            section_size=st.grid_step * 2,
            position=((st.x_min + st.x_max) / 2, (st.y_min + st.y_max) / 2, 0.0),
        )
        # the first camera frames the whole workstation: the server's (also Reset View's) for
        # a square view, each browser's again for its own view's shape
        camera = self._framing(ASSUMED_ASPECT, 1.0)
        cam = self.server.initial_camera
        cam.fov = math.radians(camera.fov_deg)
        cam.position = camera.eye
        cam.look_at = camera.target
        cam.up = (0.0, 0.0, 1.0)
        self._initial_pose = (camera.eye, camera.target)
        self.server.on_client_connect(self._watch_client)

    def _framing(self, width: float, height: float) -> Any:
        """The camera that frames the workstation in a view of that shape (a render.Camera)."""
        from kitpipe.viewer.render import workstation_camera

        scale = 1000 / max(width, height)  # the framing depends on the shape alone
        return workstation_camera(
            self._first_scene, max(16, round(width * scale)), max(16, round(height * scale))
        )

    def _watch_client(self, client: Any) -> None:
        """Frame each browser's camera for its 3D view's shape until it is moved.

        A browser first reports the size of its whole window, then of the 3D view between the
        panels: its camera is framed again whenever the view's size changes while the camera
        is still where the viewer put it (the server's first camera or the last framing).
        """
        framed: dict[str, Any] = {}
        lock = threading.Lock()  # (camera updates are handled in a thread pool)

        def update(cam: Any) -> None:
            with lock:
                reframe(cam)

        def reframe(cam: Any) -> None:
            size = (int(cam.image_width), int(cam.image_height))
            if size[0] <= 0 or size[1] <= 0 or framed.get("size") == size:
                return
            here = (tuple(cam.position), tuple(cam.look_at))
            poses = [self._initial_pose, framed.get("pose")]
            if framed and not any(p is not None and _same_pose(here, p) for p in poses):
                return  # moved by the user: left where it is
            camera = self._framing(*size)
            framed["size"], framed["pose"] = size, (camera.eye, camera.target)
            with client.atomic():
                cam.fov = math.radians(camera.fov_deg)
                cam.up_direction = (0.0, 0.0, 1.0)
                cam.position = camera.eye
                cam.look_at = camera.target  # (after the position, which moves it along)

        client.camera.on_update(update)
        update(client.camera)

    def _setup_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(titlebar_content=None, show_logo=False, show_share_button=False)
        gui.main_panel.dock_left()
        gui.main_panel.set_width(260)
        with gui.add_folder("Kitting Viewer controls"):
            nxt = gui.add_button("Next (g, e)")
            run = gui.add_button("Run to end")
            pause = gui.add_button("Pause")
            restart = gui.add_button("Restart (a)")
            speed = gui.add_slider("Animation speed", MIN_SPEED, MAX_SPEED, 0.125, self._speed)
            jump_to = gui.add_number("Jump to command", 0, min=0, max=self.pb.count, step=1)
            jump = gui.add_button("Jump")
            dump = gui.add_button("Save image (d)")
        self._speed_handle = speed
        self._jump_field = jump_to
        nxt.on_click(lambda _: self.next())
        run.on_click(lambda _: self.run_to_end())
        pause.on_click(lambda _: self.pause())
        restart.on_click(lambda _: self.restart())
        speed.on_update(lambda _: self._set_speed(float(speed.value)))
        jump.on_click(lambda _: self.jump(int(jump_to.value)))
        dump.on_click(self._trigger(self.dump_image))
        for key, label, action in (
            ("G", "Next command or goal object", self.next),
            ("E", "Execute the next command (the Kitting Viewer manual's key)", self.next),
            ("F", "Faster animation", lambda: self._set_speed(self._speed * 2)),
            ("S", "Slower animation", lambda: self._set_speed(self._speed / 2)),
            ("A", "Again: restart from the beginning", self.restart),
            ("D", "Dump an image of the scene (PPM)", self.dump_image),
            ("T", "Save the text of both windows", self.dump_text),
        ):
            handle = gui.add_command(label, hotkey=cast(Any, key))
            handle.on_trigger(self._trigger(action))
        metrics_panel = gui.add_panel()
        with metrics_panel.add_tab("Metrics & Settings"):
            self._metrics = gui.add_html("")
        metrics_panel.dock_right()
        metrics_panel.set_width(330)
        command_panel = gui.add_panel()
        with command_panel.add_tab("Command & Messages"):
            self._command = gui.add_html("")
        command_panel.dock_below(metrics_panel)

    @staticmethod
    def _trigger(action: Callable[[], object]) -> Callable[[object], None]:
        def handler(_: object) -> None:
            action()

        return handler

    # ---------------------------------------------------------------- actions
    def next(self) -> None:
        """Execute the next command, or check the next goal object; ignored while moving."""
        with self._lock:
            if self._motion is not None:
                return
            self._next_locked()

    def _next_locked(self, *, quiet: bool = False) -> bool:
        """Start the next command or check the next goal object; False if nothing is left.

        ``quiet``: leave the windows to the caller (the animation loop updates them once a
        frame).
        """
        if self._phase == 1:
            before = self.pb.step
            after = self.pb.advance()
            if after is not None:
                self._motion = Motion(before, after, after.duration_s)
                self._motion_t = 0.0
                if not quiet:
                    self._refresh_command(executing=True)
                return True
            self._phase = 2
        if len(self._checks) < len(self.pb.checks):
            self._checks = self.pb.checks[: len(self._checks) + 1]
            self._label_check(self._checks[-1])
            if not quiet:
                self._refresh_panels()
            return True
        if not quiet:
            self._refresh_panels()
        return False

    def run_to_end(self) -> None:
        with self._lock:
            self._running = True

    def pause(self) -> None:
        with self._lock:
            self._running = False

    def restart(self) -> None:
        with self._lock:
            self._running = False
            self._motion = None
            self._phase = 1
            self._checks = ()
            self._label_check(None)
            self.pb.restart()
            self._show(build_scene(self.pb.step, self.stage))
            self._refresh_panels()

    def jump(self, index: int) -> None:
        """Show the state after command ``index`` at once (no animation)."""
        with self._lock:
            self._running = False
            self._motion = None
            self._phase = 1
            self._checks = ()
            self._label_check(None)
            step = self.pb.jump(index)
            self._show(build_scene(step, self.stage))
            self._refresh_panels()

    def _set_speed(self, value: float) -> None:
        with self._lock:
            self._speed = max(MIN_SPEED, min(MAX_SPEED, value))
            if abs(float(self._speed_handle.value) - self._speed) > 1e-9:
                self._speed_handle.value = self._speed  # type: ignore[misc]

    def dump_image(self) -> Path:
        """Save the scene and both text windows as kittingViewer_NNNN.ppm (the original's d)."""
        from kitpipe.viewer.render import render_image, render_windows, write_image

        with self._lock:
            scene = build_scene(self.pb.step, self.stage)
            text = windows_text(self.pb.step, self._checks)
            path = self.dump_dir / f"kittingViewer_{self._dumps:04d}.ppm"
            self._dumps += 1
        width, height = self.image_size
        if self._image_camera is None:  # the same view for every saved image
            from kitpipe.viewer.render import workstation_camera

            self._image_camera = workstation_camera(self._first_scene, width, height)
        image = render_image(scene, width=width, height=height, camera=self._image_camera)
        write_image(render_windows(image, text), path)
        return path

    def dump_text(self) -> Path:
        """Save the text of both windows as kittingViewer_NNNN.txt (the original's t key)."""
        with self._lock:
            text = windows_text(self.pb.step, self._checks)
            path = self.dump_dir / f"kittingViewer_{self._dumps:04d}.txt"
            self._dumps += 1
        try:
            files.write_text(path, text)
        except OSError as exc:
            raise ViewerError(f"cannot write: {exc.strerror}", path=path) from exc
        return path

    # ---------------------------------------------------------------- drawing
    def _label_check(self, check: Check | None) -> None:
        """Mark the goal object just checked in the 3D view with its result."""
        if self._label is not None:
            self._label.remove()
            self._label = None
        body = self.pb.step.body(check.check.name) if check is not None else None
        if check is None or body is None:
            return
        height = body.box.height if body.box is not None else 100.0
        x, y, z = body.point
        mark = "located correctly" if check.check.located else "NOT located correctly"
        self._label = self.server.scene.add_label(
            "/kv_check",
            f"{check.index}. {check.check.name}: {mark}",
            position=(x / 1000, y / 1000, (z + height) / 1000 + 0.05),
        )

    def _metrics_html(self, step: Step) -> str:
        check = self._checks[-1] if self._checks else None
        return metrics_html(step, check, self._phase, self.pb.count, len(self.pb.checks))

    def _refresh_panels(self) -> None:
        self._metrics.content = self._metrics_html(self.pb.step)
        self._refresh_command(executing=False)

    def _refresh_command(self, *, executing: bool) -> None:
        self._command.content = command_html(self.pb.step, self._checks, executing)
        # the jump field follows the playback: it shows the command shown
        if int(self._jump_field.value) != self.pb.step.index:
            self._jump_field.value = self.pb.step.index  # type: ignore[misc]

    def _show(self, scene: Scene) -> None:
        """Put every body of the scene where it is (adding the ones not drawn yet)."""
        seen: set[str] = set()
        with self.server.atomic():
            for body in scene.bodies:
                node = _node(body.name, robot=body.kind == "Robot")
                seen.add(node)
                frame = self._handles.get(node)
                if body.kind == "Robot" and body.name.endswith("/quill"):
                    # the quill is a unit box scaled to its length
                    size = body.pieces[0].size
                    if frame is None:
                        frame = self.server.scene.add_box(
                            node,
                            color=body.color,
                            dimensions=(size[0], size[1], 1.0),
                            cast_shadow=False,
                            receive_shadow=False,
                        )
                        self._handles[node] = frame
                    if self._placed.get(node) != (body.position, size):
                        frame.scale = (1.0, 1.0, size[2])
                        frame.position = body.position
                        self._placed[node] = (body.position, size)
                    continue
                if frame is None:
                    frame = self.server.scene.add_frame(node, show_axes=False)
                    for i, piece in enumerate(body.pieces):
                        self.server.scene.add_box(
                            f"{node}/p{i}",
                            color=body.color,
                            dimensions=piece.size,
                            position=piece.center,
                            cast_shadow=False,
                            receive_shadow=False,
                        )
                    self._handles[node] = frame
                if self._placed.get(node) != (body.position, body.rotation):
                    frame.position = body.position
                    frame.wxyz = quaternion_wxyz(body.rotation)
                    self._placed[node] = (body.position, body.rotation)
            for node in list(self._handles):
                if node not in seen:
                    self._handles.pop(node).remove()
                    self._placed.pop(node, None)

    def _loop(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            time.sleep(FRAME_S)
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                self._frame(dt * self._speed)

    def _frame(self, budget: float) -> None:
        """Advance the animation by ``budget`` seconds of robot time (several commands if short)."""
        finished: Step | None = None  # the last command that ended in this frame
        checked = False
        for _ in range(MAX_COMMANDS_PER_FRAME):
            motion = self._motion
            if motion is None:
                if not self._running:
                    break
                phase = self._phase
                if not self._next_locked(quiet=True):
                    self._running = False
                    break
                checked = checked or phase == 2 or self._phase == 2
                continue
            need = motion.duration_s - self._motion_t
            if budget < need:
                self._motion_t += budget
                self._show(motion.scene_at(self.stage, self._motion_t))
                if finished is not None:
                    self._metrics.content = self._metrics_html(finished)
                    self._refresh_command(executing=True)
                return
            budget -= need
            self._motion = None
            finished = motion.after
        if finished is not None:
            self._show(build_scene(self.pb.step, self.stage))
        if finished is not None or checked:
            self._refresh_panels()

"""``rgb_array`` frames of a flight drawn with numpy and Pillow (no OpenGL), and a live window.

A frame shows the vehicle, its body axes, the goal with b1d, the flight bounds and the errors;
the camera looks at the goal with -e3 up (docs/envs.md, "Rendering and seeding").
"""

from __future__ import annotations

import itertools
import os
import sys
import time
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

Color = tuple[int, int, int]
BACKGROUND, BOUNDS, GRID, SHADOW = (250, 250, 248), (190, 190, 190), (225, 225, 222), (200, 200, 198)
AXIS_COLORS: tuple[Color, Color, Color] = ((214, 39, 40), (44, 160, 44), (31, 119, 180))  # b1, b2, b3
ARM, ROTOR, FRONT_ROTOR = (60, 60, 60), (120, 120, 120), (214, 39, 40)
GOAL, HEADING, CRASH = (40, 40, 40), (255, 127, 14), (200, 0, 0)
ROTOR_RADIUS, AXIS_LENGTH, HEADING_LENGTH = 0.12, 0.35, 0.5  # m, drawn: rotor disc radius, body axes, commanded heading arrow
NON_INTERACTIVE_BACKENDS = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}
TO_Z_UP = np.diag([1.0, -1.0, -1.0])  # paper frame (e3 down) -> a z-up frame for the camera
# the camera: a pinhole looking at the goal from this direction and distance, drawn at SUPERSAMPLE x size
WIDTH, HEIGHT, SUPERSAMPLE = 400, 400, 2  # px
AZIMUTH_DEG, ELEVATION_DEG, DISTANCE, FOV_DEG = -50.0, 22.0, 3.9, 45.0  # from e1, above the horizontal, m, vertical


def has_display() -> bool:
    """Whether a window can be opened here (on Linux: DISPLAY or WAYLAND_DISPLAY is set)."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@dataclass
class Scene:
    """What one frame shows, in the paper frame (e3 down), SI units.

    :param x: vehicle position.
    :param R: vehicle attitude, columns b1, b2, b3.
    :param x_goal: goal position x_d.
    :param R_goal: goal frame, first column the commanded heading b1d.
    :param arm: distance from the centre to each rotor [m].
    :param bounds: half-width of the flight bounds around the goal [m] (a crash beyond).
    :param t: time since the episode began [s].
    :param e_x: position error x - x_d [m].
    :param e_b1: heading error [rad].
    :param crashed: whether the last step left the flight bounds.
    """

    x: np.ndarray
    R: np.ndarray
    x_goal: np.ndarray
    R_goal: np.ndarray
    arm: float
    bounds: float
    t: float
    e_x: np.ndarray
    e_b1: float
    crashed: bool = False


class FrameRenderer:
    """Draws :class:`Scene` s as ``uint8`` RGB arrays (height, width, 3)."""

    def __init__(self) -> None:
        self._font = _font(max(10, HEIGHT // 30))
        self._big_font = _font(max(10, HEIGHT // 30) * SUPERSAMPLE)
        self._background: tuple[tuple, Image.Image] | None = None  # (goal and bounds, their picture)

    def _view(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera position and world-to-camera rotation (rows: right, up, forward) looking at ``target`` (z-up)."""
        az, el = np.deg2rad(AZIMUTH_DEG), np.deg2rad(ELEVATION_DEG)
        eye = target + DISTANCE * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        forward = (target - eye) / np.linalg.norm(target - eye)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return eye, np.stack([right, up, forward])

    def _project(self, points: np.ndarray, eye: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Paper-frame points (..., 3) -> pixels (..., 2) on the supersampled canvas, and depth (:meth:`_view`'s eye, rot)."""
        s = SUPERSAMPLE
        cam = (points @ TO_Z_UP.T - eye) @ rot.T
        depth = np.maximum(cam[..., 2], 1e-3)
        focal = s * HEIGHT / 2 / np.tan(np.deg2rad(FOV_DEG) / 2)
        px = s * WIDTH / 2 + focal * cam[..., 0] / depth
        py = s * HEIGHT / 2 - focal * cam[..., 1] / depth
        return np.stack([px, py], axis=-1), depth

    def draw(self, scene: Scene) -> np.ndarray:
        """The frame of ``scene``."""
        s = SUPERSAMPLE
        eye, rot = self._view(scene.x_goal @ TO_Z_UP.T)

        def project(points) -> np.ndarray:
            return self._project(np.asarray(points, dtype=float), eye, rot)[0]

        pen = ImageDraw.Draw(image := self._static_layer(scene, project).copy())
        self._draw_shadow(pen, scene, project, s)
        self._draw_goal(pen, scene, project, s)
        self._draw_vehicle(pen, scene, eye, rot, s)
        if s > 1:
            image = image.reduce(s)
        self._draw_text(ImageDraw.Draw(image), scene)
        return np.asarray(image, dtype=np.uint8)

    def _static_layer(self, scene: Scene, project) -> Image.Image:
        """Bounds, grid and legend, drawn once per goal and bounds and kept."""
        key = (scene.x_goal.tobytes(), scene.R_goal.tobytes(), scene.bounds)
        if self._background is None or self._background[0] != key:
            s = SUPERSAMPLE
            pen = ImageDraw.Draw(image := Image.new("RGB", (WIDTH * s, HEIGHT * s), BACKGROUND))
            self._draw_bounds(pen, scene, project, s)
            self._draw_legend(pen, s)
            self._background = (key, image)
        return self._background[1]

    # the _draw_* helpers take the pen, the scene, a points -> pixels function and the supersampling factor

    def _draw_bounds(self, pen: ImageDraw.ImageDraw, scene: Scene, project, s: int) -> None:
        """The flight bounds: a grid on their floor (below the goal) and their edges."""
        b, G, x_d = scene.bounds, scene.R_goal, scene.x_goal
        for u in np.linspace(-b, b, 5):  # floor grid, the floor at +e3 (down) in the goal frame
            for a, z in (((u, -b, b), (u, b, b)), ((-b, u, b), (b, u, b))):
                pen.line([tuple(p) for p in project([x_d + G @ np.array(a), x_d + G @ np.array(z)])], fill=GRID, width=s)
        corners = np.array([[i, j, k] for i in (-b, b) for j in (-b, b) for k in (-b, b)])
        pixels = project(x_d + corners @ G.T)
        for i, j in itertools.combinations(range(8), 2):
            if np.count_nonzero(corners[i] != corners[j]) == 1:  # an edge of the cube
                pen.line([tuple(pixels[i]), tuple(pixels[j])], fill=BOUNDS, width=s)

    def _draw_shadow(self, pen: ImageDraw.ImageDraw, scene: Scene, project, s: int) -> None:
        """The vehicle's arms dropped straight down (along e3) onto the floor of the bounds."""
        floor = (scene.x_goal + scene.R_goal @ np.array([0.0, 0.0, scene.bounds]))[2]
        for tip in _rotor_centres(scene):
            pen.line([tuple(p) for p in project([[scene.x[0], scene.x[1], floor], [tip[0], tip[1], floor]])], fill=SHADOW, width=3 * s)

    def _draw_goal(self, pen: ImageDraw.ImageDraw, scene: Scene, project, s: int) -> None:
        """The goal (a ring and a vertical tick) and the commanded heading b1d (an arrow)."""
        x_d, b1d = scene.x_goal, scene.R_goal[:, 0]
        (cx, cy), r = project(x_d), 5 * s
        pen.ellipse([cx - r, cy - r, cx + r, cy + r], outline=GOAL, width=s)
        tip = x_d + HEADING_LENGTH * b1d
        side = np.cross([0.0, 0.0, 1.0], b1d)
        head = [tip, tip - 0.12 * b1d + 0.06 * side, tip - 0.12 * b1d - 0.06 * side]
        pen.line([tuple(p) for p in project([x_d, tip])], fill=HEADING, width=3 * s)
        pen.polygon([tuple(p) for p in project(head)], fill=HEADING)

    def _draw_vehicle(self, pen: ImageDraw.ImageDraw, scene: Scene, eye: np.ndarray, rot: np.ndarray, s: int) -> None:
        """Arms, rotor discs and body axes, far parts first."""
        x, R = scene.x, scene.R
        items: list[tuple[float, str, np.ndarray, Color]] = []
        angles = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        circle = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1) * ROTOR_RADIUS
        for i, centre in enumerate(_rotor_centres(scene)):
            disc = centre + circle @ R.T
            pixels, depth = self._project(disc, eye, rot)
            items.append((float(depth.mean()), "disc", pixels, FRONT_ROTOR if i == 0 else ROTOR))
            pixels, depth = self._project(np.stack([x, centre]), eye, rot)
            items.append((float(depth.mean()), "arm", pixels, ARM))
        for k in range(3):
            pixels, depth = self._project(np.stack([x, x + AXIS_LENGTH * R[:, k]]), eye, rot)
            items.append((float(depth.mean()) - 0.05, "axis", pixels, AXIS_COLORS[k]))  # axes over the discs
        for _, kind, pixels, color in sorted(items, key=lambda item: -item[0]):
            points = [tuple(p) for p in pixels]
            if kind == "disc":
                pen.polygon(points, outline=color, width=2 * s)
            else:
                pen.line(points, fill=color, width=(3 if kind == "arm" else 2) * s)

    def _draw_text(self, pen: ImageDraw.ImageDraw, scene: Scene) -> None:
        """Time and errors at the top, and a crash notice."""
        ex_cm = 100.0 * float(np.linalg.norm(scene.e_x))
        pen.text((8, 6), f"t = {scene.t:5.2f} s   |e_x| = {ex_cm:5.1f} cm   e_b1 = {np.rad2deg(scene.e_b1):6.1f} deg", fill=GOAL, font=self._font)
        if scene.crashed:
            pen.text((8, 10 + self._font.size), "CRASH: left the flight bounds", fill=CRASH, font=self._font)

    def _draw_legend(self, pen: ImageDraw.ImageDraw, s: int) -> None:
        """What each colour is, along the bottom edge (on the supersampled canvas)."""
        font = self._big_font
        y, x = s * HEIGHT - font.size - 8 * s, 8 * s
        for label, color in zip(("b1", "b2", "b3", "b1d (goal heading)"), (*AXIS_COLORS, HEADING)):
            pen.text((x, y), label, fill=color, font=font)
            x += int(pen.textlength(label, font=font)) + 12 * s


def _rotor_centres(scene: Scene) -> list[np.ndarray]:
    """Motor positions x + R (d axis): on +b1 (the front), +b2, -b1, -b2."""
    R, d = scene.R, scene.arm
    return [scene.x + d * R[:, 0], scene.x + d * R[:, 1], scene.x - d * R[:, 0], scene.x - d * R[:, 1]]


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    """Pillow's bundled font at ``size`` px (the bitmap one where FreeType is missing)."""
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow < 10.1 or no FreeType
        return ImageFont.load_default()


class RealTimeClock:
    """Paces a simulation to the wall clock (PyBullet's GUI shows itself)."""

    def __init__(self) -> None:
        self._start_wall: float | None = None

    def tick(self, sim_time: float) -> None:
        """Sleep until ``sim_time`` seconds of the episode have passed on the wall clock."""
        now = time.perf_counter()
        if self._start_wall is None or sim_time == 0.0:
            self._start_wall = now
        if (ahead := self._start_wall + sim_time - now) > 0:
            time.sleep(ahead)


class HumanWindow(RealTimeClock):
    """A live matplotlib window, redrawn at most ``max_fps`` times a second and paced to real time.

    :param title: window title.
    :param max_fps: most redraws per second.
    """

    def __init__(self, title: str = "quadrotor", max_fps: float = 30.0) -> None:
        if not has_display():
            raise RuntimeError('render_mode="human" needs a display (DISPLAY or WAYLAND_DISPLAY is not set); '
                               'use render_mode="rgb_array" and record a video instead')
        import matplotlib.pyplot as plt

        if plt.get_backend().lower() in NON_INTERACTIVE_BACKENDS:
            raise RuntimeError(f"matplotlib's backend {plt.get_backend()!r} opens no window; set MPLBACKEND to an interactive one (e.g. TkAgg)")
        super().__init__()
        self._plt, self.max_fps, self._title = plt, max_fps, title
        self._figure, self._image, self._last_draw = None, None, -np.inf

    def due(self, sim_time: float) -> bool:
        """Whether a frame at ``sim_time`` should be drawn (at most ``max_fps`` per second)."""
        return sim_time == 0.0 or sim_time - self._last_draw >= 1.0 / self.max_fps

    def show(self, frame: np.ndarray, sim_time: float) -> None:
        """Display ``frame`` (taken at ``sim_time`` seconds into the episode), then wait for real time."""
        plt = self._plt
        if self._figure is None or not plt.fignum_exists(self._figure.number):
            self._figure, ax = plt.subplots(num=self._title, figsize=(frame.shape[1] / 100, frame.shape[0] / 100))
            ax.set_axis_off()
            self._figure.subplots_adjust(0, 0, 1, 1)
            self._image = ax.imshow(frame)
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._last_draw = sim_time
        self._figure.canvas.draw_idle()
        self._figure.canvas.flush_events()
        self.tick(sim_time)

    def close(self) -> None:
        """Close the window."""
        if self._figure is not None:
            self._plt.close(self._figure)
            self._figure = None


# Copyright 2026 omni_relay_controller maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""A PNG strip of a MuJoCo run (``simulate --engine mujoco --frames``), rendered offscreen.

What it holds:

- :class:`QposRecorder`, a wrapper around the run's ``MujocoPlant`` that keeps copies of
  MuJoCo's full position vector (chassis pose and tilt, wheel and roller angles) at the
  state rows of the frames; it only reads the simulation's data, so the run is the same
  bit for bit with and without it (test_mujoco_frames checks it);
- :class:`FrameRenderer`: a *render copy* of the run's model (the same MJCF, compiled
  again through ``mujoco.MjSpec`` with a checker floor, a light and a heading mark on the
  chassis: none of it is in the model the physics steps), drawn by ``mujoco.Renderer``
  from a fixed camera above the run at an angle, with the reference path and the path
  driven so far on the floor;
- :func:`write_strip`: the frames as a grid (matplotlib), each labelled with its time.

The GL backend: ``import mujoco`` reads ``MUJOCO_GL`` once, when it first imports
``mujoco.rendering.classic.gl_context`` (from ``mujoco/__init__``); unset, it picks GLFW,
which needs a display. :func:`choose_gl_backend` sets ``MUJOCO_GL=egl`` (headless, Mesa's
libEGL) when it is unset, and must run before mujoco is first imported, so ``simulate``
calls it before it builds the engine. EGL through PyOpenGL (requirements.txt) is the
optional dependency here; without it, :class:`RendererUnavailable` says in one line what
to install.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

from omni_msgs_config.params import Config
from omni_relay_controller.optional import agg_figure

from .mjcf import build_mjcf, MjcfSpec
from .mujoco_engine import import_mujoco

#: Frames of a strip when ``--frame-count`` is not given, and the most it takes.
DEFAULT_FRAME_COUNT = 8
MAX_FRAME_COUNT = 32
#: Size of one frame (pixels) and frames per row of the strip.
FRAME_WIDTH, FRAME_HEIGHT = 320, 240
COLUMNS = 4
#: GL backend set when MUJOCO_GL is unset: EGL renders without a display.
DEFAULT_GL = 'egl'
#: What to install when the renderer does not come up.
INSTALL_HINT = ('install PyOpenGL (requirements.txt pins it; make setup installs it) and an '
                'EGL driver (Debian: libegl1 libegl-mesa0), or set MUJOCO_GL=osmesa with '
                'libosmesa6')
#: Camera: elevation (deg, negative looks down) and azimuth (deg; 90 looks along +y).
CAMERA_ELEVATION = -55.0
CAMERA_AZIMUTH = 90.0
#: Nearest camera distance (m): a short run still shows the robot large.
CAMERA_MIN_DISTANCE = 1.2
#: Most floor segments of each drawn path (the paths are subsampled to this).
PATH_SEGMENTS = 200
#: Colours (RGBA) of the reference path, the driven path and the heading mark.
REFERENCE_RGBA = (0.1, 0.6, 0.2, 1.0)
PATH_RGBA = (0.9, 0.4, 0.0, 1.0)
HEADING_RGBA = (0.85, 0.1, 0.1, 1.0)


class RendererUnavailable(RuntimeError):
    """MuJoCo's offscreen renderer does not come up here; the message says what to install."""


def choose_gl_backend() -> str:
    """Set ``MUJOCO_GL`` to :data:`DEFAULT_GL` when unset; return the backend mujoco will use.

    mujoco reads the variable when it is first imported (module docstring): when it was
    imported before with the variable unset, it uses GLFW whatever is set now.
    """
    if 'MUJOCO_GL' in os.environ:
        return os.environ['MUJOCO_GL']
    if 'mujoco' in sys.modules:
        return 'glfw (mujoco was imported before MUJOCO_GL was set)'
    os.environ['MUJOCO_GL'] = DEFAULT_GL
    return DEFAULT_GL


def frame_rows(steps: int, count: int) -> list:
    """Return ``count`` state rows evenly spaced over 0..steps (first and last included)."""
    if not 2 <= count <= steps + 1:
        raise ValueError(f'a strip of {count} frames needs 2 to steps + 1 of them, and this '
                         f'run has {steps} control periods')
    return [int(round(j * steps / (count - 1))) for j in range(count)]


class QposRecorder:
    """Step ``plant`` (a ``MujocoPlant``) and keep its ``data.qpos`` at state ``rows``.

    State row k is the state after k calls of :meth:`advance` (row 0: the start, placed by
    ``set_state`` as the plant's first ``advance`` places it).
    """

    def __init__(self, plant, rows):
        self.plant = plant
        self.rows = frozenset(rows)
        self.qpos = {}
        self.calls = 0

    @property
    def traction(self):
        """The plant's traction statistics (what the simulator reads at the end)."""
        return self.plant.traction

    def advance(self, state, torques, duration_s: float) -> tuple:
        """Advance the plant as ``MujocoPlant.advance`` does; keep qpos at the chosen rows."""
        if self.calls == 0 and 0 in self.rows:
            # The plant's first advance places the robot with set_state (it has no last
            # state); doing it here first gives the same placement, which it then repeats.
            self.plant.set_state(state)
            self.qpos[0] = self.plant.data.qpos.copy()
        new = self.plant.advance(state, torques, duration_s)
        self.calls += 1
        if self.calls in self.rows:
            self.qpos[self.calls] = self.plant.data.qpos.copy()
        return new


def render_spec(mujoco, spec: MjcfSpec):
    """Return the MjSpec of the render copy: the run's MJCF plus floor texture, light, mark."""
    render = mujoco.MjSpec.from_string(build_mjcf(spec))
    render.add_texture(name='grid', type=mujoco.mjtTexture.mjTEXTURE_2D,
                       builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.85, 0.85, 0.85],
                       rgb2=[0.7, 0.7, 0.7], width=256, height=256)
    material = render.add_material(name='grid', texrepeat=[2.0, 2.0], texuniform=True)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = 'grid'
    render.geom('floor').material = 'grid'
    # A directional light without shadows (a shadow map over the whole floor shows bands)
    # and a brighter headlight than MuJoCo's default, so the chassis is not dark.
    render.worldbody.add_light(type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                               dir=[0.0, 0.3, -1.0], diffuse=[0.5, 0.5, 0.5],
                               castshadow=False)
    render.visual.headlight.ambient = [0.35, 0.35, 0.35]
    render.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    # A red bar from the centre along the body x axis: the heading psi.
    L = spec.wheel_distance
    render.body('chassis').add_geom(name='heading_mark', type=mujoco.mjtGeom.mjGEOM_BOX,
                                    size=[0.3 * L, 0.02, 0.004], pos=[0.3 * L, 0.0, 0.012],
                                    rgba=list(HEADING_RGBA), contype=0, conaffinity=0)
    return render


def camera_placement(positions, margin: float, fovy_deg: float = 45.0) -> tuple:
    """Return (lookat xyz, distance m) of a camera that sees every xy of ``positions``.

    ``margin`` (m) is added around the positions' bounding box (the robot's own size).
    """
    xy = np.asarray(positions, dtype=float)[:, :2]
    low, high = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    centre = 0.5 * (low + high)
    extent = float(max(high - low))
    # The box fills the vertical field of view, with 10 % to spare.
    distance = 1.1 * 0.5 * extent / math.tan(math.radians(0.5 * fovy_deg))
    return (float(centre[0]), float(centre[1]), 0.0), max(CAMERA_MIN_DISTANCE, distance)


class FrameRenderer:
    """MuJoCo's offscreen renderer on the render copy of ``config``'s robot.

    Raises :class:`RendererUnavailable` (one line) when the GL context does not come up,
    and ``MujocoMissing`` without mujoco. Call :func:`choose_gl_backend` before mujoco is
    first imported, and :meth:`close` when done.
    """

    def __init__(self, config: Config, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT):
        backend = choose_gl_backend()
        self.mujoco = mujoco = import_mujoco()
        self.spec = spec = MjcfSpec.from_config(config)
        self.model = mujoco_model = render_spec(mujoco, spec).compile()
        self.data = mujoco.MjData(mujoco_model)
        self.width, self.height = width, height
        renderer_class = getattr(mujoco, 'Renderer', None)
        try:
            if renderer_class is None:
                raise ImportError('mujoco.Renderer is missing')
            self.renderer = renderer_class(mujoco_model, height=height, width=width)
        except Exception as error:  # any failure to bring up GL means: not available here
            reason = ' '.join(str(error).split()) or type(error).__name__
            raise RendererUnavailable(f'{reason} (MUJOCO_GL={backend}); {INSTALL_HINT}') \
                from None

    def render(self, qpos, reference_xy=None, path_xy=None, lookat=(0.0, 0.0, 0.0),
               distance: float = CAMERA_MIN_DISTANCE) -> np.ndarray:
        """Return the (height, width, 3) uint8 image of the robot at MuJoCo position ``qpos``.

        ``reference_xy`` and ``path_xy`` ((n, 2) m) are drawn on the floor as lines.
        """
        mujoco, data = self.mujoco, self.data
        data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, data)
        camera = mujoco.MjvCamera()
        camera.lookat[:] = lookat
        camera.distance = distance
        camera.azimuth, camera.elevation = CAMERA_AZIMUTH, CAMERA_ELEVATION
        self.renderer.update_scene(data, camera)
        for points, rgba in ((reference_xy, REFERENCE_RGBA), (path_xy, PATH_RGBA)):
            if points is not None and len(points) > 1:
                self._add_line(points, rgba)
        return self.renderer.render().copy()

    def _add_line(self, points, rgba) -> None:
        """Add floor-level capsule segments through ``points`` to the renderer's scene."""
        mujoco, scene = self.mujoco, self.renderer.scene
        points = np.asarray(points, dtype=float)
        step = max(1, -(-(len(points) - 1) // PATH_SEGMENTS))
        points = np.vstack([points[::step], points[-1:]])
        colour = np.asarray(rgba, dtype=np.float32)
        for a, b in zip(points[:-1], points[1:]):
            if scene.ngeom >= scene.maxgeom:
                break
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                np.zeros(9), colour)
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.006,
                                 np.array([a[0], a[1], 0.002]), np.array([b[0], b[1], 0.002]))
            scene.ngeom += 1

    def close(self) -> None:
        """Free the GL context."""
        self.renderer.close()


def render_frames(renderer: FrameRenderer, recorder: QposRecorder, result) -> tuple:
    """Render the recorded rows of ``result`` (a SimulationResult); return (images, times).

    The camera is fixed over the whole run (it sees the reference and the driven path);
    each frame draws the path driven up to its time.
    """
    states = np.asarray(result.state)
    period = 1.0 / result.control_rate
    margin = renderer.spec.wheel_distance + 2.0 * renderer.spec.wheel_radius
    reference = np.asarray(result.reference)[:, :2]
    lookat, distance = camera_placement(np.vstack([states[:, :2], reference]), margin)
    images, times = [], []
    for row in sorted(recorder.qpos):
        images.append(renderer.render(recorder.qpos[row], reference, states[:row + 1, :2],
                                      lookat, distance))
        times.append(row * period)
    return images, times


def write_strip(path, images, times, columns: int = COLUMNS) -> None:
    """Write ``images`` as a grid, ``columns`` a row, each labelled ``t = ... s``.

    The file has exactly columns x width by rows x height pixels (rows = ceil(n / columns),
    columns at most n): one frame pixel per file pixel, the labels drawn inside the frames.
    """
    count = len(images)
    columns = min(columns, count)
    rows = -(-count // columns)
    height, width = images[0].shape[:2]
    dpi = 100
    figure = agg_figure(figsize=(columns * width / dpi, rows * height / dpi), dpi=dpi,
                        facecolor='white')
    for i, (image, t) in enumerate(zip(images, times)):
        row, column = divmod(i, columns)
        axes = figure.add_axes((column / columns, 1.0 - (row + 1) / rows, 1.0 / columns,
                                1.0 / rows))
        axes.imshow(image, interpolation='nearest', aspect='auto')
        axes.set_axis_off()
        axes.text(0.03, 0.95, f't = {t:.3f} s', transform=axes.transAxes, va='top',
                  ha='left', fontsize=10,
                  bbox={'facecolor': 'white', 'alpha': 0.8, 'edgecolor': 'none'})
    figure.savefig(path, dpi=dpi, facecolor='white')

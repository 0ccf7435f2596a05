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

"""Tests of ``simulate --engine mujoco --frames``: the PNG strip of a MuJoCo run.

The rendering runs ``simulate`` in a subprocess: mujoco picks its GL backend when it is
first imported (mujoco_frames), and in this process another test may have imported it
already. Where the offscreen renderer does not come up (no PyOpenGL, no EGL), the
rendering test is skipped after trying, with the one-line reason ``simulate`` gave.
"""

import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from omni_msgs_config.params import Config
from omni_sim_plant import mujoco_frames

ROOT = Path(__file__).resolve().parent.parent
MUJOCO_CONFIG = Config().replace(plant={'engine': 'mujoco'})


def _needs_mujoco():
    pytest.importorskip('mujoco', reason='mujoco-core is not installed (make setup installs it)')


def _simulate(args, prelude='', env_update=None):
    """Run simulate's main in a fresh interpreter, MUJOCO_GL unset unless given."""
    env = {k: v for k, v in os.environ.items() if k not in ('MUJOCO_GL', 'PYOPENGL_PLATFORM')}
    env['PYTHONPATH'] = str(ROOT) + os.pathsep + env.get('PYTHONPATH', '')
    env.update(env_update or {})
    code = (f'import sys\n{prelude}\nfrom omni_sim_plant.simulate_cli import main\n'
            f'sys.exit(main({list(args)!r}))\n')
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=env, cwd=str(ROOT), timeout=300)


def test_frame_rows_are_evenly_spaced_with_both_ends():
    # 200 periods in 7 gaps of 28.571...: 28.57, 57.14, 85.71, ... rounded.
    assert mujoco_frames.frame_rows(200, 8) == [0, 29, 57, 86, 114, 143, 171, 200]
    assert mujoco_frames.frame_rows(3, 4) == [0, 1, 2, 3]
    for steps, count in ((200, 1), (3, 5)):
        with pytest.raises(ValueError):
            mujoco_frames.frame_rows(steps, count)


def test_camera_sees_the_whole_box():
    # A 1 m wide box fills the 45 degree field of view with 10 % to spare:
    # distance = 1.1 * 0.5 / tan(22.5 deg) = 1.32787 m.
    lookat, distance = mujoco_frames.camera_placement([(0.0, 0.0), (1.0, 0.2)], margin=0.0)
    assert lookat == (0.5, 0.1, 0.0)
    assert distance == pytest.approx(1.1 * 0.5 / math.tan(math.radians(22.5)), rel=1e-12)
    # A short run: no closer than the nearest distance.
    _, near = mujoco_frames.camera_placement([(0.0, 0.0), (0.01, 0.0)], margin=0.05)
    assert near == mujoco_frames.CAMERA_MIN_DISTANCE


def test_gl_backend_set_only_when_unset_and_before_mujoco(monkeypatch):
    # setenv then delenv: the variable is restored to what it was after the test.
    monkeypatch.setenv('MUJOCO_GL', 'placeholder')
    monkeypatch.delenv('MUJOCO_GL')
    monkeypatch.delitem(sys.modules, 'mujoco', raising=False)
    assert mujoco_frames.choose_gl_backend() == 'egl'
    assert os.environ['MUJOCO_GL'] == 'egl'
    monkeypatch.setenv('MUJOCO_GL', 'osmesa')
    assert mujoco_frames.choose_gl_backend() == 'osmesa'
    assert os.environ['MUJOCO_GL'] == 'osmesa'
    # mujoco imported before: it chose GLFW, and setting the variable now changes nothing.
    monkeypatch.delenv('MUJOCO_GL')
    monkeypatch.setitem(sys.modules, 'mujoco', object())
    assert mujoco_frames.choose_gl_backend().startswith('glfw')
    assert 'MUJOCO_GL' not in os.environ


def test_recording_frames_leaves_the_run_bit_identical():
    _needs_mujoco()
    from omni_sim_plant.offline_simulator import simulate
    config = MUJOCO_CONFIG.replace(plant={'wheel_model': 'anisotropic'})
    plain = simulate(config, duration=0.2, control_rate=500.0)
    rows = mujoco_frames.frame_rows(100, 5)
    recorders = []

    def wrap(plant):
        recorders.append(mujoco_frames.QposRecorder(plant, rows))
        return recorders[-1]

    recorded = simulate(config, duration=0.2, control_rate=500.0, wrap_engine=wrap)
    for name in ('state', 'errors', 'u_command', 'torques'):
        assert np.array_equal(getattr(plain, name), getattr(recorded, name)), name
    assert plain.traction == recorded.traction
    qpos = recorders[0].qpos
    assert sorted(qpos) == rows == [0, 25, 50, 75, 100]
    # qpos holds the chassis position the run reported at those rows.
    for row in rows:
        assert tuple(qpos[row][:2]) == tuple(recorded.state[row, :2])


def test_render_copy_is_the_same_robot():
    _needs_mujoco()
    from omni_sim_plant.mujoco_engine import import_mujoco, MujocoPlant
    mujoco = import_mujoco()
    plant = MujocoPlant(MUJOCO_CONFIG)
    render = mujoco_frames.render_spec(mujoco, plant.spec).compile()
    # Same joints (so a qpos means the same pose), same masses and inertias.
    assert render.nq == plant.model.nq and render.nv == plant.model.nv
    assert np.array_equal(render.jnt_qposadr, plant.model.jnt_qposadr)
    assert np.array_equal(render.body_mass, plant.model.body_mass)
    assert np.array_equal(render.body_inertia, plant.model.body_inertia)
    # The additions are visual only: no contact, and a light the simulated model lacks.
    assert render.nlight == plant.model.nlight + 1
    assert render.ngeom == plant.model.ngeom + 1
    mark = render.geom('heading_mark')
    assert mark.contype.tolist() == [0] and mark.conaffinity.tolist() == [0]


def _robot_mask(tile):
    """Pixels of the chassis (RGB 0.6 0.6 0.8: blue above red and green; the floor is grey)."""
    r, g, b = tile[..., 0], tile[..., 1], tile[..., 2]
    return (b - r > 0.08) & (b - g > 0.08)


def test_strip_of_a_short_run(tmp_path):
    _needs_mujoco()
    path = tmp_path / 'strip.png'
    run = _simulate(['--engine', 'mujoco', '--duration', '0.2', '--frames', str(path),
                     '--no-progress'])
    if run.returncode == 2 and "needs MuJoCo's offscreen renderer" in run.stderr:
        pytest.skip(f'offscreen rendering unavailable here: {run.stderr.strip()}')
    assert run.returncode == 0, run.stderr
    from matplotlib.image import imread
    image = imread(str(path))
    # 8 frames of 320 x 240, 4 a row: 2 rows of 240 by 4 columns of 320.
    assert image.shape[:2] == (480, 1280)
    assert image[..., :3].var() > 0.0
    tiles = [image[r * 240:(r + 1) * 240, c * 320:(c + 1) * 320, :3]
             for r in range(2) for c in range(4)]
    masks = [_robot_mask(tile) for tile in tiles]
    # The robot is in every frame (it is some 90 x 70 pixels).
    assert all(mask.sum() > 1000 for mask in masks), [int(m.sum()) for m in masks]
    first, last = masks[0], masks[-1]
    assert np.any(first != last)
    # It starts at the velocity of circle (26) at t = 0: xi0' = r w cos(0) = 0.4 m/s,
    # eta0' = 0, so it drives along +x, which is to the right for a camera looking along
    # +y. The chassis is 2 L = 0.425 m, some 90 pixels wide here; the 6 cm it makes
    # in 0.2 s (it slows down) are some 13 pixels.
    column_first = np.nonzero(first)[1].mean()
    column_last = np.nonzero(last)[1].mean()
    assert column_last > column_first + 6.0, (column_first, column_last)


def test_frames_without_the_renderer_is_one_line_exit_2(tmp_path):
    _needs_mujoco()
    path = tmp_path / 'strip.png'
    # No PyOpenGL: import OpenGL fails, so mujoco has no EGL context to offer.
    run = _simulate(['--engine', 'mujoco', '--duration', '0.2', '--frames', str(path),
                     '--no-progress'], prelude="sys.modules['OpenGL'] = None")
    assert run.returncode == 2, run.stderr
    assert run.stderr.count('\n') == 1
    assert run.stderr.startswith("simulate: error: --frames needs MuJoCo's offscreen renderer:")
    assert 'PyOpenGL' in run.stderr and 'Traceback' not in run.stderr
    assert run.stdout == '' and not path.exists()


@pytest.mark.parametrize('args, words', [
    (['--frames', 'x.png'], '--engine mujoco'),
    (['--engine', 'mujoco', '--frame-count', '4'], 'only with --frames'),
    (['--engine', 'mujoco', '--frames', 'x.png', '--frame-count', '1'], '2 to 32'),
    (['--engine', 'mujoco', '--frames', 'x.png', '--frame-count', '33'], '2 to 32'),
    (['--monte-carlo', '2', '--frames', 'x.png'], 'not used with --monte-carlo'),
    (['--engine', 'mujoco', '--frames', 'x.nope'], 'cannot write a .nope figure'),
])
def test_frames_usage_errors(args, words, tmp_path, capsys, monkeypatch):
    from omni_sim_plant import simulate_cli
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as caught:
        simulate_cli.main(args + ['--duration', '0.2', '--no-progress'])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and words in err, err
    assert not (tmp_path / 'x.png').exists()

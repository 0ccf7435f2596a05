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

"""matplotlib, imported on first use and only here: the one optional dependency of figures.

Only a run that writes a figure needs matplotlib, and importing it (with pyplot) costs
about half a second here, more than the rest of ``analyze_bag`` or ``simulate`` takes to
start; the nodes never draw. So no module imports matplotlib at its top: a figure is made
through :func:`pyplot` (the Agg backend: no display needed) or :func:`agg_figure` (a
Figure with its own Agg canvas, without pyplot's global state, safe beside threads).

The other optional dependencies have their one place too: MuJoCo
``omni_sim_plant.mujoco_engine.import_mujoco`` (and OpenGL behind its renderer, in
``omni_sim_plant.mujoco_frames``), Dask distributed ``omni_sim_plant.batch_runner``, the
ROS launch packages ``omni_msgs_config.ros.launch_support``.
"""

from __future__ import annotations


def pyplot():
    """Return ``matplotlib.pyplot`` on the Agg backend, importing it on the first call."""
    import matplotlib
    matplotlib.use('Agg')  # before pyplot's first import: no display needed
    import matplotlib.pyplot as plt
    return plt


def agg_figure(**kwargs):
    """Return a ``matplotlib.figure.Figure(**kwargs)`` drawn by its own Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    figure = Figure(**kwargs)
    FigureCanvasAgg(figure)
    return figure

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

"""The ROS shell both sides share: QoS, message conversions, parameters, node main, real time.

Everything here imports rclpy or a message package (or serves only code that does):

* :mod:`.qos`: the QoS profile of every topic of the contract;
* :mod:`.conversions`: the core types of :mod:`omni_msgs_config.samples` encoded as rclpy
  messages (decoding needs no message class: :mod:`omni_msgs_config.decoding`);
* :mod:`.cdr`: the per-period messages as pre-serialized CDR, updated in place;
* :mod:`.parameters`: ROS parameters and descriptors generated from the parameter schema;
* :mod:`.params_files`: the package YAML configs written as ``--params-file`` files;
* :mod:`.node_main`: the ``main`` of every node (help, start-up errors, spin, signals);
* :mod:`.realtime`: SCHED_FIFO priority and locked memory of a node process;
* :mod:`.launch_support`: what the launch files share;
* :mod:`.startup`: the executables' entry (Ctrl-C while importing is one line);
* :mod:`.rclpy_adapter`: every use of rclpy beyond its public API.

The pure contract (topic names, frames, parameters, node settings fields, samples,
decoding, trajectories, references, wheels, numerics, timing) is the rest of
:mod:`omni_msgs_config` and imports none of this (test/test_layers.py checks the import
graph).
"""

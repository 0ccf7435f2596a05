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

"""The contract both sides share, plain Python: no rclpy, no message package.

* :mod:`.contract`: topic and frame names, the controller_state fields;
* :mod:`.params`: the parameter schema and the config (YAML, flat ROS names);
* :mod:`.node_settings`: the settings fields every node shares (executor, real time);
* :mod:`.samples`: odometry samples, commands, verdicts;
* :mod:`.decoding`: messages (rclpy's or rosbags') and raw CDR decoded to the core types;
* :mod:`.references`: the reference trajectories (3); :mod:`.trajectory`: a trajectory from
  timed points (the core form of a MultiDOFJointTrajectory);
* :mod:`.wheels`: the wheel mapping; :mod:`.numerics`: scalar and array operations;
* :mod:`.timing`: the timing section of an offline run.

The ROS shell both sides share (QoS, encoders, ROS parameters, node main, real time,
launch support) is :mod:`omni_msgs_config.ros`.
"""

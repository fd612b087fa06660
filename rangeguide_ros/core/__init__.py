# Copyright 2026 The rangeguide_ros developers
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

"""
Pure guidance core: plain Python and numpy, nothing imports rclpy.

By concern, each layer importing only those before it (test_structure.py):

1. the foundation, here: ``errors``, ``validate`` (argument checks), ``factory``,
   ``kinematics``, ``stamps``, ``tables`` (numeric CSV), ``metrics``;
2. ``estimation/``: the range-rate estimators;
3. ``guidance/``: law, controller, safety rules, the pursuer's decisions;
4. ``world/``: targets, sensor, robot, calibration, simulators;
5. ``analysis/``: theory, sampled band, PCRB, falsification, rates, optimal rate.
"""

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
Analysis of the closed loop: conditions, bands, bounds, searches and rates.

The paper's conditions (``theory``), the sampled loop's band, the posterior
Cramer-Rao bound (``pcrb``), the counterexample search, failure rates and the
optimal rate. The top layer of the core: it may import every other part, none
imports it.
"""

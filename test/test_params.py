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

"""Tests of omni_msgs_config.params: validation, YAML round trip, derived coefficients."""

import dataclasses
import math

import pytest

from omni_msgs_config.params import (Config, ConfigError, flatten, LawSettings, load_config,
                                     model_coefficients, RelayGains, RobotParameters,
                                     save_config, SECTIONS, SimulationSettings, unflatten,
                                     WheelGeometry)


def test_derived_coefficients_match_hand_calculation():
    # Section 4 by hand: n = 14, R = 0.08, L = 0.2125, J0 = 7.07e-6, m0 = 20, Iz = 0.301,
    # muT = 0.38, muF = 0.21, k2 = 0.0364, k3 = 0.0363, Ra = 1.11.
    # m_d = 2 * 196 * 7.07e-6 / 0.0064 = 0.43303750
    # I = 4 * 196 * 7.07e-6 * 0.2125^2 / 0.0064 + 0.301 = 0.0391087 + 0.301 = 0.3401087
    # h = 2*14*0.38/0.08 + 2*196*0.0364*0.0363/(0.0064*1.11) = 133 + 72.91068 = 205.91068
    # c_F = 2*14*0.21/0.08 = 73.5 ; 2 L^2 h = 2 * 0.04515625 * 205.91068 = 18.59631
    # kappa = 14 * 0.0364 / (0.08 * 1.11) = 5.738739 N/V (docs/paper/reading.md: 5.739)
    c = Config().coefficients
    assert c.m_d == pytest.approx(0.4330375, rel=1e-9)
    assert c.mass == pytest.approx(20.4330375, rel=1e-9)
    assert c.inertia == pytest.approx(0.3401087, rel=1e-6)
    assert c.h == pytest.approx(205.91068, rel=1e-6)
    assert c.c_F == pytest.approx(73.5, rel=1e-12)
    assert c.h_rotation == pytest.approx(18.59631, rel=1e-6)
    assert c.kappa == pytest.approx(5.738739, rel=1e-6)


def test_n_wheel_coefficients_scale_with_wheel_count():
    # For N = 3 the factor 2 of the printed m_d, h, c_F becomes N/2 = 1.5 and the 4 of I
    # becomes N = 3 (docs/paper/reading.md): m_d = 0.75 * 0.4330375, h = 0.75 * 205.91068, ...
    robot = RobotParameters(coefficient_model='n_wheel')
    c = model_coefficients(robot, WheelGeometry(count=3))
    assert c.m_d == pytest.approx(0.75 * 0.4330375, rel=1e-9)
    assert c.h == pytest.approx(0.75 * 205.91068, rel=1e-6)
    assert c.c_F == pytest.approx(0.75 * 73.5, rel=1e-12)
    assert c.inertia == pytest.approx(0.75 * 0.0391087 + 0.301, rel=1e-6)
    assert c.h_rotation == pytest.approx(2 * 0.2125 ** 2 * c.h, rel=1e-12)
    # With four wheels the derived factors are the printed ones.
    four = model_coefficients(robot, WheelGeometry(count=4))
    printed = Config().coefficients
    assert four.m_d == pytest.approx(printed.m_d) and four.inertia == pytest.approx(
        printed.inertia) and four.h == pytest.approx(printed.h)


def test_shipped_default_config_equals_dataclass_defaults(repo_root):
    loaded = load_config(repo_root / 'config' / 'default.yaml')
    for key in SECTIONS:
        assert getattr(loaded, key) == getattr(Config(), key), key


def test_shipped_paper_configs_differ_only_in_gains(repo_root):
    volt = load_config(repo_root / 'config' / 'paper_volt.yaml')
    newton = load_config(repo_root / 'config' / 'paper_newton.yaml')
    assert volt.gains == RelayGains(v=1.0, sigma_unit='volt')
    assert newton.gains == RelayGains(v=1.0, sigma_unit='newton')
    for key in SECTIONS:
        if key != 'gains':
            assert getattr(volt, key) == getattr(Config(), key)
            assert getattr(newton, key) == getattr(Config(), key)


def test_yaml_round_trip(tmp_path):
    config = Config(name='x').replace(gains={'v': 1.2, 'sigma': [1, 2, 3]},
                                      plant={'delta_mass': -2.5})
    path = tmp_path / 'c.yaml'
    save_config(config, path)
    assert load_config(path) == config


@pytest.mark.parametrize('section, values, words', [
    ('robot', {'base_mass': 0.0}, ['robot.base_mass', '> 0']),
    ('robot', {'base_mass': -3}, ['robot.base_mass', '> 0']),
    ('gains', {'mu_translation': 0}, ['gains.mu_translation', '> 0']),
    ('gains', {'v': float('nan')}, ['gains.v', 'finite']),
    ('gains', {'sigma': [1, 2]}, ['gains.sigma', '3 values']),
    ('gains', {'sigma': [1, -2, 3]}, ['gains.sigma[1]', '> 0']),
    ('gains', {'sigma_unit': 'ampere'}, ['gains.sigma_unit', 'newton, volt']),
    ('simulation', {'control_rate': 0}, ['simulation.control_rate', '> 0']),
    ('simulation', {'control_rate': 'fast'}, ['simulation.control_rate', 'number']),
    ('wheels', {'count': 2}, ['wheels.count', '>= 3']),
    ('wheels', {'count': 3.5}, ['wheels.count', 'integer']),
    ('robot', {'coefficient_model': 'magic'}, ['robot.coefficient_model']),
])
def test_invalid_values_name_the_field_and_rule(section, values, words):
    with pytest.raises(ConfigError) as error:
        Config().replace(**{section: values})
    for word in words:
        assert word in str(error.value)


def test_mass_bound_must_stay_below_mass():
    # m = 20.433 kg: dm0 = 20.5 breaks dm0 < m (Section 2).
    with pytest.raises(ConfigError, match='delta_mass_bound.*< m'):
        Config().replace(uncertainty={'delta_mass_bound': 20.5})
    with pytest.raises(ConfigError, match='delta_inertia_bound'):
        Config().replace(uncertainty={'delta_inertia_bound': 0.35})


def test_unknown_keys_and_sections_are_refused(tmp_path):
    with pytest.raises(ConfigError, match='gains: unknown key.*sigma4'):
        Config.from_mapping({'gains': {'sigma4': 1.0}})
    with pytest.raises(ConfigError, match='unknown section.*gain'):
        Config.from_mapping({'gain': {}})
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gains: [1, 2\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_config(bad)
    with pytest.raises(ConfigError, match='cannot read config'):
        load_config(tmp_path / 'missing.yaml')


def test_an_old_config_with_law_control_rate_is_one_line_naming_the_rates(tmp_path):
    # law.control_rate is gone: the law runs at its runner's rate.
    old = tmp_path / 'old.yaml'
    old.write_text('law:\n  name: super_twisting\n  control_rate: 500.0\n')
    with pytest.raises(ConfigError) as error:
        load_config(old)
    message = str(error.value)
    assert '\n' not in message and 'old.yaml: law.control_rate: removed' in message
    assert "controller node's control_rate" in message and 'simulation.control_rate' in message
    assert 'control_rate' not in {f.name for f in dataclasses.fields(LawSettings)}
    # simulation.control_rate stays, as the offline runs' rate only.
    description = dataclasses.fields(SimulationSettings)[0].metadata['description']
    assert 'offline runs only' in description


def test_flatten_names_every_parameter_once():
    flat = flatten(Config())
    assert flat['gains.v'] == 1.05
    assert flat['reference.yaw_rate'] == pytest.approx(math.pi / 6)
    assert unflatten(flat)['simulation'] == SimulationSettings().to_mapping()


def test_repeated_names_are_refused_naming_the_parameter():
    # wheel_names ['a', 'a', 'b'] was accepted: the plant then rejected every command as
    # unknown_joint (two efforts for 'a') and the controller published a JointState no
    # driver can map, with no word at start.
    from omni_relay_controller.controller_settings import ControllerSettings
    from omni_sim_plant.plant_node import PlantSettings
    for settings in (ControllerSettings, PlantSettings):
        with pytest.raises(ConfigError, match=r"wheel_names: expected distinct names, got "
                                              r"\['a', 'a', 'b'\]"):
            settings.from_mapping({'wheel_names': ['a', 'a', 'b']})
        assert settings.from_mapping({'wheel_names': ['a', 'b', 'c']}).wheel_names == \
            ('a', 'b', 'c')

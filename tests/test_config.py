"""Config loading: every shipped file loads, and every bad value fails naming key, value and file."""

from pathlib import Path

import pytest

from marl_uav.config import ConfigError, EnvConfig, fields_markdown, load_env_config, read_sections, resolve_env_config
from marl_uav.envs import UAVNetworkEnv

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def write(tmp_path: Path, text: str, name: str = "exp.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_paper_yaml_is_exactly_the_default_config():
    assert load_env_config(CONFIGS / "paper.yaml") == EnvConfig()


def test_paper_yaml_names_every_field():
    text = (CONFIGS / "paper.yaml").read_text()
    missing = [f for f in EnvConfig.__dataclass_fields__ if f"  {f}:" not in text]
    assert missing == []


@pytest.mark.parametrize(
    "name, checks",
    [
        ("paper_static.yaml", {"mobile_devices": 0, "num_uavs": 1}),
        ("sodr.yaml", {"weights": (100.0, 100.0, 1.0, 1.0), "mobile_devices": 30}),
        ("soec.yaml", {"weights": (1.0, 100.0, 100.0, 1.0)}),
        ("multi_uav.yaml", {"num_uavs": 3}),
        ("multi_uav_static.yaml", {"num_uavs": 3, "mobile_devices": 0}),
    ],
)
def test_presets_extend_the_paper(name, checks):
    config = load_env_config(CONFIGS / name)
    for key, value in checks.items():
        assert getattr(config, key) == value


@pytest.mark.parametrize("path", sorted([*CONFIGS.glob("*.yaml"), *(CONFIGS / "learners").glob("*.yaml")]),
                         ids=lambda p: p.relative_to(CONFIGS).as_posix())
def test_every_committed_config_loads_as_an_experiment(path):
    from marl_uav.experiment import load_experiment
    from marl_uav.experiment.choice_train import load_choice_experiment

    if read_sections(path)["choices"]:  # the choice learner's (configs/association*.yaml)
        load_choice_experiment(path)
        with pytest.raises(ConfigError, match="choices"):
            load_experiment(path)
    else:
        load_experiment(path)  # each section validated, every extends: found


def test_yaml_reads_exponent_floats(tmp_path):
    path = write(tmp_path, "env:\n  bandwidth_hz: 2e6\n  noise_power_w: 1e-13\n")
    config = load_env_config(path)
    assert config.bandwidth_hz == 2e6 and config.noise_power_w == 1e-13


def test_extends_resolves_relative_to_the_file(tmp_path):
    write(tmp_path, "env:\n  num_devices: 40\n", "base.yaml")
    path = write(tmp_path, "extends: base.yaml\nenv:\n  num_uavs: 2\n")
    config = load_env_config(path)
    assert (config.num_devices, config.num_uavs) == (40, 2)


def test_extends_a_list_merges_each_file_on_top_of_the_ones_before(tmp_path):
    from marl_uav.config import read_sections

    write(tmp_path, "env:\n  num_devices: 40\n  num_uavs: 3\nalgo:\n  gamma: 0.95\n", "env.yaml")
    write(tmp_path, "algo:\n  gamma: 0.99\n  batch_size: 256\n", "learner.yaml")
    path = write(tmp_path, "extends: [env.yaml, learner.yaml]\nenv:\n  num_uavs: 2\n")
    sections = read_sections(path)
    assert sections["env"] == {"num_devices": 40, "num_uavs": 2}
    assert sections["algo"] == {"gamma": 0.99, "batch_size": 256}
    with pytest.raises(ConfigError, match="a file path or a list of them"):
        read_sections(write(tmp_path, "extends: [env.yaml, 3]\n", "bad.yaml"))


@pytest.mark.parametrize(
    "body, key, value",
    [
        ("num_uavs: 0", "num_uavs", "0"),
        ("num_uavs: three", "num_uavs", "'three'"),
        ("num_uavs: 1.5", "num_uavs", "1.5"),
        ("dc_radius_m: 0", "dc_radius_m", "0.0"),
        ("eh_radius_m: -3", "eh_radius_m", "-3.0"),
        ("weights: [1, 2, 3]", "weights", "[1, 2, 3]"),
        ("weights: [1, 2, 3, x]", "weights", "'x'"),
        ("weights: 5", "weights", "5"),
        ("arrival_rates_pps: [4, -8]", "arrival_rates_pps", "(4.0, -8.0)"),
        ("mobile_devices: 101", "mobile_devices", "101"),
        ("area_width_m: 250", "start_box_m", "(100.0, 300.0)"),
        ("num_uavs: 101", "num_uavs", "101"),
        ("layout: random", "layout", "'random'"),
        ("include_hover_energy: 1", "include_hover_energy", "1"),
        ("bandwidth_hz: .nan", "bandwidth_hz", "nan"),
        ("nlos_attenuation: 1.5", "nlos_attenuation", "1.5"),
    ],
)
def test_bad_values_name_the_key_the_value_and_the_file(tmp_path, body, key, value):
    path = write(tmp_path, f"env:\n  {body}\n")
    with pytest.raises(ConfigError) as err:
        load_env_config(path)
    message = str(err.value)
    assert str(path) in message and key in message and value in message


def test_an_unknown_key_is_named(tmp_path):
    path = write(tmp_path, "env:\n  num_uav: 2\n")
    with pytest.raises(ConfigError, match=r"env\.num_uav") as err:
        load_env_config(path)
    assert str(path) in str(err.value)


def test_an_unknown_section_is_named(tmp_path):
    with pytest.raises(ConfigError, match="envv"):
        load_env_config(write(tmp_path, "envv:\n  num_uavs: 2\n"))


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="not found.*nope.yaml"):
        load_env_config(tmp_path / "nope.yaml")


def test_an_extends_cycle_is_an_error(tmp_path):
    write(tmp_path, "extends: b.yaml\n", "a.yaml")
    write(tmp_path, "extends: a.yaml\n", "b.yaml")
    with pytest.raises(ConfigError, match="cycle"):
        load_env_config(tmp_path / "a.yaml")


def test_env_overrides_are_validated_and_named():
    assert UAVNetworkEnv(num_uavs=3).config.num_uavs == 3
    with pytest.raises(ConfigError, match="num_drones"):
        UAVNetworkEnv(num_drones=3)
    with pytest.raises(ConfigError, match="num_uavs = 0"):
        UAVNetworkEnv(EnvConfig(), num_uavs=0)


def test_config_accepts_a_mapping_a_path_and_an_object():
    assert resolve_env_config({"num_devices": 50}).num_devices == 50
    assert resolve_env_config(str(CONFIGS / "multi_uav.yaml")).num_uavs == 3
    assert resolve_env_config(EnvConfig(num_uavs=2), num_devices=40).num_devices == 40
    with pytest.raises(TypeError):
        resolve_env_config(42)


def test_configs_are_frozen():
    with pytest.raises(AttributeError):
        EnvConfig().num_uavs = 2


@pytest.mark.parametrize("section", ["env", "moves", "algo", "train"])
def test_docs_config_tables_are_up_to_date(section):
    from marl_uav.experiment.experiment import SECTION_TYPES

    cls = SECTION_TYPES[section]
    docs = (CONFIGS.parent / "docs" / "config.md").read_text()
    assert fields_markdown(cls) in docs, f"regenerate the {section} table of docs/config.md with fields_markdown"


def test_an_empty_file_is_refused_instead_of_training_on_the_defaults(tmp_path):
    from marl_uav.experiment import load_experiment

    path = write(tmp_path, "# nothing but a comment\n")
    with pytest.raises(ConfigError, match=r"exp.yaml: is empty.*env: \{\}"):
        load_experiment(path)
    assert load_env_config(write(tmp_path, "env: {}\n", "defaults.yaml")) == EnvConfig()  # the defaults, said so


def test_a_missing_extends_file_names_the_file_that_extends_it(tmp_path):
    path = write(tmp_path, "extends: nope.yaml\n")
    with pytest.raises(ConfigError, match=r"not found: .*nope.yaml \(extended by .*exp.yaml\)"):
        load_env_config(path)


def test_a_preset_loads_by_name_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_env_config("multi_uav") == resolve_env_config("multi_uav.yaml") == \
        load_env_config(CONFIGS / "multi_uav.yaml")
    with pytest.raises(ConfigError, match="'multi_uv' not found: neither a file nor a preset.*multi_uav_static"):
        resolve_env_config("multi_uv")


def test_a_config_written_before_the_moves_were_the_envs_loads_into_the_same_experiment(tmp_path):
    from marl_uav.envs import MovesConfig
    from marl_uav.experiment import load_experiment

    # An old run directory's config.yaml: the moves were algo fields, the target frame a yaw encoding.
    old = write(tmp_path, "algo:\n  yaw_encoding: target\n  fit_slots: true\n  stay_in_area: true\n"
                          "  heading_limit_deg: 0\n  gamma: 0.95\n", "old.yaml")
    experiment = load_experiment(old)
    assert experiment.moves == MovesConfig(frame="target", heading_limit_deg=0.0, fit_slots=True, stay_in_area=True)
    assert experiment.algo.yaw_encoding == "vector" and experiment.algo.gamma == 0.95
    new = write(tmp_path, "moves:\n  frame: target\n  heading_limit_deg: 0\n  fit_slots: true\n  stay_in_area: true\n"
                          "algo:\n  yaw_encoding: vector\n  gamma: 0.95\n", "new.yaml")
    assert load_experiment(new) == experiment
    with pytest.raises(ConfigError, match=r"'fit_slots' is not a field of algo; did you mean moves.fit_slots"):
        load_experiment(new, ["algo.fit_slots=false"])

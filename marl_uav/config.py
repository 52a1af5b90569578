"""Typed, validated configuration: the environment here, and the machinery the other layers reuse.

Every physical and reward parameter of SPEC sections 1-3 is one field of the frozen dataclass
:class:`EnvConfig`, with its unit in its name and a one-line description in its metadata. The
defaults are the paper's values, so ``EnvConfig()`` is the paper's system. The learner's
``DDPGConfig`` and the trainer's ``TrainConfig`` are built the same way (:class:`Validated`,
:func:`param`).

YAML files (``configs/*.yaml``) hold up to three sections, ``env``, ``algo`` and ``train``, and may
start from another file with ``extends: other.yaml`` (a path relative to the file), or from several
merged in order, ``extends: [paper_static.yaml, learners/preset.yaml]`` (a learner preset on an env). Loading
validates once: an unknown key, a wrong type or an impossible value raises :class:`ConfigError`,
which names the key, the value and the file.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, Self

import yaml

Layout = Literal["fixed", "per_episode"]
ArrivalCheck = Literal["endpoint", "segment"]
Interference = Literal["none", "co_channel"]
Flight = Literal["2d", "3d"]
Association = Literal["priority", "nearest", "learned"]
ChannelChoice = Literal["fixed", "learned"]
DeviceLayout = Literal["uniform", "clustered"]
HoverRelease = Literal["slot", "exact"]
Objective = Literal["paper", "data"]
Recharge = Literal["charge", "swap"]


class ConfigError(ValueError):
    """A configuration value that cannot be used; the message names key, value and source.

    ``field`` is the name of the field at fault, when one is (so that a caller can name where that
    field's value came from: a file, or a ``--set`` on the command line).
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


def param(default: Any, unit: str, doc: str) -> Any:
    """A config field with its unit and a one-line description (shown in docs and errors)."""
    return field(default=default, metadata={"unit": unit, "doc": doc})


class Validated:
    """Mixin for frozen config dataclasses: type-checks every field on construction, then applies
    the class's ``_rules()``. Construction is the one place a config is validated."""

    def __post_init__(self) -> None:
        hints = _hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            object.__setattr__(self, f.name, _coerce(f.name, getattr(self, f.name), hints[f.name]))
        for name, ok, rule in self._rules():
            if not ok:
                raise ConfigError(f"{name} = {getattr(self, name)!r}: {rule}", name)

    def _rules(self) -> list[tuple[str, bool, str]]:
        return []

    def replace(self, **overrides: Any) -> Self:
        """A copy with ``overrides`` applied and validated; unknown names are a ConfigError."""
        _reject_unknown(type(self), overrides, "overrides")
        return dataclasses.replace(self, **overrides)  # type: ignore[type-var]


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


@functools.cache
def field_names(cls: type) -> frozenset[str]:
    """The field names of the config dataclass ``cls``."""
    return frozenset(f.name for f in dataclasses.fields(cls))


def _reject_unknown(cls: type, values: Mapping[str, Any], source: str, section: str = "") -> None:
    unknown = sorted(set(values) - field_names(cls))
    if unknown:
        prefix = f"{section}." if section else ""
        raise ConfigError(f"{source}: unknown key(s) {', '.join(prefix + str(k) for k in unknown)} of "
                          f"{cls.__name__}; see docs/config.md")


def from_mapping(cls: type, values: Mapping[str, Any], source: str, section: str = "",
                 origins: Mapping[str, str] | None = None):
    """Validate a mapping of field names into the config dataclass ``cls``.

    Errors name ``source`` (a file) and, for unknown keys, the YAML ``section`` they sit in; a bad
    value of a field in ``origins`` names that origin instead (e.g. ``--set num_devices=0``).
    """
    _reject_unknown(cls, values, source, section)
    try:
        return cls(**values)
    except ConfigError as exc:
        origin = (origins or {}).get(exc.field, source)
        raise ConfigError(f"{origin}: {exc}", exc.field) from None


@dataclass(frozen=True)
class EnvConfig(Validated):
    """Parameters of the N-UAV network. Defaults are the thesis' (SPEC section 1)."""

    # --- UAVs and mission -------------------------------------------------------------------
    num_uavs: int = param(1, "", "number of UAVs N (1 = the paper's system)")
    area_width_m: float = param(400.0, "m", "area width X")
    area_height_m: float = param(400.0, "m", "area height Y")
    altitude_m: float = param(10.0, "m", "flight altitude H of every UAV (in 3-D: the altitude each starts at)")
    max_speed_mps: float = param(20.0, "m/s", "maximum speed V_max")
    slot_s: float = param(1.0, "s", "decision slot dt")
    mission_s: float = param(600.0, "s", "mission length T; the episode is truncated once t >= T")
    max_cycles: int | None = param(
        None, "steps", "also truncate after this many steps (PettingZoo's max_cycles); null: T alone"
    )
    start_box_m: tuple[float, float] = param(
        (100.0, 300.0), "m", "UAVs start uniformly in [lo, hi) x [lo, hi)"
    )
    # --- devices ----------------------------------------------------------------------------
    num_devices: int = param(100, "", "number of IoT devices J")
    device_margin_m: float = param(10.0, "m", "devices lie uniformly in [m, X-m) x [m, Y-m)")
    layout: Layout = param(
        "fixed", "", "'fixed': the same device map every episode (from layout_seed); "
        "'per_episode': a new map from each reset's seed"
    )
    layout_seed: int = param(0, "", "seed of the device map when layout is 'fixed'")
    device_layout: DeviceLayout = param(
        "uniform", "", "'uniform': devices uniform in the area (paper); 'clustered': around a few hotspots"
    )
    clusters: int = param(4, "", "number of hotspots of the clustered layout")
    cluster_spread_m: float = param(20.0, "m", "standard deviation of a device's offset from its hotspot")
    arrival_rates_pps: tuple[float, ...] = param(
        (4.0, 8.0, 15.0, 20.0), "packets/s", "Poisson rate classes lambda; each device draws one"
    )
    buffer_capacity_packets: float = param(5000.0, "packets", "buffer capacity L_max")
    initial_buffer_max_packets: int = param(500, "packets", "L_j(0) is a uniform integer in [0, this)")
    full_buffer_bits: float = param(10e6, "bit", "data size Q of a full buffer")
    mobile_devices: int = param(30, "", "size of the fixed subset of devices that move (0 = static)")
    mobility_interval_s: float = param(10.0, "s", "mobile devices step every this many seconds")
    mobility_step_x_m: float = param(4.0, "m", "a step is uniform in [-sx, sx] along x")
    mobility_step_y_m: float = param(8.0, "m", "a step is uniform in [-sy, sy] along y")
    # --- coverage ---------------------------------------------------------------------------
    dc_radius_m: float = param(10.0, "m", "horizontal radius D_dc of data collection")
    eh_radius_m: float = param(30.0, "m", "horizontal radius D_eh of energy transfer")
    # --- radio (eqs 3.5-3.8, 3.12) ----------------------------------------------------------
    bandwidth_hz: float = param(1e6, "Hz", "uplink bandwidth W")
    uplink_power_w: float = param(1e-5, "W", "device transmit power P_u (-20 dBm)")
    downlink_power_w: float = param(10.0, "W", "UAV power-transfer transmit power P_d (40 dBm)")
    noise_power_w: float = param(1e-12, "W", "noise power sigma^2 at the UAV (-90 dBm)")
    ref_gain: float = param(1e-3, "", "channel power gain gamma0 at 1 m (-30 dB)")
    path_loss_exponent: float = param(2.3, "", "path-loss exponent alpha")
    nlos_attenuation: float = param(0.2, "", "extra NLoS attenuation mu, in [0, 1]")
    los_a: float = param(10.0, "", "LoS-probability constant a")
    los_b: float = param(0.6, "1/deg", "LoS-probability constant b")
    # --- non-linear energy harvesting (eq 3.9) ----------------------------------------------
    eh_max_power_w: float = param(9.079e-6, "W", "maximum harvested DC power M")
    eh_steepness_per_w: float = param(47083.0, "1/W", "logistic steepness c")
    eh_offset_w: float = param(2.9e-6, "W", "logistic offset d")
    # --- rotary-wing propulsion (eq 3.4, Zeng et al. 2019) ----------------------------------
    blade_power_w: float = param(79.86, "W", "blade profile power in hover P0")
    induced_power_w: float = param(88.63, "W", "induced power in hover Pi")
    tip_speed_mps: float = param(120.0, "m/s", "rotor blade tip speed U_tip")
    induced_velocity_mps: float = param(4.03, "m/s", "mean rotor induced velocity in hover v0")
    fuselage_drag_ratio: float = param(0.6, "", "fuselage drag ratio d0")
    air_density_kgpm3: float = param(1.225, "kg/m^3", "air density rho")
    rotor_solidity: float = param(0.05, "", "rotor solidity s")
    rotor_area_m2: float = param(0.503, "m^2", "rotor disc area A")
    # --- reward (SPEC section 2) ------------------------------------------------------------
    weights: tuple[float, float, float, float] = param(
        (100.0, 100.0, 5.0, 1.0), "", "[w_dc, w_eh, w_ec, w_aux] of the scalar reward w . r"
    )
    include_hover_energy: bool = param(False, "", "charge hover energy in r_ec (metrics always count it)")
    team_reward: bool = param(False, "", "give every UAV the sum of the UAVs' reward vectors (-5 N_d once)")
    aux_distance_coef: float = param(100.0, "", "r_aux -= coef (|dx/X| + |dy/Y|)")
    aux_rejected_coef: float = param(10.0, "", "r_aux -= coef N_f")
    aux_overflow_coef: float = param(5.0, "", "r_aux -= coef N_d")
    aux_hover_bonus: float = param(500.0, "", "r_aux += bonus on a step where a hover starts")
    aux_collision_coef: float = param(100.0, "", "r_aux -= coef per near collision of a UAV that acted (N > 1)")
    objective: Objective = param(
        "paper", "", "'paper': the thesis' reward [r_dc, r_eh, r_ec, r_aux]; 'data': each step's [Mbit uploaded, "
        "uJ harvested, -kJ spent, -near collisions], scored with data_weights"
    )
    data_weights: tuple[float, float, float, float] = param(
        (1.0, 0.01, 1.0, 1.0), "Mbit per unit", "objective 'data': weights of [Mbit, uJ, kJ, near collision] in its "
        "w . r: the data, less 1 Mbit a kJ spent and a near collision, plus 0.01 Mbit a uJ harvested"
    )
    # --- N UAVs (SPEC section 3) ------------------------------------------------------------
    arrival_check: ArrivalCheck = param(
        "endpoint", "", "'endpoint': hover if the slot ends within D_dc (paper); "
        "'segment': also if the slot's path passes within D_dc"
    )
    interference: Interference = param(
        "none", "", "'none': orthogonal uplinks; 'co_channel': SINR over concurrent uplinks"
    )
    safety_distance_m: float = param(5.0, "m", "UAVs closer than this (3-D distance) after a slot nearly collide")
    hover_release: HoverRelease = param(
        "slot", "", "'slot': a UAV whose upload ends mid-slot idles to the slot's end; 'exact': its next "
        "move starts when the upload ends (the same at N = 1)"
    )
    # --- future-work options (thesis Conclusion; docs/model.md) ---------------------------
    flight: Flight = param("2d", "", "'2d': fixed altitude (paper); '3d': the action also sets a climb rate")
    max_climb_mps: float = param(5.0, "m/s", "3-D: climb rate = action * this, up or down")
    altitude_min_m: float = param(10.0, "m", "3-D: lowest altitude; a climb past it is clipped")
    altitude_max_m: float = param(100.0, "m", "3-D: highest altitude; a climb past it is clipped")
    weight_n: float = param(20.0, "N", "3-D: UAV weight W (Zeng et al. 2019); climbing costs W times the climb rate")
    association: Association = param(
        "priority", "", "target rule: 'priority' (paper), 'nearest' unserved device (a tour), or 'learned' from scores"
    )
    candidates_k: int = param(8, "", "'learned' association: each UAV observes and scores its K nearest devices")
    num_channels: int = param(1, "", "orthogonal uplink channels C, each of bandwidth W")
    channel_choice: ChannelChoice = param(
        "fixed", "", "'fixed': UAV i uses channel i mod C; 'learned': the action scores the C channels"
    )

    # --- batteries, bases and the age of data (docs/model.md, "Persistent missions") ---------------
    battery_j: float | None = param(
        None, "J", "each UAV's battery, drawn by its flight, hover and climb energy; a UAV that empties it while not "
        "landed on a base is lost; null: unlimited (the paper's)"
    )
    bases_m: tuple[tuple[float, float], ...] = param(
        (), "m", "the charging bases' (x, y); empty: num_bases bases at the centres of a near-square grid of the area"
    )
    num_bases: int = param(1, "", "with bases_m empty: this many bases, laid out on the area's grid")
    base_radius_m: float = param(
        5.0, "m", "a UAV lands on a base when it ends a slot at speed 0 within this horizontal distance of it"
    )
    recharge: Recharge = param(
        "charge", "", "a landed UAV 'charge's its battery full at charge_power_w, or 'swap's in a full one in swap_s"
    )
    charge_power_w: float = param(1000.0, "W", "'charge': the power a base charges a landed UAV's battery at")
    swap_s: float = param(60.0, "s", "'swap': how long a battery swap keeps a landed UAV busy")
    lost_uav_penalty: float = param(
        1000.0, "", "with batteries: taken from r[3] of a UAV on the step it is lost (r_aux under 'paper', Mbit "
        "under 'data'); with team_reward the team pays it"
    )
    ages: bool = param(
        False, "", "track each device's age of information (since its last completed upload) and the age of the "
        "oldest packet in its buffer: the metrics' ages and the age price"
    )
    age_price: float = param(
        0.0, "Mbit/s^2", "objective 'data' with ages: r[3] also pays -this x the devices' mean age of information "
        "(s) x the step's seconds, shared equally by the UAVs (0: no price)"
    )

    def _rules(self) -> list[tuple[str, bool, str]]:
        positive = [
            "area_width_m", "area_height_m", "altitude_m", "max_speed_mps", "slot_s", "mission_s",
            "buffer_capacity_packets", "full_buffer_bits", "mobility_interval_s", "dc_radius_m",
            "eh_radius_m", "bandwidth_hz", "uplink_power_w", "downlink_power_w", "noise_power_w",
            "ref_gain", "path_loss_exponent", "los_a", "los_b", "eh_max_power_w",
            "eh_steepness_per_w", "eh_offset_w", "blade_power_w", "induced_power_w",
            "tip_speed_mps", "induced_velocity_mps", "fuselage_drag_ratio", "air_density_kgpm3",
            "rotor_solidity", "rotor_area_m2", "cluster_spread_m", "max_climb_mps", "altitude_min_m",
            "altitude_max_m", "weight_n", "base_radius_m", "charge_power_w", "swap_s",
        ]
        non_negative = [
            "mobility_step_x_m", "mobility_step_y_m", "device_margin_m", "aux_distance_coef",
            "aux_rejected_coef", "aux_overflow_coef", "aux_hover_bonus", "aux_collision_coef",
            "safety_distance_m", "initial_buffer_max_packets", "mobile_devices", "lost_uav_penalty",
        ]
        lo, hi = self.start_box_m
        rules = [(n, getattr(self, n) > 0, "must be > 0") for n in positive]
        rules += [(n, getattr(self, n) >= 0, "must be >= 0") for n in non_negative]
        rules += [
            ("num_uavs", self.num_uavs >= 1, "must be >= 1"),
            ("max_cycles", self.max_cycles is None or self.max_cycles >= 1, "must be >= 1, or null for no limit"),
            ("num_devices", self.num_devices >= 1, "must be >= 1"),
            ("num_uavs", self.num_uavs <= self.num_devices,
             f"must be <= num_devices ({self.num_devices}): targets are exclusive"),
            ("mobile_devices", self.mobile_devices <= self.num_devices,
             f"must be <= num_devices ({self.num_devices})"),
            ("arrival_rates_pps", len(self.arrival_rates_pps) >= 1
             and all(r >= 0 for r in self.arrival_rates_pps), "must be one or more rates >= 0"),
            ("initial_buffer_max_packets", self.initial_buffer_max_packets <= self.buffer_capacity_packets,
             f"must be <= buffer_capacity_packets ({self.buffer_capacity_packets})"),
            ("nlos_attenuation", 0.0 <= self.nlos_attenuation <= 1.0, "must be in [0, 1]"),
            ("device_margin_m", 2 * self.device_margin_m < min(self.area_width_m, self.area_height_m),
             "must leave room for devices: 2 * margin < min(area_width_m, area_height_m)"),
            ("start_box_m", 0.0 <= lo < hi, "must be [lo, hi] with 0 <= lo < hi"),
            ("start_box_m", hi <= min(self.area_width_m, self.area_height_m),
             f"the start box does not fit in the {self.area_width_m} x {self.area_height_m} m area"),
            ("clusters", self.clusters >= 1, "must be >= 1"),
            ("altitude_max_m", self.altitude_min_m <= self.altitude_max_m,
             f"must be >= altitude_min_m ({self.altitude_min_m}): the altitude bounds are reversed"),
            ("altitude_m", self.flight == "2d" or self.altitude_min_m <= self.altitude_m <= self.altitude_max_m,
             f"must lie in [altitude_min_m, altitude_max_m] = [{self.altitude_min_m}, {self.altitude_max_m}] "
             "with flight '3d'"),
            ("candidates_k", self.candidates_k >= 1, "must be >= 1"),
            ("candidates_k", self.association != "learned" or self.candidates_k <= self.num_devices,
             f"must be <= num_devices ({self.num_devices}) with association 'learned'"),
            ("num_channels", self.num_channels >= 1, "must be >= 1"),
            ("data_weights", all(w >= 0 for w in self.data_weights), "must be 4 weights >= 0"),
            ("battery_j", self.battery_j is None or self.battery_j > 0, "must be > 0, or null for no battery"),
            ("num_bases", self.num_bases >= 1, "must be >= 1"),
            ("bases_m", all(0 <= x <= self.area_width_m and 0 <= y <= self.area_height_m for x, y in self.bases_m),
             f"every base must lie in the {self.area_width_m} x {self.area_height_m} m area"),
            ("age_price", self.age_price >= 0, "must be >= 0"),
            ("age_price", self.age_price == 0 or (self.ages and self.objective == "data"),
             "must be 0 unless ages is true and objective is 'data' (the price is on the data objective's ages)"),
        ]
        return rules

    def with_reward_weights(self, weights: tuple[float, float, float, float]) -> Self:
        """This config scoring its scalar reward with ``weights``: the objective's own (``weights``, or
        ``data_weights`` under objective 'data')."""
        return self.replace(**{"data_weights" if self.objective == "data" else "weights": tuple(weights)})

    @property
    def batteries(self) -> bool:
        """Whether the UAVs fly on batteries (``battery_j`` set)."""
        return self.battery_j is not None

    @property
    def hover_power_w(self) -> float:
        """P_hov = P(0) in W."""
        return self.blade_power_w + self.induced_power_w

    def channel_kwargs(self) -> dict[str, float]:
        """Keyword arguments of :func:`marl_uav.physics.channel_gain`."""
        return dict(
            altitude_m=self.altitude_m, ref_gain=self.ref_gain, path_loss_exponent=self.path_loss_exponent,
            nlos_attenuation=self.nlos_attenuation, los_a=self.los_a, los_b=self.los_b,
        )

    def rate_kwargs(self) -> dict[str, float]:
        """Keyword arguments of :func:`marl_uav.physics.uplink_rate_bps`."""
        return dict(bandwidth_hz=self.bandwidth_hz, tx_power_w=self.uplink_power_w, noise_power_w=self.noise_power_w)

    def harvest_kwargs(self) -> dict[str, float]:
        """Keyword arguments of :func:`marl_uav.physics.harvested_power_w`."""
        return dict(max_power_w=self.eh_max_power_w, steepness_per_w=self.eh_steepness_per_w, offset_w=self.eh_offset_w)

    def rotor_kwargs(self) -> dict[str, float]:
        """Keyword arguments of :func:`marl_uav.physics.propulsion_power_w`."""
        return dict(
            blade_power_w=self.blade_power_w, induced_power_w=self.induced_power_w,
            tip_speed_mps=self.tip_speed_mps, induced_velocity_mps=self.induced_velocity_mps,
            fuselage_drag_ratio=self.fuselage_drag_ratio, air_density_kgpm3=self.air_density_kgpm3,
            rotor_solidity=self.rotor_solidity, rotor_area_m2=self.rotor_area_m2,
        )

def _coerce(name: str, value: Any, hint: Any) -> Any:
    """Check ``value`` against the field's type hint and return it in canonical form."""
    origin = typing.get_origin(hint)
    if origin is types.UnionType and type(None) in typing.get_args(hint):  # an optional field: None or the type
        if value is None:
            return None
        (inner,) = (t for t in typing.get_args(hint) if t is not type(None))
        return _coerce(name, value, inner)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise ConfigError(f"{name} = {value!r}: must be one of {list(choices)}", name)
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name} = {value!r}: must be a list", name)
        if args[-1] is not Ellipsis and len(value) != len(args):
            raise ConfigError(f"{name} = {value!r}: must be a list of exactly {len(args)} numbers", name)
        elements = args[:1] * len(value) if args[-1] is Ellipsis else args
        return tuple(_coerce(name, v, t) for v, t in zip(value, elements))
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name} = {value!r}: must be true or false", name)
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name} = {value!r}: must be an integer", name)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name} = {value!r}: must be a number", name)
        if not math.isfinite(value):
            raise ConfigError(f"{name} = {value!r}: must be finite", name)
        return float(value)
    raise TypeError(f"no coercion for the type {hint!r} of {name}")  # pragma: no cover


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e6`` as a float (YAML 1.1 wants ``1.0e+6``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\d[\d_]*)?\.?\d*(?:[eE][-+]?\d+)$|^[-+]?\d[\d_]*\.\d*$|^[-+]?\.\d+$"
               r"|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"),
    list("-+0123456789."),
)

#: Sections a YAML file may hold: the env here, the learner and the run in marl_uav.experiment.
SECTIONS = ("env", "moves", "choices", "algo", "train")


def parse_value(text: str) -> Any:
    """A YAML scalar or list as the config files read it (``1e6`` is a number)."""
    return yaml.load(text, Loader=_Loader)


#: The presets: a config given by a bare name (``multi_uav``) is ``CONFIG_DIR / "multi_uav.yaml"``.
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs"


def config_path(config: str | Path) -> Path:
    """The file of ``config``: a path to an existing file, or the name of a preset of :data:`CONFIG_DIR`
    (``multi_uav`` or ``multi_uav.yaml``), so that a preset loads from any working directory."""
    path = Path(config)
    if path.is_file() or len(path.parts) != 1:
        return path
    preset = CONFIG_DIR / (path.name if path.suffix == ".yaml" else f"{path.name}.yaml")
    if preset.is_file():
        return preset
    names = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
    raise ConfigError(f"config {str(config)!r} not found: neither a file nor a preset of {CONFIG_DIR} "
                      f"(presets: {', '.join(names)})")


def read_sections(path: str | Path, seen: tuple[Path, ...] = ()) -> dict[str, dict[str, Any]]:
    """Every section of ``path`` (a file, or a preset's name: :func:`config_path`) as a raw mapping, with the
    file(s) it ``extends`` merged underneath (a list in order: each on top of the ones before it). An empty
    file is refused: it would silently run on the defaults."""
    path = (Path(path) if seen else config_path(path)).resolve()
    if path in seen:
        raise ConfigError(f"{path}: 'extends' makes a cycle through {[str(p) for p in seen]}")
    if not path.is_file():
        extended_by = f" (extended by {seen[-1]})" if seen else ""
        raise ConfigError(f"config file not found: {path}{extended_by}")
    with path.open() as fh:
        try:
            doc = yaml.load(fh, Loader=_Loader)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if doc is None:
        raise ConfigError(f"{path}: is empty; a config holds an 'env', 'moves', 'algo' or 'train' section or 'extends' "
                          "(write 'env: {}' to mean the paper's defaults)")
    if not isinstance(doc, dict):
        raise ConfigError(f"{path}: must hold a mapping with an 'env' section, not {type(doc).__name__}")
    unknown = sorted(set(doc) - {"extends", *SECTIONS})
    if unknown:
        raise ConfigError(f"{path}: unknown top-level key(s) {unknown}; expected 'extends' and {list(SECTIONS)}")
    merged: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    if "extends" in doc:
        bases = doc["extends"]
        if isinstance(bases, str):
            bases = [bases]
        if not isinstance(bases, list) or not bases or not all(isinstance(b, str) for b in bases):
            raise ConfigError(f"{path}: extends = {doc['extends']!r}: must be a file path or a list of them")
        for base in bases:
            sections = read_sections(path.parent / base, (*seen, path))
            merged = {name: {**merged[name], **sections[name]} for name in SECTIONS}
    for name in SECTIONS:
        section = doc.get(name) or {}
        if not isinstance(section, dict):
            raise ConfigError(f"{path}: '{name}' must be a mapping of fields, not {section!r}")
        merged[name] = {**merged[name], **section}
    return merged


def env_config_from_dict(values: Mapping[str, Any], source: str = "<dict>") -> EnvConfig:
    """Validate a mapping of field names into an :class:`EnvConfig`; errors name ``source``."""
    return from_mapping(EnvConfig, values, source, section="env")


def load_env_config(path: str | Path, **overrides: Any) -> EnvConfig:
    """Read and validate the ``env`` section of a YAML file, then apply ``overrides``."""
    values = read_sections(path)["env"]
    values.update(overrides)
    return env_config_from_dict(values, source=str(Path(path)))


def resolve_env_config(config: EnvConfig | Mapping[str, Any] | str | Path | None, **overrides: Any) -> EnvConfig:
    """An :class:`EnvConfig` from a config object, a mapping, a YAML path or None (paper defaults)."""
    if config is None:
        return env_config_from_dict(overrides, source="overrides") if overrides else EnvConfig()
    if isinstance(config, EnvConfig):
        try:
            return config.replace(**overrides) if overrides else config
        except ConfigError as exc:
            raise ConfigError(f"overrides: {exc}") from None
    if isinstance(config, (str, Path)):
        return load_env_config(config, **overrides)
    if isinstance(config, Mapping):
        return env_config_from_dict({**config, **overrides})
    raise TypeError(f"config must be an EnvConfig, a mapping, a path or None, not {type(config).__name__}")


def to_plain(config: Any) -> dict[str, Any]:
    """A config dataclass as a YAML-ready dict (tuples become lists)."""
    return {k: _plain(v) for k, v in dataclasses.asdict(config).items()}


def _plain(value: Any) -> Any:
    return [_plain(v) for v in value] if isinstance(value, tuple) else value


def fields_markdown(cls: type = EnvConfig) -> str:
    """The table of every field of a config dataclass (name, default, unit, meaning) in Markdown."""
    lines = ["| field | default | unit | meaning |", "|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        default = _plain(f.default)
        lines.append(f"| `{f.name}` | `{default}` | {f.metadata['unit']} | {f.metadata['doc']} |")
    return "\n".join(lines) + "\n"

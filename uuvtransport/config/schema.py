"""Scenario files: TOML validated into frozen configuration objects; unknown keys are errors.

Every field carries its unit, default, range and meaning in its dataclass
metadata; `docs/scenario-reference.md` is generated from them
(`python -m uuvtransport.config.schema`), so the reference cannot drift from the
code (a test checks it).

Split by job (issue 24): `fields` (limits, ScenarioError, the field helper), `tables/` (a module per table,
each with its rules), `coerce` (TOML values into them), `loader` (files and overrides
in), `toml` (TOML out) and `reference` (the reference page). This module keeps every name where it
was, for one release and for `python -m uuvtransport.config.schema`.
"""

from __future__ import annotations

from uuvtransport.config.coerce import (  # noqa: F401
    REMOVED_KEYS,
    _bad_char,
    _build,
    _check_range,
    _convert,
    _number,
    _plain,
    _short,
    _typename,
)
from uuvtransport.config.fields import (  # noqa: F401
    COORD_LIMIT_M,
    EXPONENT_MAX,
    EXPONENT_MIN,
    MAX_FILE_BYTES,
    MAX_OBSTACLES,
    SIZE_MAX_M,
    SIZE_MIN_M,
    SPEED_LIMIT_M_S,
    ScenarioError,
    Vec3,
    _f,
)
from uuvtransport.config.loader import (  # noqa: F401
    _INDEXED,
    _check_overrides,
    _duplicate_key,
    apply_overrides,
    check_value,
    load_scenario,
    override,
    parse_scenario,
)
from uuvtransport.config.reference import (  # noqa: F401
    _LIMIT_DOCS,
    _doc_tail,
    reference_markdown,
)
from uuvtransport.config.tables.bodies import (  # noqa: F401  # noqa: F401
    BALLAST_MIN_FRACTION,
    PayloadConfig,
    VehicleConfig,
    _check_ballast,
    trimmed_masses,
)
from uuvtransport.config.tables.cable import (  # noqa: F401  # noqa: F401
    CABLE_DAMPING_TIME_MAX_S,
    CABLE_OMEGA_DT_MAX,
    LINE_ADDED_MASS_COEF,
    LINE_NODE_MASS_MIN_KG,
    LINE_OMEGA_DT_MAX,
    LINE_STIFFNESS_RATIO_MAX,
    CableConfig,
    _check_cable_segments,
    _check_cable_timestep,
    cable_axial_omega,
    cable_line_modes,
)
from uuvtransport.config.tables.controller import (  # noqa: F401
    CONTROLLER_KIND_DEFAULTS,
    CONTROLLER_KINDS,
    CONTROLLER_KINDS_RENAMED,
    ControllerConfig,
    _by_kind,
    _KindFloat,
    _KindStr,
    controller_additions,
)
from uuvtransport.config.tables.events import (  # noqa: F401
    DisturbanceConfig,
    EventConfig,
)
from uuvtransport.config.tables.guidance import (  # noqa: F401
    FormationConfig,
    PlannerConfig,
)
from uuvtransport.config.tables.obstacles import (  # noqa: F401  # noqa: F401
    _DEFAULT_EXPONENTS,
    ObstacleConfig,
    _path_at,
)
from uuvtransport.config.tables.scenario import (  # noqa: F401  # noqa: F401
    Scenario,
    _validate,
)
from uuvtransport.config.tables.sensing import (  # noqa: F401  # noqa: F401
    COMMS_SENDERS,
    CommsConfig,
    DepthConfig,
    DvlConfig,
    HeadingConfig,
    ImuConfig,
    LoadCellConfig,
    NavigationConfig,
    SensorsConfig,
    ThrustersConfig,
    UsblConfig,
    _check_sensing,
    comms_airtime_s,
)
from uuvtransport.config.tables.sim import (  # noqa: F401
    SimConfig,
)
from uuvtransport.config.tables.water import (  # noqa: F401
    WaterConfig,
)
from uuvtransport.config.toml import (  # noqa: F401
    _shown,
    _toml_table,
    scenario_to_toml,
)

__all__ = [
    "ScenarioError",
    "SimConfig",
    "WaterConfig",
    "VehicleConfig",
    "PayloadConfig",
    "CableConfig",
    "FormationConfig",
    "PlannerConfig",
    "ControllerConfig",
    "CONTROLLER_KINDS",
    "CONTROLLER_KINDS_RENAMED",
    "CONTROLLER_KIND_DEFAULTS",
    "controller_additions",
    "DisturbanceConfig",
    "NavigationConfig",
    "SensorsConfig",
    "ImuConfig",
    "HeadingConfig",
    "DepthConfig",
    "DvlConfig",
    "UsblConfig",
    "LoadCellConfig",
    "CommsConfig",
    "ThrustersConfig",
    "ObstacleConfig",
    "EventConfig",
    "Scenario",
    "load_scenario",
    "parse_scenario",
    "apply_overrides",
    "override",
    "scenario_to_toml",
    "reference_markdown",
    "check_value",
    "trimmed_masses",
    "COORD_LIMIT_M",
    "SIZE_MIN_M",
    "SIZE_MAX_M",
    "EXPONENT_MIN",
    "EXPONENT_MAX",
    "SPEED_LIMIT_M_S",
    "MAX_OBSTACLES",
    "MAX_FILE_BYTES",
]


if __name__ == "__main__":
    print(reference_markdown())

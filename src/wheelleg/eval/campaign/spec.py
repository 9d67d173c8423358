"""The randomization spec of a campaign (docs/campaigns.md): what each trial draws.

The ranges of model errors and sensor imperfections are derived from the scenario schema
itself: `perturbation` has a range for each numeric key of a scenario's
`robot.perturbation`, `sensors` one for each numeric key of its `sensors`, in the same
order, with the same names and descriptions. Each end of a range must be a value the
scenario key itself accepts (its type, bounds and checks), so a spec is refused when it
is loaded, not when a trial draws outside what a scenario may hold. Random pushes are
the spec's own (a scenario lists pushes; the spec draws how many, how hard, when and
from where).
"""

from __future__ import annotations

from pathlib import Path
from types import NoneType, UnionType
from typing import Annotated, Any, Union, get_args, get_origin

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    ValidationError,
    create_model,
    field_validator,
)

from wheelleg.scenarios.loader import UniqueKeyLoader, describe_error, yaml_problem
from wheelleg.scenarios.schema import (
    ROBOT_BODIES,
    KeyPathError,
    Perturbation,
    Sensors,
    StrictModel,
    Vec3,
    robot_body,
    show_value,
)


class CampaignError(Exception):
    """A campaign that cannot start; `str()` is one line naming the file or option,
    the key (when there is one) and the problem."""


def _pair(value: Any) -> Any:
    # Without this, a 3-element list is reported as "[2]: unexpected item".
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise KeyPathError((), f"must be a range [min, max], got {show_value(value)}")
    return value


def _ordered(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise KeyPathError((1,), f"must be at least the range's min ({value[0]:g}), "
                                 f"got {value[1]:g}")
    return value


def _ranges(n: int) -> BeforeValidator:
    def check(value: Any) -> Any:
        if not isinstance(value, list | tuple) or len(value) != n:
            raise KeyPathError((), f"must be a list of {n} ranges [[min, max], x{n}], "
                                   f"got {show_value(value)}")
        return value

    return BeforeValidator(check)


def _range(bound: Any) -> Any:
    """A [min, max] range, min <= max, each end of type `bound`."""
    return Annotated[tuple[bound, bound], BeforeValidator(_pair), AfterValidator(_ordered)]


# --- ranges of scenario keys -------------------------------------------------------


def numeric_key(annotation: Any) -> tuple[type, int] | None:
    """(number type, length) of a scenario key that holds numbers: (float, 0) for a
    number, (float, 3) for a 3-vector, (int, 0) for a whole number, optional or not;
    None for any other key (a choice of words, a flag)."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return numeric_key(args[0])
    if origin in (Union, UnionType):
        members = [a for a in args if a is not NoneType]
        return numeric_key(members[0]) if len(members) == 1 else None
    if origin is tuple and args and Ellipsis not in args:
        kinds = {numeric_key(a) for a in args}
        if len(kinds) == 1 and (kind := kinds.pop()) is not None and kind[1] == 0:
            return kind[0], len(args)
        return None
    return (annotation, 0) if annotation in (float, int) else None


def _within_key(model: type[BaseModel], key: str, vector: bool) -> AfterValidator:
    """Each end of the range (for a vector, the vector of the ranges' mins and that of
    their maxes) validated as the scenario key `key` of `model`: its own bounds and
    checks."""

    def check(value: Any) -> Any:
        for end, name in enumerate(("min", "max")):
            try:
                model.model_validate({key: [r[end] for r in value] if vector else value[end]})
            except ValidationError as e:
                error = e.errors()[0]
                _, problem = describe_error(error)
                index = [p for p in error["loc"][1:] if isinstance(p, int)]
                if not vector:
                    raise KeyPathError((end,), problem) from None
                if index:
                    raise KeyPathError((index[0], end), problem) from None
                raise KeyPathError((), f"the ranges' {name} ends: {problem}") from None
        return value

    return AfterValidator(check)


def _key_range(model: type[BaseModel], key: str, kind: type, length: int) -> Any:
    if length == 0:
        return Annotated[_range(kind), _within_key(model, key, vector=False)]
    return Annotated[tuple[(_range(kind),) * length], _ranges(length),
                     _within_key(model, key, vector=True)]


def _ranges_of(model: type[BaseModel], name: str, doc: str) -> type[StrictModel]:
    """A spec model with a range (null: not drawn) for each numeric key of `model`."""
    fields: dict[str, Any] = {}
    for key, info in model.model_fields.items():
        kind = numeric_key(info.annotation)
        if kind is not None:
            fields[key] = (_key_range(model, key, *kind) | None,
                           Field(None, description=info.description))
    return create_model(name, __base__=StrictModel, __doc__=doc, __module__=__name__, **fields)


PerturbationSpec = _ranges_of(
    Perturbation, "PerturbationSpec",
    "Ranges of `robot.perturbation` keys, drawn uniformly; null keeps the scenario's.")
SensorSpec = _ranges_of(
    Sensors, "SensorSpec",
    "Ranges of `sensors` keys, drawn uniformly (whole-number keys: whole numbers, ends "
    "included); null keeps the scenario's.")

# --- pushes and the whole spec -----------------------------------------------------

Range = _range(float)
NonNegativeRange = _range(NonNegativeFloat)
PositiveRange = _range(PositiveFloat)
FractionRange = _range(Annotated[float, Field(ge=0.0, le=1.0)])
CountRange = _range(Annotated[int, Field(ge=0, le=20)])


class PushSpec(StrictModel):
    """Random horizontal pushes, added to the scenario's own."""

    count: CountRange = Field((1, 1), description="Pushes per trial, integer, ends included.")
    force_n: NonNegativeRange = Field(description="Force magnitude [N].")
    duration_s: PositiveRange = Field(description="How long each push lasts [s].")
    t_fraction: FractionRange = Field(
        (0.2, 0.8), description="Start time, as a fraction of the scenario's duration_s [-].")
    azimuth_deg: Range = Field(
        (0.0, 360.0), description="Direction in the ground plane, from world +x, "
                                  "counter-clockwise [deg].")
    body: str = Field("torso", description="Robot body pushed, one of ROBOT_BODIES.")
    point_m: Vec3 = Field((0.0, 0.0, 0.0), description="Point of application, body frame [m].")

    @field_validator("body")
    @classmethod
    def _robot_body(cls, body: str) -> str:
        return robot_body(body, ROBOT_BODIES)


class RandomizationSpec(StrictModel):
    """What each trial of a campaign draws. A key left out is not randomized."""

    perturbation: PerturbationSpec = Field(
        default_factory=PerturbationSpec, description="Model errors (robot.perturbation).")
    sensors: SensorSpec = Field(
        default_factory=SensorSpec, description="Sensor imperfections (sensors).")
    pushes: PushSpec | None = Field(None, description="Random pushes; null: none.")


DEFAULT_SPEC_YAML = """\
perturbation:
  mass_scale: [0.95, 1.05]
  com_offset_m: [[-0.01, 0.01], [-0.01, 0.01], [-0.01, 0.01]]
  link_length_scale: [0.99, 1.01]
  friction_scale: [0.7, 1.3]
  torque_limit_scale: [0.9, 1.0]
sensors:
  latency_ms: [0, 15]
  command_latency_ms: [1, 2]
  gyro_bias_radps: [[-0.00087, 0.00087], [-0.00087, 0.00087], [-0.00087, 0.00087]]
  noise_scale: [1.0, 1.5]
pushes:
  count: [0, 1]
  force_n: [20.0, 50.0]
  duration_s: [0.1, 0.2]
  t_fraction: [0.2, 0.8]
  azimuth_deg: [0.0, 360.0]
  body: torso
  point_m: [0.0, 0.0, 0.0]
"""
"""The spec used without --randomize (docs/campaigns.md shows and explains it)."""


def _validate_spec(data: Any, label: str) -> RandomizationSpec:
    if not isinstance(data, dict):
        raise CampaignError(f"{label}: the top level must be a mapping of keys, "
                            f"got {type(data).__name__}")
    try:
        return RandomizationSpec.model_validate(data)
    except ValidationError as e:
        errors = e.errors()
        key, problem = describe_error(errors[0])
        if len(errors) > 1:
            problem += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
        raise CampaignError(": ".join(" ".join(p.split()) for p in (label, key, problem) if p)
                            ) from None


def default_spec() -> RandomizationSpec:
    """The built-in randomization spec, `DEFAULT_SPEC_YAML`."""
    return _validate_spec(yaml.safe_load(DEFAULT_SPEC_YAML), "default spec")


def load_spec(path: str | Path) -> RandomizationSpec:
    """Reads a randomization spec file; raises CampaignError with a one-line message
    "<file>: <key path>: <problem>"."""
    label = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CampaignError(f"{label}: file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) else str(e)
        raise CampaignError(f"{label}: cannot read file ({reason})") from None
    try:
        data = yaml.load(text, Loader=UniqueKeyLoader)  # a SafeLoader: plain data only
    except yaml.YAMLError as e:
        problem, where = yaml_problem(e)
        raise CampaignError(": ".join(p for p in (label, where, problem) if p)) from None
    return _validate_spec({} if data is None else data, label)

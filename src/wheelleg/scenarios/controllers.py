"""The `controllers:` key of a scenario: each controller's tuning, one mapping per config
object (`control.modes.ControllerConfigs`), its keys derived from the config dataclass
itself, so there is one source for the names, the defaults and the documentation.

Every key is optional (unset keeps the dataclass's default) and validated like every
other key: unknown keys with a did-you-mean, numbers only, whole numbers where the
field is an `int` (at least 1: they count cycles), every float finite and positive,
angles (`_rad`) at most pi. A field that is a config dataclass itself (a controller's
stage, say) is a nested mapping of its own. The cross-field checks are the scenario
schema's.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import sys
import textwrap
from functools import cache
from itertools import pairwise
from math import pi
from typing import Annotated, Any, get_type_hints

from pydantic import BaseModel, Field, create_model

from wheelleg.control.modes import ControllerConfigs

CONFIGS: dict[str, type] = get_type_hints(ControllerConfigs)
"""The config dataclass of each key of `controllers:`."""


@cache
def _hints(cls: type) -> dict[str, Any]:
    """`get_type_hints(cls)`, evaluated once per class: the annotations are fixed, and
    evaluating their strings was most of the cost of a scenario's validation and of
    its supervisor's set-up (a campaign does both for every trial)."""
    return get_type_hints(cls)


@cache
def field_docs(cls: type) -> dict[str, str]:
    """The docstring written under each field of a dataclass, on one line."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    docs = {}
    for node, after in pairwise(body):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and \
                isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant):
            docs[node.target.id] = " ".join(str(after.value.value).split())
    return docs


def tunable_fields(cls: type) -> list[dataclasses.Field]:
    """The fields a scenario may set: all but those marked `metadata={"tunable": False}`
    (derived constants)."""
    return [f for f in dataclasses.fields(cls) if f.metadata.get("tunable", True)]


def keys_model(cls: type, base: type[BaseModel], module: str) -> type[BaseModel]:
    """A pydantic model (on `base`) of the tunable fields of dataclass `cls`, named
    `<cls>Keys` and set as a global of `module` (found there by name: a scenario is
    pickled for the campaign workers), with a nested model for each field that is a
    dataclass."""
    hints = _hints(cls)
    docs = field_docs(cls)
    spec: dict[str, Any] = {}
    for f in tunable_fields(cls):
        kind = hints[f.name]
        if dataclasses.is_dataclass(kind):
            sub = keys_model(kind, base, module)
            spec[f.name] = (sub, Field(default_factory=sub, description=docs[f.name]))
            continue
        if kind is int:
            bound = Field(ge=1)
        elif kind is float:
            bound = Field(gt=0, le=pi) if f.name.endswith("_rad") else Field(gt=0)
        else:
            raise TypeError(f"{cls.__name__}.{f.name}: only int and float fields are tunable")
        spec[f.name] = (Annotated[kind, bound] | None, Field(None, description=docs[f.name]))
    model = create_model(f"{cls.__name__}Keys", __base__=base, __doc__=cls.__doc__,
                         __module__=module, **spec)
    setattr(sys.modules[module], model.__name__, model)
    return model


def config(cls: type, keys: BaseModel) -> Any:
    """The config object `cls` of its validated keys: the defaults with the keys set."""
    hints = _hints(cls)
    values = {}
    for f in tunable_fields(cls):
        value = getattr(keys, f.name)
        if isinstance(value, BaseModel):
            values[f.name] = config(hints[f.name], value)
        elif value is not None:
            values[f.name] = value
    return dataclasses.replace(cls(), **values)


def configs(keys: BaseModel) -> ControllerConfigs:
    """The config objects of a validated `controllers:` mapping: the defaults with the
    keys it sets."""
    return ControllerConfigs(**{name: config(cls, getattr(keys, name))
                                for name, cls in CONFIGS.items()})

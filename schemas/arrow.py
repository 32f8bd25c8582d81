"""Arrow schemas derived from the record models, and lossless conversion both ways.

The schema of a record is read off its pydantic field annotations, so a field added to a model
appears in its logs without a second declaration.
"""

import types
import typing
from enum import Enum
from functools import cache

import pyarrow as pa
from pydantic import BaseModel

from traffic3d.schemas.record import SCHEMA_VERSION

M = typing.TypeVar("M", bound=BaseModel)

_SCALARS: dict[type, pa.DataType] = {
    int: pa.int64(),
    float: pa.float64(),
    str: pa.string(),
    bool: pa.bool_(),
}


def _strip_optional(annotation: object) -> tuple[object, bool]:
    """Return (inner annotation, nullable) for `X | None`, or (annotation, False)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if len(args) != 1:
            raise TypeError(f"only 'X | None' unions map to Arrow, not {annotation}")
        return args[0], True
    return annotation, False


def arrow_type(annotation: object) -> pa.DataType:
    """The Arrow type of one (non-optional) field annotation."""
    annotation = (
        typing.get_args(annotation)[0] if typing.get_origin(annotation) is typing.Annotated else annotation
    )
    if isinstance(annotation, type) and issubclass(annotation, Enum):
        return pa.string()
    if annotation in _SCALARS:
        return _SCALARS[annotation]
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is tuple:
        if len(set(args)) != 1 or Ellipsis in args:
            raise TypeError(f"only fixed-length homogeneous tuples map to Arrow, not {annotation}")
        return pa.list_(arrow_type(args[0]), len(args))
    if origin is list:
        return pa.list_(arrow_type(args[0]))
    if origin is dict:
        return pa.map_(arrow_type(args[0]), arrow_type(args[1]))
    raise TypeError(f"no Arrow type for {annotation}")


@cache
def arrow_schema(model: type[BaseModel]) -> pa.Schema:
    """The Arrow schema of a record model, with the model name and schema version as metadata, and
    each field's description (its meaning and unit) as the field's own `description` metadata,
    so that a log says what its columns are to any Arrow reader. Metadata is no part of a schema's
    equality: logs written before descriptions were added read and append as before."""
    fields = []
    for name, info in model.model_fields.items():
        inner, nullable = _strip_optional(info.annotation)
        described = {"description": info.description} if info.description else None
        fields.append(pa.field(name, arrow_type(inner), nullable=nullable, metadata=described))
    metadata = {"traffic3d.record": model.__name__, "traffic3d.schema_version": str(SCHEMA_VERSION)}
    return pa.schema(fields, metadata=metadata)


@cache
def _struct_type(model: type[BaseModel]) -> pa.StructType:
    return pa.struct(list(arrow_schema(model)))


@cache
def _map_fields(model: type[BaseModel]) -> tuple[str, ...]:
    return tuple(f.name for f in arrow_schema(model) if pa.types.is_map(f.type))


def to_batch(model: type[BaseModel], records: typing.Sequence[BaseModel]) -> pa.RecordBatch:
    """Records of one model to one Arrow record batch.

    A record's `__dict__` holds exactly its fields, already validated; Arrow converts the list
    of them as one struct array in C++, the cheapest path from Python objects to columns.
    """
    array = pa.array([r.__dict__ for r in records], type=_struct_type(model))
    return pa.RecordBatch.from_arrays(array.flatten(), schema=arrow_schema(model))


def from_table(model: type[M], table: pa.Table | pa.RecordBatch) -> list[M]:
    """An Arrow table or batch of one model back to records (validated)."""
    rows = table.to_pylist()
    for name in _map_fields(model):
        for row in rows:
            if row[name] is not None:
                row[name] = dict(row[name])
    return [model.model_validate(row) for row in rows]

"""The field class of each method (``FieldConfig.method``)."""

from __future__ import annotations

from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.single import SingleNetField


def field_class(method: str) -> type:
    """The field class of a representation: :class:`~fbnt_ompl.field.fbnt.TimeField` for ``fbnt``, else
    :class:`~fbnt_ompl.field.single.SingleNetField` (NTFields, P-NTFields)."""
    return TimeField if method == "fbnt" else SingleNetField

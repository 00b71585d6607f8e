"""A small TOML writer for rs3kit's own files (settings, run configurations).

Python reads TOML (``tomllib``) but does not write it. The files rs3kit
writes hold only tables, arrays of tables, strings, booleans, integers,
floats and flat arrays of those, which is all this writer knows; floats are
written with ``repr`` so they read back bit for bit.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["toml_key", "toml_text", "toml_value"]

# Characters a TOML basic string writes escaped.
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r"}


def toml_value(value: object) -> str:
    """One TOML value: a scalar or a flat array of scalars.

    Parameters
    ----------
    value : str, bool, int, float (numpy scalars and arrays too) or a sequence of them
        The value.

    Returns
    -------
    str
        Its TOML text.

    Raises
    ------
    TypeError
        For anything else (``None`` included: TOML has no null).
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        value = float(value)  # numpy floats print as np.float64(...) otherwise
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return (
            '"'
            + "".join(_ESCAPES.get(c, c if c.isprintable() else f"\\u{ord(c):04x}") for c in value)
            + '"'
        )
    if isinstance(value, Sequence):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    message = f"cannot write {type(value).__name__} {value!r} as TOML"
    raise TypeError(message)


def toml_key(key: str) -> str:
    """A key: bare where TOML allows it, else quoted.

    Parameters
    ----------
    key : str
        The key.

    Returns
    -------
    str
        Its TOML text.
    """
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else toml_value(key)


def _is_table_array(value: object) -> bool:
    return (
        isinstance(value, Sequence)
        and not isinstance(value, str)
        and bool(value)
        and all(isinstance(item, Mapping) for item in value)
    )


def _table(data: Mapping[str, object], path: str, lines: list[str]) -> None:
    """Append a table's plain keys, then its sub-tables and arrays of tables."""
    for key, value in data.items():
        if not isinstance(value, Mapping) and not _is_table_array(value):
            lines.append(f"{toml_key(key)} = {toml_value(value)}")
    for key, value in data.items():
        name = f"{path}.{toml_key(key)}" if path else toml_key(key)
        if isinstance(value, Mapping):
            lines += ["", f"[{name}]"]
            _table(value, name, lines)
        elif _is_table_array(value):
            for item in value:  # type: ignore[union-attr]
                lines += ["", f"[[{name}]]"]
                _table(item, name, lines)


def toml_text(data: Mapping[str, object], *, header: str = "") -> str:
    """The TOML text of a document.

    Parameters
    ----------
    data : mapping
        Keys to scalars, flat arrays, tables (mappings) or arrays of tables
        (sequences of mappings), nested.
    header : str, optional
        Comment lines written first (each prefixed with ``# ``).

    Returns
    -------
    str
        The text; ``tomllib.loads`` gives ``data`` back.
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    _table(data, "", lines)
    while lines and lines[0] == "":
        lines.pop(0)
    return "\n".join(lines) + "\n"

"""Edit a request example for a test: ``with_changes(example, system__hub_mass=0)``.

Shared by tests/api and tests/reliability (tests/ is on the path, as for ``reference``).
"""

from __future__ import annotations

import copy
from typing import Any

DELETE = object()
"""A change value that removes the key."""


def with_changes(example: dict[str, Any], **changes: Any) -> dict[str, Any]:
    """A deep copy of ``example`` with ``changes`` at dotted paths (``system__hub_mass=0``).

    Paths use ``__`` for the dot; the value :data:`DELETE` removes the key.
    """
    out = copy.deepcopy(example)
    for path, value in changes.items():
        *parents, last = path.split("__")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
        if value is DELETE:
            node.pop(last, None)
        else:
            node[last] = value
    return out

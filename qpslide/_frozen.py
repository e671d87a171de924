"""Building the control tick's immutable records without their ``__init__``.

A frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``
(~0.1 us a field); the tick builds three such records (``TickInput``,
``SlidingResult``, ``ControllerStep``) from values the library has just made and
checked, so :func:`positional_maker` fills their ``__dict__`` at once instead.
The slotted immutable classes (``Proximity``, ``Rows``) refuse assignment in
``__setattr__``; :func:`slot_filler` sets their slots through the slot
descriptors. The records stay immutable: only their construction is shortened.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def positional_maker(cls: type[T]) -> Callable[..., T]:
    """A constructor of the frozen dataclass ``cls`` taking every field in order.

    Args:
        cls: A frozen dataclass without ``__slots__`` nor ``__post_init__``.

    Returns:
        ``make(*values)``: the instance whose fields are ``values`` (all of them,
        defaults included), unchecked.

    Raises:
        TypeError: ``cls`` is not such a dataclass.
    """
    if (
        not dataclasses.is_dataclass(cls)
        or hasattr(cls, "__post_init__")
        or "__slots__" in cls.__dict__
    ):
        raise TypeError(f"{cls!r} is not a frozen dataclass with a __dict__")
    names = tuple(f.name for f in dataclasses.fields(cls))
    new = object.__new__

    def make(*values: Any) -> T:
        if len(values) != len(names):
            raise TypeError(f"{cls.__name__} needs {len(names)} values")
        record = new(cls)
        # lengths checked above; zip(..., strict=True) costs ~1 us more here
        record.__dict__.update(zip(names, values))  # noqa: B905
        return record

    return make


def slot_filler(cls: type, names: tuple[str, ...]) -> Callable[..., None]:
    """``fill(record, *values)``: set the slots ``names`` of ``cls``, in order.

    Args:
        cls: A class with ``__slots__`` holding every one of ``names``.
        names: The slots to set.

    Returns:
        The filler; it bypasses ``cls.__setattr__`` (for construction only).
    """
    # Generated, one setter call per slot (as dataclasses generates __init__):
    # a loop over the setters costs twice as much, and it runs several times
    # per control tick.
    setters = {f"_set{i}": cls.__dict__[name].__set__ for i, name in enumerate(names)}
    values = ", ".join(f"v{i}" for i in range(len(names)))
    body = "".join(f"    _set{i}(record, v{i})\n" for i in range(len(names)))
    code = f"def fill(record, {values}):\n{body}    return None\n"
    namespace: dict[str, Any] = {}
    exec(code, setters, namespace)  # slot names and indices only
    fill: Callable[..., None] = namespace["fill"]
    fill.__qualname__ = f"slot_filler.<{cls.__name__}>"
    return fill

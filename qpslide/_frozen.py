"""Building frozen dataclass records on the control tick without their ``__init__``.

A frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``
(~0.1 us a field); the tick builds three such records (``TickInput``,
``SlidingResult``, ``ControllerStep``) from values the library has just made and
checked, so it fills their ``__dict__`` at once instead. The records stay
frozen: only their construction is shortened.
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
        record.__dict__.update(zip(names, values, strict=True))
        return record

    return make

"""Scene updates sent to viser without the cost of its property setters.

Assigning a scene node's ``wxyz``, ``position`` or a property (``points``, ``scale``, ``text``,
``color``, ...) costs viser 1.1.1 tens of microseconds: it casts the value against the
property's type hints, compares it with the current one and builds the message. A frame of the
simulator changes a dozen nodes 45 times a second in every tab, and the callers already know
that a value changed (they filter by a tolerance), so these functions do only what the setters
do after their comparison: store the value on the handle and queue the same message through the
handle's scene API (which stamps it with its owner). ``tests/test_web_server.py`` checks that
the messages are the ones the setters send. :func:`install_fast_wire` does the same for the
other end, viser's event loop, which serialises every message of every tab: poses of plain
floats skip its generic walk (21.7 -> 3.1 µs a message here).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from viser import _messages
from viser.infra._messages import wire_field_names


def send_wxyz(handle, wxyz) -> None:
    """``handle.wxyz = wxyz`` for a value known to differ from the current one."""
    value = (float(wxyz[0]), float(wxyz[1]), float(wxyz[2]), float(wxyz[3]))
    impl = handle._impl
    impl.wxyz[:] = value
    impl.api._queue_scene_message(_messages.SetOrientationMessage(impl.name, value))


def send_position(handle, position) -> None:
    """``handle.position = position`` for a value known to differ from the current one."""
    value = (float(position[0]), float(position[1]), float(position[2]))
    impl = handle._impl
    impl.position[:] = value
    impl.api._queue_scene_message(_messages.SetPositionMessage(impl.name, value))


def send_props(handle, **updates: Any) -> None:
    """``handle.name = value`` for each property given (known to differ), in one message. An
    array takes the dtype of the property's current array (e.g. float32 points, uint8
    colours); a tuple stays a tuple."""
    impl = handle._impl
    props = impl.props
    wire: dict[str, Any] = {}
    for name, value in updates.items():
        current = getattr(props, name)
        if isinstance(value, np.ndarray) or isinstance(current, np.ndarray):
            dtype = current.dtype if isinstance(current, np.ndarray) else None
            value = np.array(value, dtype=dtype)  # a private copy for the handle
            wire[name] = value.copy()  # and one for the wire (the handle's may change)
        else:
            wire[name] = value
        setattr(props, name, value)
    impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, wire))



_POSE_WIRE: dict[type[Any], str] = {_messages.SetOrientationMessage: "wxyz",
                                    _messages.SetPositionMessage: "position"}


def install_fast_wire() -> None:
    """Serialise viser's orientation and position messages without its generic walk.

    viser 1.1.1 turns every message into a dict by walking its fields against their type
    hints (~20 µs for a pose; the event loop pays it for every message of every tab, a dozen
    per frame). For a message whose name and owner are ``str`` and whose value is a tuple of
    ``float`` (all that :func:`send_wxyz`, :func:`send_position` and viser's own setters
    send) that walk returns the fields unchanged; this returns the same dict directly, and
    leaves any other message to viser (``tests/test_web_server.py`` compares the two).
    Idempotent; called by :func:`app.web.server.start`."""
    for cls, field in _POSE_WIRE.items():
        if getattr(cls.as_serializable_dict, "fast_wire", False):
            continue
        if wire_field_names(cls) != ("name", field, "owner"):  # type: ignore[arg-type]
            return  # another viser: keep its serialiser
        cls.as_serializable_dict = _fast_pose_dict(cls, field, cls.as_serializable_dict)


def _fast_pose_dict(cls, field: str, generic):
    kind = cls.__name__

    def as_serializable_dict(self, binary_buffers=None):
        value, name, owner = getattr(self, field), self.name, self.owner
        if (type(name) is str and type(owner) is str and type(value) is tuple
                and all(type(x) is float for x in value)):
            return {"name": name, field: value, "owner": owner, "type": kind}
        return generic(self, binary_buffers)

    as_serializable_dict.fast_wire = True  # type: ignore[attr-defined]
    return as_serializable_dict

"""Every value a page sends for a GUI input is checked on the server before viser takes it, whatever
the widget allows: a page (or a script speaking its protocol) can send any value of any type.

viser 1.1.1 casts an incoming value to the type of the input's current one (`int(2.5)` is 2; `int(nan)`
and `int(None)` raise in an asyncio task nobody awaits) and lets a message set any property of an input,
not only its value. The guard takes the place of viser's handler of `GuiUpdateMessage` (a small,
documented seam: `server._websock_server`, `server.gui._handle_gui_updates`, pinned by viser==1.1.1):
a message that sets anything but `value` is refused; a value is checked by the check its input was
given (`expect`), or else by the generic one (the type of the current value, finite, bounded text);
only a good value goes on to viser, and so to the callbacks. A refused value is reported through
`on_refused(what, message)` and the sender's widget is set back to the value in force.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Iterable

import viser._messages as vm

MAX_TEXT_CHARS = 1_000_000
Check = Callable[[Any], Any]


def _number(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{value!r} is not a number")
    if not math.isfinite(value):
        raise ValueError(f"{value!r} is not a finite number")
    return value


def whole(lo: int, hi: int) -> Check:
    """A whole number in lo..hi (2.0 is 2; 2.5 is refused, not rounded)."""
    def check(value):
        v = _number(value)
        if v != int(v):
            raise ValueError(f"{value!r} is not a whole number")
        if not lo <= v <= hi:
            raise ValueError(f"{v:g} is not in {lo}..{hi}")
        return int(v)
    return check


def number(lo: float, hi: float) -> Check:
    def check(value):
        v = float(_number(value))
        if not lo <= v <= hi:
            raise ValueError(f"{v:g} is not in {lo:g}..{hi:g}")
        return v
    return check


def choice(options: Iterable[str] | Callable[[], Iterable[str]]) -> Check:
    """One of `options` (or of what `options()` gives now, for choices that change)."""
    def check(value):
        allowed = tuple(options() if callable(options) else options)
        if not isinstance(value, str) or value not in allowed:
            shown = ", ".join(allowed[:8]) + (", ..." if len(allowed) > 8 else "")
            raise ValueError(f"{str(value)[:80]!r} is not one of {shown}")
        return value
    return check


def text(max_chars: int = MAX_TEXT_CHARS) -> Check:
    def check(value):
        if not isinstance(value, str):
            raise ValueError(f"expected text, got {type(value).__name__}")
        if len(value) > max_chars:
            raise ValueError(f"text of {len(value)} characters, over the limit of {max_chars}")
        return value
    return check


def flag(value):
    if not isinstance(value, bool):
        raise ValueError(f"{value!r} is not true or false")
    return value


def like(current) -> Check:
    """The generic check: a value of the current value's type."""
    if isinstance(current, bool):
        return flag
    if isinstance(current, (int, float)):
        return number(-math.inf, math.inf)
    if isinstance(current, str):
        return text()
    if isinstance(current, tuple):
        def check(value):
            if not isinstance(value, (list, tuple)) or len(value) != len(current):
                raise ValueError(f"expected {len(current)} values")
            return tuple(like(c)(v) for c, v in zip(current, value))
        return check
    def refuse(value):
        raise ValueError(f"a page may not set this {type(current).__name__} input")
    return refuse


class InputGuard:
    def __init__(self, server, on_refused: Callable[[str, str], None]):
        self._server = server
        self._on_refused = on_refused
        self._checks: dict[str, tuple[str, Check]] = {}
        interface = server._websock_server
        self._apply = server.gui._handle_gui_updates
        interface.unregister_handler(vm.GuiUpdateMessage, self._apply)
        interface.register_handler(vm.GuiUpdateMessage, self._guarded)

    def expect(self, handle, check: Check, what: str | None = None):
        """Check every value a page sends for `handle` with `check(value) -> value` (raises
        ValueError with the reason); `what` names it in the refusal (default: its label)."""
        self._checks[handle._impl.uuid] = (what or handle.label, check)
        return handle

    async def _guarded(self, client_id, message: vm.GuiUpdateMessage) -> None:
        handle = self._server.gui._gui_input_handle_from_uuid.get(message.uuid)
        if handle is None:
            return await self._apply(client_id, message)   # viser ignores it
        what, check = self._checks.get(message.uuid, (handle.label, None))
        try:
            unknown = set(message.updates) - {"value"}
            if unknown:
                raise ValueError(f"a page may set only the value, not {', '.join(sorted(map(str, unknown)))}")
            value = (check or like(handle.value))(message.updates["value"]) if message.updates else None
        except (ValueError, KeyError) as e:
            self._on_refused(what, str(e))
            self._server._websock_server.queue_message(vm.GuiUpdateMessage(message.uuid, {"value": handle.value}))
            return
        await self._apply(client_id, vm.GuiUpdateMessage(message.uuid, {"value": value}) if message.updates
                          else message)

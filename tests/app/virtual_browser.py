"""A websocket client that speaks viser's protocol without rendering: a "virtual browser".

Thirty real Chromium pages do not fit on a 2-core machine; thirty of these do. Each one
registers like a browser (it sends a camera message, docs/viser-notes.md §3), keeps every message
the server sends, knows its GUI elements by label, and can change a value or click a button
the way the browser client does (a ``GuiUpdateMessage``).

Wire format (viser 1.1, ``viser/infra/_infra.py``): server frames are
``[u64 raw size][u64 compressed size][zstd(msgpack{"messages": [...]})][binary buffers]``;
client frames are plain msgpack of one message dict with its ``type``.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field
from typing import Any

import msgspec
import viser
import websockets
import zstandard

_ZSTD = zstandard.ZstdDecompressor()


async def wait_for(cond: Any, timeout: float, what: str) -> None:
    """Poll ``cond()`` every 20 ms until it is truthy; fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.02)


def decode_frame(frame: bytes) -> list[dict[str, Any]]:
    """The messages in one server frame (binary buffers are ignored)."""
    raw_size = int.from_bytes(frame[0:8], "little")
    comp_size = int.from_bytes(frame[8:16], "little")
    inner = _ZSTD.decompress(frame[16 : 16 + comp_size], max_output_size=raw_size)
    return list(msgspec.msgpack.decode(inner)["messages"])


@dataclass
class VirtualBrowser:
    """One headless viser client."""

    url: str
    frames: int = 0
    messages: int = 0
    last_frame_at: float = 0.0
    uuid_by_label: dict[str, str] = field(default_factory=dict)
    gui_values: dict[str, Any] = field(default_factory=dict)
    texts: dict[str, str] = field(default_factory=dict)
    notifications: list[str] = field(default_factory=list)
    positions: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    _ws: Any = None
    _task: asyncio.Task | None = None

    async def connect(self) -> None:
        self._ws = await websockets.connect(
            self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        )
        await self._send(
            {
                "type": "ViewerCameraMessage",
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "position": (0.0, -3.0, 2.0),
                "fov": 1.0,
                "near": 0.01,
                "far": 100.0,
                "image_height": 600,
                "image_width": 800,
                "look_at": (0.0, 0.0, 1.0),
                "up_direction": (0.0, 0.0, 1.0),
            }
        )
        self._task = asyncio.create_task(self._receive())

    async def _send(self, message: dict[str, Any]) -> None:
        await self._ws.send(msgspec.msgpack.encode(message))

    async def _receive(self) -> None:
        try:
            async for frame in self._ws:
                self.frames += 1
                self.last_frame_at = time.monotonic()
                for m in decode_frame(frame):
                    self.messages += 1
                    self._track(m)
        except websockets.exceptions.ConnectionClosed:
            pass
        except Exception as exc:
            self.errors.append(repr(exc))

    def _track(self, m: dict[str, Any]) -> None:
        kind = m.get("type", "")
        props = m.get("props") or {}
        if kind.startswith("Gui") and "uuid" in m and isinstance(props, dict):
            label = props.get("label") or props.get("_label")
            if label:
                self.uuid_by_label[str(label)] = m["uuid"]
            if "value" in m:
                self.gui_values[m["uuid"]] = m["value"]
            for key in ("_markdown", "content"):
                if key in props:
                    self.texts[m["uuid"]] = props[key]
        if kind == "GuiUpdateMessage":
            upd = m.get("updates", {})
            if "value" in upd:
                self.gui_values[m["uuid"]] = upd["value"]
            for key in ("_markdown", "content"):
                if key in upd:
                    self.texts[m["uuid"]] = upd[key]
        if kind in ("NotificationShowMessage", "NotificationUpdateMessage"):
            p = m.get("props", {})
            self.notifications.append(f"{p.get('title', '')}: {p.get('body', '')}")
        if kind == "SetPositionMessage":
            self.positions[m["name"]] = tuple(m["position"])

    def uuid(self, label: str) -> str:
        if label not in self.uuid_by_label:
            raise KeyError(f"no GUI element labelled {label!r}; have {sorted(self.uuid_by_label)}")
        return self.uuid_by_label[label]

    async def set_value(self, label: str, value: Any) -> None:
        """Change an input as the browser does when the user moves it."""
        await self._send(
            {"type": "GuiUpdateMessage", "uuid": self.uuid(label), "updates": {"value": value}}
        )

    async def click(self, label: str) -> None:
        """Click a button."""
        await self.set_value(label, True)

    async def close(self) -> None:
        if self._ws is not None:
            await self._ws.close()
        if self._task is not None:
            await asyncio.gather(self._task, return_exceptions=True)

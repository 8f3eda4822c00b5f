"""Topics served live to Foxglove: foxglove-sdk's WebSocket server on 127.0.0.1 only.

Each topic is a channel exactly as in a bag: schema name ``pkg/msg/Type``, the complete
definition (`pronk_ros.bag.schema`) and ``cdr`` messages, the same serialized bytes the bag
stores, stamped with the log time. Foxglove connects with ``ws://127.0.0.1:PORT``.

foxglove-sdk (0.30.3) queues a new channel's advertisement to a connected client before it
enters the channel in that client's table: a subscription that arrives in between is refused
("Unknown channel ID") and must be sent again (Foxglove: reopen the panel or reconnect).
"""

from __future__ import annotations

from pronk_ros.bag.schema import MessageDefinition, message_definition
from pronk_ros.core.errors import PronkError

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 8765


class LiveViewError(PronkError, OSError):
    """The Foxglove server could not start (e.g. its port is taken)."""


class FoxgloveLive:
    """A Foxglove WebSocket server with one channel per added topic."""

    def __init__(self, port: int = DEFAULT_PORT, name: str = "pronk_ros") -> None:
        import foxglove

        self._foxglove = foxglove
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=LOOPBACK, port=port,
                                                context=self.context)
        except RuntimeError as exc:  # foxglove-sdk's FoxgloveError
            raise LiveViewError(f"Foxglove server on {LOOPBACK}:{port}: {exc}") from None
        self.channels: dict[str, foxglove.Channel] = {}

    @property
    def port(self) -> int:
        return self.server.port

    def add_topic(self, topic: str, type_name: str,
                  definition: MessageDefinition | None = None) -> None:
        """Advertise ``topic`` (once) with the installed definition of ``type_name``."""
        if topic in self.channels:
            return
        definition = definition or message_definition(type_name)
        schema = self._foxglove.Schema(name=type_name, encoding=definition.encoding,
                                       data=definition.text.encode("utf-8"))
        self.channels[topic] = self._foxglove.Channel(topic, schema=schema,
                                                      message_encoding="cdr",
                                                      context=self.context)

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Send one serialized message to the clients subscribed to ``topic``."""
        channel = self.channels.get(topic)
        if channel is not None:
            channel.log(data, log_time=log_time_ns)

    def close(self) -> None:
        self.server.stop()

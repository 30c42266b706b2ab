"""
The codec of a message: the sample types' own (bag/codecs.py), or a generic one.

Whoever keeps a handed-over message past its callback (the in-process recorder, the
outbox) asks :func:`codec` for the message type's codec.  The sample types have fast
snapshots in bag/codecs.py; every other type (diagnostics, parameter events, the
recorder's ready string) is snapshot by ``rclpy.serialize_message`` on the
publishing thread (rare: 1 Hz or on change) and turned into exact CDR by a rosbags
round trip on the writer thread, which zeroes the padding ``serialize_message``
leaves uninitialised.
"""

from ...bag.codecs import Codec, CODECS
from ...bag.messages import TYPESTORE


class GenericCodec(Codec):
    """Any other type: rclpy's serializer now, a rosbags round trip later."""

    def __init__(self, typename):
        super().__init__()
        self.typename = typename

    def snapshot(self, msg):
        """Return the message's bytes as rclpy serializes them (padding unset)."""
        from rclpy.serialization import serialize_message
        return serialize_message(msg)

    def rosbags(self, snap):
        """Return the rosbags message of the serialized snapshot."""
        return TYPESTORE.deserialize_cdr(snap, self.typename)

    def decode(self, data):
        """Return the bytes themselves (the generic snapshot)."""
        return bytes(data)

    def cdr(self, snap):
        """Return the bytes of the snapshot with its padding zeroed (a rosbags round trip)."""
        return bytes(TYPESTORE.serialize_cdr(self.rosbags(snap), self.typename))


def typename_of(msg_type):
    """Return 'pkg/msg/Name' of an rclpy message class."""
    module = msg_type.__module__.split('.')[0]
    return f'{module}/msg/{msg_type.__name__}'


def codec(msg_type):
    """Return the codec of an rclpy message class (or of a 'pkg/msg/Name' string)."""
    name = msg_type if isinstance(msg_type, str) else typename_of(msg_type)
    found = CODECS.get(name)
    return found if found is not None else GenericCodec(name)

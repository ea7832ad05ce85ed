"""Decodes every message of an agent's MCAP log as Foxglove would: the protobuf channels through their own schema
records (mcap-protobuf-support builds the message classes from the FileDescriptorSet each schema carries) and again
with Foxglove's published classes (foxglove-schemas-protobuf), which must agree byte for byte; the JSON channels
with the standard library. Prints, as JSON, per topic: messages, and for transforms the frames and their parents,
for scene updates the entities and primitives. Exits 1 with the error when a message does not decode.

    python3 -m pip install mcap==1.6.0 mcap-protobuf-support==0.6.0 foxglove-schemas-protobuf==0.4.0
    python3 agent/tests/support/read_foxglove.py FILE.mcap
"""
import json
import sys

from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


class JsonDecoderFactory(McapDecoderFactory):
    """The JSON channels: each message one JSON document."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


PUBLISHED = {"foxglove.FrameTransforms": FrameTransforms, "foxglove.SceneUpdate": SceneUpdate}

topics = {}
try:
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            t = topics.setdefault(channel.topic, {"messages": 0, "schema": schema.name if schema else None})
            t["messages"] += 1
            if channel.message_encoding == "protobuf":
                published = PUBLISHED[schema.name]()
                published.ParseFromString(message.data)
                if published.SerializeToString() != decoded.SerializeToString():
                    raise ValueError(f"{channel.topic}: the schema record and Foxglove's classes disagree")
            if schema.name == "foxglove.FrameTransforms":
                t.setdefault("frames", {})
                for tf in decoded.transforms:
                    t["frames"][tf.child_frame_id] = tf.parent_frame_id
                t["last_base_z"] = next(
                    tf.translation.z for tf in decoded.transforms if tf.parent_frame_id == "world")
            elif schema.name == "foxglove.SceneUpdate":
                t["entities"] = sorted({e.id for e in decoded.entities} | set(t.get("entities", [])))
                t["primitives"] = max(t.get("primitives", 0), sum(
                    len(e.cubes) + len(e.spheres) + len(e.cylinders) for e in decoded.entities))
                t["frames"] = sorted({e.frame_id for e in decoded.entities} | set(t.get("frames", [])))
except Exception as e:  # any decoding failure is the finding
    print(f"{type(e).__name__}: {e}", file=sys.stderr)
    sys.exit(1)
print(json.dumps(topics))

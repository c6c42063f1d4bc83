"""Reads an scmflow MCAP recording with the PyPI `mcap` reader (independent of scmflow's) and
decodes every channel: JSON metrics/controls/events and the foxglove.PointCloud frames through
`mcap-protobuf-support`.

usage: read_mcap.py FILE [--nonseeking]
Prints one JSON object: messages per topic, the final metrics, points in the last frame.
"""
import json
import struct
import sys

from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory

path = sys.argv[1]
nonseeking = "--nonseeking" in sys.argv
factory = DecoderFactory()
counts, last_metrics, last_points, decoders = {}, None, None, {}
truncated = None


def messages(f):
    global truncated
    it = NonSeekingReader(f).iter_messages(log_time_order=False) if nonseeking else make_reader(f).iter_messages()
    try:
        for x in it:
            yield x
    except Exception as e:  # a killed writer's file ends mid-chunk: keep what was read
        if not nonseeking:
            raise
        truncated = f"{type(e).__name__}: {e}"


with open(path, "rb") as f:
    for schema, channel, message in messages(f):
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.message_encoding == "json":
            obj = json.loads(message.data)
            if channel.topic == "/metrics":
                assert schema is not None and schema.encoding == "jsonschema", schema
                last_metrics = obj
        elif channel.message_encoding == "protobuf":
            assert schema.name == "foxglove.PointCloud", schema.name
            dec = decoders.get(schema.id) or factory.decoder_for("protobuf", schema)
            decoders[schema.id] = dec
            pc = dec(message.data)
            names = [fl.name for fl in pc.fields]
            assert names == ["x", "y", "z", "vx", "vy", "vz"], names
            n = len(pc.data) // pc.point_stride
            pts = [struct.unpack_from("<6f", pc.data, k * pc.point_stride) for k in range(n)]
            last_points = len(pts)
        else:
            raise SystemExit(f"unexpected encoding {channel.message_encoding}")
print(json.dumps({"truncated": truncated, "counts": counts, "final_metrics": last_metrics, "last_frame_points": last_points}))

"""A Python live client of an scmflow instance, with PyPI `iceoryx2` (0.10) and numpy.

usage: python monitor.py INSTANCE [SECONDS]

The payload types mirror interface/src/ipc.rs exactly (ctypes, same field order, same
`#[type_name]`). The Python binding reports a slice's length in bytes, not elements
(upstream issue 1533): the element count is read from the frame header instead.
"""
import ctypes
import sys
import time

import iceoryx2 as iox2
import numpy as np

FRONT_BINS = 36


class Metrics(ctypes.Structure):
    _fields_ = [("run_id", ctypes.c_uint64), ("step", ctypes.c_uint64), ("time", ctypes.c_double),
                ("phase", ctypes.c_int32), ("test_ended", ctypes.c_uint32), ("elements", ctypes.c_uint64)] + \
               [(n, ctypes.c_double) for n in ("d1", "d2", "gamma_m", "front_radius", "front_speed", "discharged_mass",
                                               "funnel_time", "r_m", "kinetic_energy", "mould_load", "plate_load",
                                               "max_overlap_ratio", "lift_speed", "gate_opening", "f_s", "h")] + \
               [("front_radii", ctypes.c_double * FRONT_BINS)]

    @staticmethod
    def type_name():
        return "scmflow.Metrics.v1"


class FrameHeader(ctypes.Structure):
    _fields_ = [("run_id", ctypes.c_uint64), ("step", ctypes.c_uint64), ("time", ctypes.c_double),
                ("count", ctypes.c_uint64), ("radius", ctypes.c_double), ("quarter", ctypes.c_uint32),
                ("phase", ctypes.c_int32)]

    @staticmethod
    def type_name():
        return "scmflow.FrameHeader.v1"


class Element(ctypes.Structure):
    _fields_ = [("pos", ctypes.c_float * 3), ("vel", ctypes.c_float * 3), ("id", ctypes.c_uint32), ("speed", ctypes.c_float)]

    @staticmethod
    def type_name():
        return "scmflow.Element.v1"


instance = sys.argv[1] if len(sys.argv) > 1 else "demo"
secs = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
metrics = (node.service_builder(iox2.ServiceName.new(f"scmflow/{instance}/metrics"))
           .publish_subscribe(Metrics).enable_safe_overflow(True).history_size(256)
           .subscriber_max_buffer_size(256).subscriber_max_borrowed_samples(2).max_subscribers(16).max_publishers(2)
           .open_or_create()).subscriber_builder().create()
frames = (node.service_builder(iox2.ServiceName.new(f"scmflow/{instance}/frames"))
          .publish_subscribe(iox2.Slice[Element]).user_header(FrameHeader).enable_safe_overflow(True)
          .subscriber_max_buffer_size(2).subscriber_max_borrowed_samples(2).history_size(0)
          .max_subscribers(16).max_publishers(2).open_or_create()).subscriber_builder().create()
start, first, last, frame_ok = time.time(), None, None, False
while time.time() - start < secs:
    while True:
        s = metrics.receive()
        if s is None:
            break
        m = s.payload().contents
        first = m.time if first is None else first
        last = (m.time, m.elements, m.test_ended)
        print(f"t = {m.time:7.3f} s  phase {m.phase}  d1 x d2 = {m.d1 * 1e3:6.1f} x {m.d2 * 1e3:6.1f} mm")
    while True:
        f = frames.receive()
        if f is None:
            break
        h = f.user_header().contents
        n = int(h.count)  # not the slice length (bytes in this binding)
        buf = (Element * n).from_address(f.payload().as_ptr())
        pos = np.ctypeslib.as_array(buf).view(np.float32).reshape(n, 8)[:, :3]
        frame_ok = n > 0 and pos.shape == (n, 3) and np.isfinite(pos).all()
    if last and last[2]:
        break
    time.sleep(0.05)
assert last is not None, f"no metrics from instance {instance}"
assert last[0] > first, "the simulated time did not advance"
assert frame_ok, "no frame read"
print(f"check passed: metrics from t = {first:.3f} to {last[0]:.3f} s, frames of {last[1]} elements read with numpy")

"""Checks a scmflow FMU with FMPy, an independent FMI importer.

usage: check_fmu.py FMU REFERENCE_JSON LIFT_SPEED

1. `fmpy.validation.validate_fmu` reports no problems;
2. a simulation with an input file holding a constant lift-speed signal (the scenario's own
   speed) runs to the end and its final d1, d2 equal `scmflow run --json` bit for bit;
3. a slower lift-speed signal changes the run (the input reaches the engine);
4. rollback through FMPy's state API (get/set and serialize/deserialize) continues
   bit-identically.
Prints one JSON line with what it measured; exits non-zero on the first failure.
"""
import json
import sys
import time

import numpy as np
from fmpy import read_model_description, extract, simulate_fmu
from fmpy.validation import validate_fmu

fmu, ref_path, lift = sys.argv[1], sys.argv[2], float(sys.argv[3])
ref = json.load(open(ref_path))
md = read_model_description(fmu)
version = md.fmiVersion
problems = validate_fmu(fmu)
assert not problems, f"validate: {problems}"

step = float(md.defaultExperiment.stepSize)
stop = float(md.defaultExperiment.stopTime)

def run(signal):
    signal = [(t, v, 1.0) for t, v in signal]
    inputs = np.array(signal, dtype=[("time", np.float64), ("lift_speed", np.float64), ("gate_opening", np.float64)])
    return simulate_fmu(fmu, fmi_type="CoSimulation", input=inputs, output=["d1", "d2", "phase"],
                        step_size=step, stop_time=stop)

t0 = time.time()
res = run([(0.0, lift), (stop, lift)])
wall = time.time() - t0
d1, d2 = res["d1"][-1] * 1000.0, res["d2"][-1] * 1000.0
want = ref["spread_mm"]
assert (d1, d2) == (want[0], want[1]), f"FMU spread {d1} x {d2} mm != scmflow run {want}"
ended = int(res["phase"][-1])
assert ended in (4, 7), f"the test did not end: phase {ended}"

slow = run([(0.0, lift * 0.2), (stop, lift * 0.2)])
assert (slow["d1"][-1] * 1000.0, slow["d2"][-1] * 1000.0) != (d1, d2), "the lift-speed input had no effect"

# Rollback through the state API.
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

unzipdir = extract(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
if version.startswith("3"):
    slave = FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="rollback")
    slave.instantiate()
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    get = lambda: slave.getFloat64([vr["d1"], vr["d2"], vr["kinetic_energy"], vr["front_radius"]])
else:
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="rollback")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    get = lambda: slave.getReal([vr["d1"], vr["d2"], vr["kinetic_energy"], vr["front_radius"]])
t = 0.0
for _ in range(3):
    slave.doStep(t, step)
    t += step
t_get = time.time()
state = slave.getFMUState()
t_get = time.time() - t_get
t_ser = time.time()
blob = slave.serializeFMUState(state)
t_ser = time.time() - t_ser
def continue_from(t0):
    out, tt = [], t0
    for _ in range(3):
        slave.doStep(tt, step)
        tt += step
        out.append(list(get()))
    return out


first = continue_from(t)
t_set = time.time()
slave.setFMUState(state)
t_set = time.time() - t_set
second = continue_from(t)
assert first == second, f"rollback diverged: {first} vs {second}"
deser = getattr(slave, "deserializeFMUState", None) or getattr(slave, "deSerializeFMUstate")
restored = deser(blob)
slave.setFMUState(restored)
third = continue_from(t)
assert first == third, f"deserialized rollback diverged: {first} vs {third}"
# A host's mistakes (issue 17): a state freed twice, the instance freed twice, a call after
# the free. Each must be ignored or come back as an error, never crash the host. (The raw
# entry points: FMPy's freeInstance also unloads the library.)
import ctypes
stale = type(state)(state.value)
slave.freeFMUState(state)
v = "3" if version.startswith("3") else "2"
free_state = getattr(slave, "fmi3FreeFMUState" if v == "3" else "fmi2FreeFMUstate")
free_state(slave.component, ctypes.byref(stale))
slave.terminate()
free = getattr(slave, f"fmi{v}FreeInstance")
free(slave.component)
free(slave.component)
try:
    slave.doStep(t, step)
    raise AssertionError("doStep after freeInstance was accepted")
except AssertionError:
    raise
except Exception:
    pass
slave.freeLibrary()
print(json.dumps({"fmi_version": version, "spread_mm": [d1, d2], "slow_spread_mm": [slow["d1"][-1] * 1000.0, slow["d2"][-1] * 1000.0],
                  "simulate_wall_s": wall, "get_state_s": t_get, "serialize_s": t_ser, "set_state_s": t_set,
                  "state_bytes": len(blob)}))

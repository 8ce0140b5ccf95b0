"""A minimal fmpy master for a bare environment (the tests run it in a virtual environment
that has only fmpy): standard library and fmpy only.

usage: python fmpy_host.py UNZIPPED_FMU STEPS [name=value ...]
Instantiates the FMU (logging off unless FMPY_HOST_LOGGING=1), sets the integer or real
parameters given, drives base z with x = A sin(2 pi f t) (A = 0.2 mm, f = 60 Hz) for STEPS
steps of 0.1 ms (none: instantiate and free only) and prints one JSON line: payload_z after
each step, the particles' dissipated energy and the largest contact count, or the error.
"""

import json
import math
import os
import sys

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

H, AMP, F_HZ = 1e-4, 2e-4, 60.0


def main(unzipped, steps, *params):
    md = read_model_description(unzipped)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    kind = {v.name: v.type for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="bare")
    try:
        s.instantiate(loggingOn=os.environ.get("FMPY_HOST_LOGGING") == "1")
    except Exception as exc:  # noqa: BLE001 (fmpy raises a bare Exception)
        print(json.dumps({"error": str(exc)}))
        return 3
    if int(steps) == 0:
        s.freeInstance()
        print(json.dumps({"instantiated": True}))
        return 0
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for p in params:
        name, value = p.split("=")
        if kind[name] == "Integer":
            s.setInteger([vr[name]], [int(value)])
        else:
            s.setReal([vr[name]], [float(value)])
    s.exitInitializationMode()
    w = 2 * math.pi * F_HZ
    zs, contacts = [], 0
    for k in range(int(steps)):
        t = k * H
        s.setReal([vr["base_z"], vr["base_vz"], vr["base_az"]],
                  [AMP * math.sin(w * t), AMP * w * math.cos(w * t), -AMP * w * w * math.sin(w * t)])
        s.doStep(t, H)
        zs.append(s.getReal([vr["payload_z"]])[0])
        contacts = max(contacts, s.getInteger([vr["contact_count"]])[0])
    energy = s.getReal([vr["particle_dissipated_energy"]])[0]
    s.terminate()
    s.freeInstance()
    print(json.dumps({"payload_z": zs, "dissipated_energy": energy, "max_contacts": contacts}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:]))

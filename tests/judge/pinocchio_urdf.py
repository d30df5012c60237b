#!/usr/bin/env python3
"""An independent judge of ik-playground's URDF robots: Pinocchio reads the URDF and does
the forward kinematics; ik-playground's tests compare their own answers against it.

Reads one JSON request on stdin and writes one JSON answer on stdout, or reads a list of
requests and writes the list of their answers (one process and one model per URDF for them all):

  {"urdf": PATH, "op": "model"}
      -> {"nv": dof count with mimic joints coupled, "nq_uncoupled", "nv_uncoupled",
          "joints": [moving joint names], "mimic": {follower: [leader, multiplier, offset]},
          "links": [link names], "pinocchio": version}
  {"urdf": PATH, "op": "fk", "values": {joint: value, ...}, "links": [name, ...]}
      -> {"links": {name: 4x4 row-major world transform}}   ("links" left out: every link)
  {"urdf": PATH, "op": "com", "values": {joint: value, ...}}
      -> {"mass": the robot's total mass, "com": [x, y, z] its centre of mass in the base frame}
      (the model built on a free-flyer root left at the identity, so that the root link's mass
      counts, as it does for a robot standing on its feet; a fixed base would leave it out)
  {"urdf": PATH, "op": "open"}
      -> {"nv": dof count with mimic joints coupled} or {"refused": Pinocchio's message}

The model is built without Pinocchio's mimic coupling (it refuses some valid trees, such as a
leader that comes after its follower) and every joint's value is taken from "values": followers
included, so FK is judged on what ik-playground says each joint is; the coupling itself is judged
from the URDF's own <mimic> elements ("mimic" above). A continuous joint's value is an angle
(Pinocchio holds it as cos, sin); a floating joint's is [tx, ty, tz, rx, ry, rz] (a rotation
vector).
"""
import json
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin


def mimic_of(path):
    root = ET.parse(path).getroot()
    out = {}
    for j in root.iter("joint"):
        m = j.find("mimic")
        if m is not None and j.get("type") != "fixed":
            out[j.get("name")] = [
                m.get("joint"),
                float(m.get("multiplier", "1")),
                float(m.get("offset", "0")),
            ]
    return out


_MODELS = {}


def model_of(path):
    if path not in _MODELS:
        _MODELS[path] = pin.buildModelFromUrdf(path)
    return _MODELS[path]


def links_of(model):
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def op_model(req):
    path = req["urdf"]
    model = model_of(path)
    mimic = mimic_of(path)
    joints = [model.names[i] for i in range(1, model.njoints) if model.joints[i].nv > 0]
    coupled = sum(
        model.joints[i].nv for i in range(1, model.njoints) if model.names[i] not in mimic
    )
    try:
        nv_pin = pin.buildModelFromUrdf(path, mimic=True).nv
    except Exception:  # noqa: BLE001 - Pinocchio's own limitation, reported as None
        nv_pin = None
    links = links_of(model)
    return {
        "nv": coupled,
        "nv_pinocchio_mimic": nv_pin,
        "nq_uncoupled": model.nq,
        "nv_uncoupled": model.nv,
        "joints": joints,
        "mimic": mimic,
        "links": links,
        "pinocchio": pin.__version__,
    }


def q_of(model, values, first=1):
    """The configuration with every joint from index `first` on at its value in "values" (see
    the module docs), the joints before it at neutral."""
    q = pin.neutral(model)
    for i in range(first, model.njoints):
        jm = model.joints[i]
        name = model.names[i]
        if jm.nq == 0:
            continue
        if name not in values:
            raise SystemExit(f"no value for joint {name}")
        v = values[name]
        s = jm.idx_q
        kind = jm.shortname()
        if kind.startswith("JointModelRUB"):
            q[s], q[s + 1] = np.cos(v), np.sin(v)
        elif kind == "JointModelFreeFlyer":
            t, r = np.array(v[:3]), np.array(v[3:6])
            quat = pin.Quaternion(pin.exp3(r))
            q[s : s + 3] = t
            q[s + 3 : s + 7] = [quat.x, quat.y, quat.z, quat.w]
        elif jm.nq == 1:
            q[s] = v if not isinstance(v, list) else v[0]
        else:
            raise SystemExit(f"joint {name}: {kind} is not judged here")
    return q


_FREE = {}


def op_com(req):
    path = req["urdf"]
    if path not in _FREE:
        _FREE[path] = pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())
    model = _FREE[path]
    data = model.createData()
    com = pin.centerOfMass(model, data, q_of(model, req["values"], first=2))
    return {"mass": pin.computeTotalMass(model), "com": [float(x) for x in com]}


def op_fk(req):
    model = model_of(req["urdf"])
    data = model.createData()
    q = q_of(model, req["values"])
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    out = {}
    for name in req.get("links") or links_of(model):
        fid = model.getFrameId(name, pin.FrameType.BODY)
        if fid >= model.nframes:
            raise SystemExit(f"no link {name}")
        out[name] = data.oMf[fid].homogeneous.tolist()
    return {"links": out}


def op_open(req):
    path = req["urdf"]
    try:
        model = pin.buildModelFromUrdf(path)
    except Exception as e:  # noqa: BLE001 - Pinocchio refusing the file is the answer
        return {"refused": " ".join(str(e).split()) or type(e).__name__}
    try:
        mimic = mimic_of(path)
    except ET.ParseError:
        # a file urdfdom's TinyXML reads and Python's parser does not (text before the XML
        # declaration): read its mimic elements from the text after it
        with open(path, "rb") as f:
            text = f.read()
        start = text.find(b"<?xml")
        mimic = mimic_of_text(text[start:] if start > 0 else text.lstrip())
    # a follower whose leader is no moving joint of the model couples nothing (it moves on
    # its own, as Pinocchio reads it without mimic coupling)
    moving = {model.names[i] for i in range(1, model.njoints) if model.joints[i].nv == 1}
    coupled = sum(
        model.joints[i].nv
        for i in range(1, model.njoints)
        if model.names[i] not in mimic or mimic[model.names[i]][0] not in moving
    )
    return {"nv": coupled}


def mimic_of_text(text):
    out = {}
    for j in ET.fromstring(text).iter("joint"):
        m = j.find("mimic")
        if m is not None and j.get("type") != "fixed":
            out[j.get("name")] = [m.get("joint")]
    return out


def answer(req):
    return {"model": op_model, "fk": op_fk, "com": op_com, "open": op_open}[req["op"]](req)


def main():
    req = json.load(sys.stdin)
    json.dump([answer(r) for r in req] if isinstance(req, list) else answer(req), sys.stdout)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Pinocchio fixtures for real robot files (the URDFs of the `example-robot-data` package).

Copies each URDF of CASES from the installed package into
crates/dynamics/tests/fixtures/real/ (text unchanged), then for each case writes
crates/dynamics/tests/fixtures/real/<case>.json with, for STATES seeded random states,
q, qd, qdd, tau = rnea, tau_in, qdd_aba = aba, M = crba (symmetrised), nle, g and
C = computeCoriolisMatrix of Pinocchio's model REDUCED the way ppc-dynamics reduces it:

    tip given:   every joint not supporting the tip link's frame is locked;
    no tip:      nothing is locked by position (the file must then be one chain);
    locked:      the named joints are locked at the given values, on or off the chain;
    values:      q_j = locked[j], else multiplier * q_master + offset for a <mimic> joint
                 (its master's value), else clamp(0, lower, upper) from the URDF <limit>;

with pinocchio.buildReducedModel(model, joints_to_lock, q_reference) on the model of
pinocchio.buildModelFromUrdf(path) (default: mimic joints parsed as independent joints,
fixed joints merged). This script implements the rule on its own, from the URDF XML; the
Rust test checks that ppc-dynamics locked the same joints at the same values and that
every output agrees.

Regenerate (from the repository root):

    python3 -m venv /tmp/erd && /tmp/erd/bin/pip install example-robot-data pin
    /tmp/erd/bin/python tools/pinocchio_real_fixtures.py

The committed fixtures were made with example-robot-data 6.0.0 and pin 4.1.0 (numpy 2.4),
Python 3.11. The Rust test is crates/dynamics/tests/real_urdfs.rs.
"""

import json
import pathlib
import shutil
import sys
import xml.etree.ElementTree as ET
from importlib import metadata

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "crates" / "dynamics" / "tests" / "fixtures" / "real"
STATES = 16
SEED = 20260301

# (case, package path under share/example-robot-data/robots, tip link or None, locked joints)
CASES = [
    ("panda_hand", "panda_description/urdf/panda.urdf", "panda_hand", {}),
    ("panda_hand_open", "panda_description/urdf/panda.urdf", "panda_hand",
     {"panda_finger_joint1": 0.03}),
    ("panda_link8_wrist_locked", "panda_description/urdf/panda.urdf", "panda_link8",
     {"panda_joint7": 0.4, "panda_finger_joint1": 0.01}),
    ("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", None, {}),
    ("talos_left_arm_to_wrist", "talos_data/robots/talos_left_arm.urdf", "arm_left_7_link",
     {"gripper_left_joint": -0.5}),
    ("talos_left_arm_elbow_locked", "talos_data/robots/talos_left_arm.urdf",
     "gripper_left_motor_double_link", {"arm_left_4_joint": -0.8}),
    ("finger_edu", "finger_edu_description/robots/finger_edu.urdf", None, {}),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", None, {}),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", None, {}),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", None, {}),
    ("so100", "so_arm_description/urdf/so100.urdf", None, {}),
]


def package_root():
    for p in map(pathlib.Path, sys.path):
        d = p / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if d.is_dir():
            return d
    sys.exit("example-robot-data not found: pip install example-robot-data")


def urdf_joints(path):
    """name -> (type, lower, upper, mimic (master, multiplier, offset) or None)."""
    out = {}
    for j in ET.parse(path).getroot().findall("joint"):
        kind = j.get("type")
        lim = j.find("limit")
        lo = float(lim.get("lower", 0)) if lim is not None else 0.0
        hi = float(lim.get("upper", 0)) if lim is not None else 0.0
        if kind == "continuous" or (lo == 0.0 and hi == 0.0):
            lo, hi = -np.inf, np.inf
        mm = j.find("mimic")
        mimic = None
        if mm is not None and kind != "fixed":
            mimic = (mm.get("joint"), float(mm.get("multiplier", 1)), float(mm.get("offset", 0)))
        out[j.get("name")] = (kind, lo, hi, mimic)
    return out


def value(name, joints, locked):
    kind, lo, hi, mimic = joints[name]
    if name in locked:
        return locked[name]
    if mimic is not None:
        master, mul, off = mimic
        return mul * value(master, joints, locked) + off
    return min(max(0.0, lo), hi)


def set_q(model, q, jid, angle):
    jm = model.joints[jid]
    if jm.nq == 1:
        q[jm.idx_q] = angle
    elif jm.nq == 2:  # continuous: (cos, sin)
        q[jm.idx_q], q[jm.idx_q + 1] = np.cos(angle), np.sin(angle)
    else:
        sys.exit(f"joint {model.names[jid]} has nq = {jm.nq}")


def rows(m):
    return [[float(x) for x in r] for r in np.asarray(m)]


def vec(v):
    return [float(x) for x in np.asarray(v).ravel()]


def fixture(case, rel, tip, locked, src):
    path = OUT / pathlib.Path(rel).name
    full = pin.buildModelFromUrdf(str(path))
    joints = urdf_joints(path)
    if tip is None:
        keep = set(range(1, full.njoints))
    else:
        fid = full.getFrameId(tip)
        if fid >= full.nframes:
            sys.exit(f"{case}: no frame {tip}")
        keep = set(full.supports[full.frames[fid].parentJoint]) - {0}
    keep -= {full.getJointId(n) for n in locked}
    lock = [j for j in range(1, full.njoints) if j not in keep]
    # Mimic joints are never degrees of freedom in ppc-dynamics.
    lock += [j for j in sorted(keep) if joints[full.names[j]][3] is not None]
    lock = sorted(set(lock))
    q_ref = pin.neutral(full)
    values = {}
    for j in lock:
        v = value(full.names[j], joints, locked)
        values[full.names[j]] = v
        set_q(full, q_ref, j, v)
    model = pin.buildReducedModel(full, lock, q_ref) if lock else full
    if list(model.parents) != [0] + list(range(model.njoints - 1)):
        sys.exit(f"{case}: the reduced model is not a serial chain: {list(model.parents)}")
    data = model.createData()
    n = model.nv
    rng = np.random.default_rng(SEED)
    lower = np.full(n, -np.pi)
    upper = np.full(n, np.pi)
    for k, jm in enumerate(model.joints[1:]):
        if jm.shortname().startswith("JointModelP"):
            lower[k], upper[k] = -0.5, 0.5
    states = []
    for _ in range(STATES):
        ang = rng.uniform(lower, upper)
        qd = rng.uniform(-2.0, 2.0, n)
        qdd = rng.uniform(-5.0, 5.0, n)
        tau_in = rng.uniform(-20.0, 20.0, n)
        q = pin.neutral(model)
        for k in range(n):
            set_q(model, q, k + 1, ang[k])
        tau = pin.rnea(model, data, q, qd, qdd).copy()
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(model, data, q, qd).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        C = pin.computeCoriolisMatrix(model, data, q, qd).copy()
        a = pin.aba(model, data, q, qd, tau_in).copy()
        states.append({
            "q": vec(ang), "qd": vec(qd), "qdd": vec(qdd), "tau": vec(tau),
            "tau_in": vec(tau_in), "qdd_aba": vec(a),
            "M": rows(M), "nle": vec(nle), "g": vec(g), "C": rows(C),
        })
    doc = {
        "case": case,
        "urdf": str(path.relative_to(ROOT)),
        "package": "example-robot-data " + metadata.version("example-robot-data"),
        "package_path": "share/example-robot-data/robots/" + rel,
        "generator": "tools/pinocchio_real_fixtures.py",
        "pinocchio_version": pin.__version__,
        "tip": tip,
        "locked": locked,
        "locked_values": values,
        "gravity": vec(model.gravity.linear),
        "joint_names": list(model.names[1:]),
        "states": states,
    }
    out = OUT / f"{case}.json"
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out.relative_to(ROOT)}: {n} DOF, {len(lock)} locked, Pinocchio {pin.__version__}")


def main():
    src = package_root()
    OUT.mkdir(parents=True, exist_ok=True)
    for rel in sorted({c[1] for c in CASES}):
        shutil.copyfile(src / rel, OUT / pathlib.Path(rel).name)
    for case, rel, tip, locked in CASES:
        fixture(case, rel, tip, locked, src)


if __name__ == "__main__":
    main()

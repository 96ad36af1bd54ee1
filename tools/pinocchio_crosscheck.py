#!/usr/bin/env python3
"""Cross-checks cairn-robots' dynamics against Pinocchio on a URDF.

For each URDF it draws random states (seeded), writes a STATES.json in the `cairn dyn` format,
runs our side through `cargo run --release -p cairn-robots --example dyn_report` (so the check
does not depend on the CLI crate), computes the same quantities with Pinocchio (PyPI package
`pin`), maps joints by name, and compares every quantity. Exits 1 when any relative error
exceeds the tolerance (default 1e-9), 2 on usage errors, 3 when pinocchio cannot be imported.

Relative error of a quantity = max |ours - pinocchio| / max(1, max |pinocchio|) over all its
entries in all samples.

Usage:
  python3 tools/pinocchio_crosscheck.py \
      --urdf robots/llama/llama.urdf --feet fl_foot fr_foot hl_foot hr_foot \
      --urdf robots/fixtures/a1.urdf --feet FR_foot FL_foot RR_foot RL_foot
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUANTITIES = ["M", "nle", "rnea", "aba", "com", "vcom", "Ag", "dAg_v", "pos", "J_lin", "acc_drift_lin"]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--urdf", action="append", required=True, help="URDF file (repeat for several)")
    p.add_argument("--feet", action="append", nargs="+", required=True, help="foot frames, one --feet per --urdf")
    p.add_argument("--samples", type=int, default=20, help="random states per URDF")
    p.add_argument("--seed", type=int, default=7, help="random seed")
    p.add_argument("--tol", type=float, default=1e-9, help="largest relative error accepted")
    p.add_argument("--ours", default=None, help="command for our side (default: cargo run the example)")
    args = p.parse_args()
    if len(args.feet) != len(args.urdf):
        p.error("give one --feet list per --urdf")
    return args


def random_states(pin, model, rng, n):
    """States in our convention (revolute/prismatic: one coordinate; continuous: an angle)."""
    names = [model.names[j] for j in range(2, model.njoints)]
    samples = []
    for _ in range(n):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        q = list(rng.uniform(-1, 1, 3)) + list(quat)  # x y z w, same order as Pinocchio
        for j in range(2, model.njoints):
            jm = model.joints[j]
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            if jm.nq == 1 and np.isfinite(lo) and np.isfinite(hi) and hi > lo:
                q.append(rng.uniform(lo, hi))
            else:
                q.append(rng.uniform(-np.pi, np.pi))
        nv = model.nv
        samples.append(
            {
                "q": [float(x) for x in q],
                "v": [float(x) for x in rng.uniform(-2, 2, nv)],
                "a": [float(x) for x in rng.uniform(-3, 3, nv)],
                "tau": [float(x) for x in rng.uniform(-20, 20, nv - 6)],
            }
        )
    return names, samples


def to_pin_q(model, q_ours):
    """Our q (one angle per joint) to Pinocchio's (cos, sin for unbounded revolute joints)."""
    q = list(q_ours[:7])
    k = 7
    for j in range(2, model.njoints):
        if model.joints[j].nq == 2:
            q += [np.cos(q_ours[k]), np.sin(q_ours[k])]
        else:
            q.append(q_ours[k])
        k += 1
    return np.array(q)


def pinocchio_side(pin, model, data, feet, sample):
    q = to_pin_q(model, sample["q"])
    v = np.array(sample["v"])
    a = np.array(sample["a"])
    tau = np.concatenate([np.zeros(6), sample["tau"]])
    zero = np.zeros(model.nv)
    out = {}
    m = pin.crba(model, data, q).copy()
    out["M"] = np.triu(m) + np.triu(m, 1).T  # Pinocchio fills the upper triangle only
    out["nle"] = pin.nonLinearEffects(model, data, q, v).copy()
    out["rnea"] = pin.rnea(model, data, q, v, a).copy()
    out["aba"] = pin.aba(model, data, q, v, tau).copy()
    out["com"] = pin.centerOfMass(model, data, q, v).copy()
    out["vcom"] = data.vcom[0].copy()
    out["Ag"] = pin.ccrba(model, data, q, v).copy()
    out["dAg_v"] = pin.computeCentroidalMomentumTimeVariation(model, data, q, v, zero).vector.copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out["pos"], out["J_lin"], out["acc_drift_lin"] = [], [], []
    fids = [model.getFrameId(f) for f in feet]
    for f, fid in zip(feet, fids):
        if fid >= model.nframes:
            raise SystemExit(f"pinocchio has no frame `{f}`")
        out["pos"].append(data.oMf[fid].translation.copy())
        out["J_lin"].append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3].copy())
    pin.forwardKinematics(model, data, q, v, zero)
    for fid in fids:
        out["acc_drift_lin"].append(pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear.copy())
    return out


def our_side(ours_cmd, urdf, states_path):
    cmd = ours_cmd + [urdf, states_path]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"our side failed ({' '.join(cmd)}):\n{res.stderr}")
    return json.loads(res.stdout)


def compare(urdf, feet, args, pin, rng):
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    names, samples = random_states(pin, model, rng, args.samples)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump({"joint_names": names, "feet": feet, "samples": samples}, fh)
        states_path = fh.name
    try:
        ours = our_side(args.ours, urdf, states_path)
    finally:
        os.unlink(states_path)
    worst = {k: (0.0, 0.0) for k in QUANTITIES}  # (max abs error, scale)
    for s, o in zip(samples, ours["samples"]):
        ref = pinocchio_side(pin, model, data, feet, s)
        mine = {k: np.array(o[k]) for k in QUANTITIES[:8]}
        mine["pos"] = [np.array(f["pos"]) for f in o["feet"]]
        mine["J_lin"] = [np.array(f["J_lin"]) for f in o["feet"]]
        mine["acc_drift_lin"] = [np.array(f["acc_drift_lin"]) for f in o["feet"]]
        for k in QUANTITIES:
            r, m = np.array(ref[k], dtype=float), np.array(mine[k], dtype=float)
            if r.shape != m.shape:
                raise SystemExit(f"{urdf}: {k} has shape {m.shape} here and {r.shape} in pinocchio")
            err = float(np.max(np.abs(r - m))) if r.size else 0.0
            scale = max(1.0, float(np.max(np.abs(r))) if r.size else 1.0)
            e0, s0 = worst[k]
            worst[k] = (max(e0, err), max(s0, scale))
    print(f"{urdf}: {args.samples} random states, nv {model.nv}, feet {feet}")
    ok = True
    for k in QUANTITIES:
        err, scale = worst[k]
        rel = err / scale
        flag = "ok" if rel <= args.tol else "FAIL"
        ok &= rel <= args.tol
        print(f"  {k:14s} max abs error {err:.3e}  relative {rel:.3e}  {flag}")
    return ok


def main():
    args = parse_args()
    try:
        import pinocchio as pin
    except ImportError as e:
        print(f"pinocchio is not importable ({e}); install it with `python3 -m pip install pin`", file=sys.stderr)
        return 3
    print(f"pinocchio {pin.__version__}, tolerance {args.tol:g} relative")
    if args.ours is None:
        args.ours = ["cargo", "run", "--quiet", "--release", "-p", "cairn-robots", "--example", "dyn_report", "--"]
    else:
        args.ours = args.ours.split()
    rng = np.random.default_rng(args.seed)
    ok = True
    for urdf, feet in zip(args.urdf, args.feet):
        ok &= compare(os.path.abspath(urdf), feet, args, pin, rng)
    print("cross-check passed" if ok else "cross-check FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""Cross-check a URDF between Pinocchio and aerobat (see urdf_check.sh; not in CI).

Loads the URDF in Pinocchio (with JointModelFreeFlyer for a floating base), imports it with
`aerobat import`, evaluates M, C v and G on both sides at random states (ours through
`aerobat dynamics --model-file`, the numeric reference), and prints the largest relative
difference of each. Exit status 1 when one exceeds --tol.

Conventions. Pinocchio's free-flyer velocity is [Rᵀṗ, ω] (both in the body frame), ours is
[ω_B, ṗ_B (world), θ̇]. With v_pin = T v: M = Tᵀ M_pin T and C v + G = Tᵀ (M_pin Ṫv + nle_pin),
where Ṫv = [−ω × (Rᵀṗ), 0, 0]; G = Tᵀ G_pin. Continuous joints are (cos θ, sin θ) in
Pinocchio's q. Joints are matched by name (the importer prints its renames); mimic joints are
independent on both sides (Pinocchio's default `mimic=False`).
"""

import argparse
import json
import re
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf")
    ap.add_argument("--base", choices=["fixed", "floating"], required=True)
    ap.add_argument("--aerobat", default="target/release/aerobat")
    ap.add_argument("--states", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tol", type=float, default=1e-12)
    a = ap.parse_args()

    floating = a.base == "floating"
    pm = pin.buildModelFromUrdf(a.urdf, pin.JointModelFreeFlyer()) if floating else pin.buildModelFromUrdf(a.urdf)
    pd = pm.createData()

    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/model.json"
        r = subprocess.run([a.aerobat, "import", a.urdf, "--base", a.base, "--out", out],
                           capture_output=True, text=True)
        sys.stderr.write(r.stderr)
        if r.returncode != 0:
            sys.exit("aerobat import failed")
        ours = json.load(open(out))
        renames = dict(re.findall(r"joint '(.+?)' becomes coordinate '(.+?)'", r.stderr))
        coords = ours["coordinates"]
        nj = len(coords)
        nv = nj + (6 if floating else 0)
        # Pinocchio joint per coordinate (by name), and its q and v indices.
        joints = {renames.get(pm.names[i], pm.names[i]): i for i in range(1 if not floating else 2, pm.njoints)}
        missing = [c for c in coords if c not in joints]
        if missing:
            sys.exit(f"coordinates not found in Pinocchio's model: {missing}")
        extra = sorted(set(joints) - set(coords))
        if extra:
            print(f"Pinocchio joints the import dropped (massless): {extra}; compared without them",
                  file=sys.stderr)
        rng = np.random.default_rng(a.seed)
        worst = {"M": 0.0, "Cv": 0.0, "G": 0.0}
        lines, pins = [], []
        for _ in range(a.states):
            theta = rng.uniform(-np.pi, np.pi, nj)
            v = rng.uniform(-3, 3, nv)
            q_pin = pin.neutral(pm)
            T = np.zeros((pm.nv, nv))
            state = {"theta": theta.tolist(), "v": v.tolist()}
            if floating:
                R = pin.exp3(rng.uniform(-2, 2, 3))
                p = rng.uniform(-1, 1, 3)
                q_pin[0:3] = p
                q_pin[3:7] = pin.Quaternion(R).coeffs()
                T[0:3, 3:6] = R.T  # Rᵀ ṗ
                T[3:6, 0:3] = np.eye(3)  # ω
                state["R"] = R.reshape(-1).tolist()
                state["p"] = p.tolist()
            for k, c in enumerate(coords):
                j = pm.joints[joints[c]]
                off = 6 if floating else 0
                if j.nq == 2:  # continuous: (cos, sin)
                    q_pin[j.idx_q:j.idx_q + 2] = [np.cos(theta[k]), np.sin(theta[k])]
                else:
                    q_pin[j.idx_q] = theta[k]
                T[j.idx_v, off + k] = 1.0
            v_pin = T @ v
            tdot_v = np.zeros(pm.nv)
            if floating:
                tdot_v[0:3] = -np.cross(v[0:3], R.T @ v[3:6])
            M_pin = pin.crba(pm, pd, q_pin)
            M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
            nle = pin.nonLinearEffects(pm, pd, q_pin, v_pin)
            g_pin = pin.computeGeneralizedGravity(pm, pd, q_pin)
            pins.append((T.T @ M_pin @ T, T.T @ (M_pin @ tdot_v + nle - g_pin), T.T @ g_pin))
            lines.append(json.dumps(state))
        r = subprocess.run([a.aerobat, "dynamics", "--model-file", out], input="\n".join(lines) + "\n",
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"aerobat dynamics failed: {r.stderr}")
        for line, st, (M_ref, Cv_ref, G_ref) in zip(r.stdout.splitlines(), lines, pins):
            o = json.loads(line)
            v = np.array(json.loads(st)["v"])
            M, C, G = np.array(o["M"]), np.array(o["C"]), np.array(o["G"])
            # C v can vanish (one joint): then scale it by the size of a velocity product
            # |M| |v|² (kg m² / s², a unit length), rather than dividing by rounding noise.
            floors = {"M": 1e-300, "Cv": np.abs(M_ref).max() * np.abs(v).max() ** 2, "G": 1e-300}
            for key, x, y in (("M", M, M_ref), ("Cv", C @ v, Cv_ref), ("G", G, G_ref)):
                scale = max(np.abs(y).max(), floors[key])
                worst[key] = max(worst[key], np.abs(x - y).max() / scale)
    name = ours["name"]
    print(f"{a.urdf} ({name}, {a.base}, nv = {nv}, {a.states} states): max relative difference to Pinocchio "
          f"{pin.__version__}: M {worst['M']:.1e}, C v {worst['Cv']:.1e}, G {worst['G']:.1e}")
    if max(worst.values()) > a.tol:
        sys.exit(f"differs by more than {a.tol:g}")


if __name__ == "__main__":
    main()

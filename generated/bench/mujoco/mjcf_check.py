"""Cross-check a model's MJCF export against MuJoCo (see mjcf_check.sh; not in CI).

Writes the model with `aerobat export --format mjcf`, loads it in MuJoCo, and compares M and
the bias C v + G with ours (`aerobat dynamics --model-file`, the numeric reference) at random
states; prints the largest relative differences and exits 1 above --tol.

Conventions. MuJoCo's free-joint velocity is [ṗ (world), ω (body)], ours [ω_B, ṗ_B, θ̇]: a
permutation T (constant, so Ṫ = 0), M = Tᵀ M_mj T and C v + G = Tᵀ qfrc_bias. Joints are
matched by name. The bias difference is scaled by max(|C v + G|, |M| |v|²), so that a bias
that vanishes is not divided by rounding noise.
"""

import argparse
import json
import subprocess
import sys

import mujoco
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--aerobat", default="target/release/aerobat")
    ap.add_argument("--states", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tol", type=float, default=1e-12)
    a = ap.parse_args()
    m = json.load(open(a.model))
    xml = subprocess.run([a.aerobat, "export", a.model, "--format", "mjcf", "--out", "-"],
                         capture_output=True, text=True, check=True).stdout
    mm = mujoco.MjModel.from_xml_string(xml)
    md = mujoco.MjData(mm)
    floating = m["base"] == "floating"
    nj = len(m["coordinates"])
    nv = nj + (6 if floating else 0)
    rng = np.random.default_rng(a.seed)
    lines, refs = [], []
    for _ in range(a.states):
        theta = rng.uniform(-3, 3, nj)
        v = rng.uniform(-3, 3, nv)
        st = {"theta": theta.tolist(), "v": v.tolist()}
        T = np.zeros((mm.nv, nv))
        qpos = np.zeros(mm.nq)
        off = 0
        if floating:
            quat = rng.normal(size=4)
            quat /= np.linalg.norm(quat)
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, quat)
            p = rng.uniform(-1, 1, 3)
            qpos[0:3] = p
            qpos[3:7] = quat
            T[0:3, 3:6] = np.eye(3)  # ṗ
            T[3:6, 0:3] = np.eye(3)  # ω
            st["R"] = R.tolist()
            st["p"] = p.tolist()
            off = 6
        for k, c in enumerate(m["coordinates"]):
            j = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_JOINT, c)
            if j < 0:
                sys.exit(f"joint {c} not in the MJCF")
            qpos[mm.jnt_qposadr[j]] = theta[k]
            T[mm.jnt_dofadr[j], off + k] = 1.0
        md.qpos[:] = qpos
        md.qvel[:] = T @ v
        mujoco.mj_forward(mm, md)
        M = np.zeros((mm.nv, mm.nv))
        mujoco.mj_fullM(mm, md, M)
        refs.append((T.T @ M @ T, T.T @ md.qfrc_bias))
        lines.append(json.dumps(st))
    r = subprocess.run([a.aerobat, "dynamics", "--model-file", a.model], input="\n".join(lines) + "\n",
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"aerobat dynamics failed: {r.stderr}")
    worst = [0.0, 0.0]
    for o, st, (Mr, br) in zip(r.stdout.splitlines(), lines, refs):
        o = json.loads(o)
        v = np.array(json.loads(st)["v"])
        M = np.array(o["M"])
        b = np.array(o["C"]) @ v + np.array(o["G"])
        worst[0] = max(worst[0], np.abs(M - Mr).max() / np.abs(Mr).max())
        floor = np.abs(Mr).max() * np.abs(v).max() ** 2
        worst[1] = max(worst[1], np.abs(b - br).max() / max(np.abs(br).max(), floor))
    print(f"{a.model} ({m['base']}, nv = {nv}, {a.states} states): max relative difference to MuJoCo "
          f"{mujoco.__version__}: M {worst[0]:.1e}, C v + G {worst[1]:.1e}")
    if max(worst) > a.tol:
        sys.exit(f"differs by more than {a.tol:g}")


if __name__ == "__main__":
    main()
